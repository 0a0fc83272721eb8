"""The reconstruct terminal application (Textual): case, solve, simulate and diagnose screens.

It may import every folder below `cli/` (through `adapters`, its one bridge to the library); only `cli/tui.py`
imports it, and textual loads only then (deferred: heavy).

Launch with ``reconstruct tui [CASE.toml | SESSION.toml | SHOT.toml]`` or ``python -m reconstruct.tui.app``.
"""


def run(path=None) -> int:
    """Run the application; the exit code (0, 2 without a terminal, 70 if it could not start)."""
    from reconstruct.tui.app import run as run_app  # deferred: heavy (scipy,textual,textual_plotext)
    return run_app(path)
