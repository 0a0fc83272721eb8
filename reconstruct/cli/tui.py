"""`reconstruct tui [FILE]`: the Textual application (wired into cli.py by `register(app)`).

Exit codes: 0 after quitting; 2 a file argument that is not a file, or no terminal (stdin or stderr, where
Textual draws, redirected: the escape codes would go into the pipe); 70 the application could not start or stopped
on an internal error.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from reconstruct.cli import common as cli_common


def register(app: typer.Typer) -> None:
    @app.command()
    def tui(path: Optional[Path] = typer.Argument(None, help="CASE.toml, SESSION.toml or SHOT.toml to open")):
        """The terminal application: edit a case, solve it, simulate, diagnose (keys: F1 help)."""
        if path is not None and not path.is_file():
            cli_common.fail(f"{path}: expected an existing CASE.toml, SESSION.toml or SHOT.toml file", 2)
        from reconstruct.tui import app as tui_app  # deferred: heavy (the library and scipy load only for the command that runs)
        why = tui_app.needs_terminal()
        if why:
            cli_common.fail(why, cli_common.EXIT_INPUT)
        code = tui_app.run(path)
        if code:
            raise typer.Exit(code)
