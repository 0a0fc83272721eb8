"""`python -m reconstruct.cli`: the same entry point as the console script."""

from reconstruct.cli import run

run()
