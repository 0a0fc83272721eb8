"""`reconstruct examples [DIR]`: copy the example cases, shots and sessions (with their CSVs) out of the package."""

from __future__ import annotations

from pathlib import Path

import typer

from reconstruct.cli import common as cli_common
from reconstruct.errors import InputError

DEFAULT_DIR = Path("reconstruct-examples")


def examples(
    target: Path = typer.Argument(DEFAULT_DIR, help="folder to copy the examples into (created if missing)"),
    force: bool = typer.Option(False, "--force", help="overwrite example files that already exist there"),
    json_out: bool = typer.Option(False, "--json", help="print one JSON object (the files written) on stdout"),
):
    """Copy the example cases, shots and sessions (with their CSVs and data files) into DIR to edit and run."""
    from reconstruct.output import report  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.inputs.examples import copy_examples  # deferred: heavy (the library and scipy load only for the command that runs)
    from rich.markup import escape  # deferred: Rich loads when printing, not for --help
    try:
        written = copy_examples(target, force=force)
    except FileExistsError as exc:
        names = ", ".join(str(p) for p in exc.args[0])
        cli_common.fail(InputError(str(target), "DIR", "a folder without the example files (or --force to "
                                   f"overwrite them); nothing written. Existing: {names}", "existing files"),
                        json_out=json_out)
    except IsADirectoryError as exc:
        names = ", ".join(str(p) for p in exc.args[0])
        cli_common.fail(InputError(str(target), "DIR", "room for the example files; nothing written", f"folders "
                                   f"in the way: {names}"), json_out=json_out)
    except NotADirectoryError:
        cli_common.fail(InputError(str(target), "DIR", "a folder (or a new name)", "an existing file"),
                        json_out=json_out)
    except OSError as exc:
        cli_common.fail(InputError(str(target), "DIR", "a folder the examples can be written to",
                                   exc.strerror or str(exc)), json_out=json_out)
    if json_out:
        print(report.dumps({"folder": str(target), "written": [str(p) for p in written]}))
        return
    for p in written:
        cli_common.out.print(f"wrote {escape(str(p))}", highlight=False)
    cli_common.out.print(f"{len(written)} example files in {escape(str(target))}; try: reconstruct solve "
                         f"{escape(str(target / 'outdoor-rifle-wall-300m.toml'))}", highlight=False)


def register(app: typer.Typer) -> None:
    app.command("examples")(examples)
