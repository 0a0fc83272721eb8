"""`reconstruct bullets list | show | check`: the bullet database (shipped, plus the user's --bullets-db folders)."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from typing import List, Optional

import typer

from reconstruct.cli import common as cli_common
from reconstruct.errors import InputError

CONTEXT = {"help_option_names": ["-h", "--help"]}
bullets_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None, context_settings=CONTEXT,
                          help="The bullet database: the shipped bullets and your own (--bullets-db, "
                               "$RECONSTRUCT_BULLETS_DB).")
WIDE = 140  # columns from which the table also shows names and aliases


def _table_console():
    """The table follows the terminal's width; off a terminal, $COLUMNS (default 80), never 10 000 columns."""
    from rich.console import Console  # deferred: Rich loads for the table, not for --help
    out = cli_common.out
    width = out.width if out.is_terminal else shutil.get_terminal_size((80, 24)).columns
    return Console(file=sys.stdout, width=width, soft_wrap=False, highlight=False)


def bullets_table(rows: list[dict], width: int):
    """The list as a table that fits ``width`` columns without breaking an id inside a word."""
    from rich import box  # deferred: Rich loads for the table, not for --help
    from rich.markup import escape
    from rich.table import Table
    t = Table(title=f"bullet database — {len(rows)} bullets", box=box.SIMPLE_HEAD, pad_edge=False,
              show_edge=False, padding=0)
    wide = width >= WIDE
    t.add_column("id", no_wrap=True)
    t.add_column("calibre", no_wrap=True)
    t.add_column("gr", justify="right", no_wrap=True)
    t.add_column("BC", no_wrap=True, overflow="ellipsis")
    t.add_column("fn", no_wrap=True)
    t.add_column("±BC", justify="right", no_wrap=True)
    if wide:
        t.add_column("name", overflow="fold")
        t.add_column("aliases", overflow="fold")
    for r in rows:
        sig = "—" if r.get("bc_sigma") is None else f"{100 * r['bc_sigma']:.0f}%"
        fn = "—" if r["drag_function"] == "table" else r["drag_function"]
        mass = f"{r['mass_gr']:.1f}" if r["mass_gr"] < 10_000 else f"{r['mass_kg']:.3g} kg"  # shells, rockets
        cells = [r["id"], r["calibre"], mass, r["bc"].replace(" / ", "/"), fn, sig]
        if wide:
            cells += [r["name"], ", ".join(r["aliases"])]
        t.add_row(*(escape(str(c)) for c in cells))
    return t


@bullets_app.command("list")
def bullets_list(
    json_out: bool = typer.Option(False, "--json", help="print one JSON list (one object per bullet) on stdout"),
    calibre: Optional[str] = typer.Option(None, "--calibre", help="filter by calibre, e.g. '.308', '9x19' or '5.56'"),
    search: Optional[str] = typer.Option(None, "--search",
                                         help="text in id, name, calibre or aliases; calibre aliases count "
                                              "('223' finds .223 and 5.56)"),
):
    """List the bullets (shipped and user databases)."""
    from reconstruct.projectiles import bullets  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.output import report  # deferred: heavy (the library and scipy load only for the command that runs)
    try:
        rows = [bullets.summary_row(b) for b in bullets.list_ids()]
    except InputError as exc:
        cli_common.fail(exc, json_out=json_out)
    if calibre:
        rows = [r for r in rows if bullets.matches_calibre(r, calibre)]
    if search:
        rows = [r for r in rows if bullets.matches_search(r, search)]
    if json_out:
        print(report.dumps(rows))
        return
    con = _table_console()
    con.print(bullets_table(rows, con.width))
    if con.width < WIDE:
        con.print("(names and aliases: `bullets show ID`, --json, or a wider terminal)")


@bullets_app.command("show")
def bullets_show(bullet_id: str = typer.Argument(..., help="id or alias"),
                 json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout")):
    """Show one bullet: sources, BC and its uncertainty, sectional density, Cd and G7 form factor against Mach."""
    from reconstruct.output import report  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.projectiles.bullet_info import bullet_details, print_details  # deferred: heavy (the library and scipy load only for the command that runs)
    try:
        info = bullet_details(bullet_id)
    except InputError as exc:
        cli_common.fail(exc, json_out=json_out)
    if json_out:
        print(report.dumps(info))
        return
    print_details(info, cli_common.out)


@bullets_app.command("check")
def bullets_check(
    dirs: Optional[List[Path]] = typer.Argument(None, help="database folders to check (default: every folder in "
                                                           "use: shipped, $RECONSTRUCT_BULLETS_DB, --bullets-db)"),
    json_out: bool = typer.Option(False, "--json", help="print one JSON object (checked, problems, warnings)"),
):
    """Check a bullet database completely: every file parsed into a projectile, [aero] and motor tables too, ids
    and aliases unique. Every problem is listed with its file and field; exit 2 if there is any."""
    from reconstruct.projectiles import bullets  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.output import report  # deferred: heavy (the library and scipy load only for the command that runs)
    rep = bullets.check(dirs or None)
    if json_out:
        print(report.dumps({"checked": [str(p) for p in rep.checked],
                            "problems": [cli_common.error_object(e) for e in rep.problems],
                            "warnings": rep.warnings}))
    else:
        for w in rep.warnings:
            cli_common.say_warning(w)
        for e in rep.problems:
            cli_common.say_error(str(e))
        cli_common.err.print(f"{len(rep.checked)} entries checked, {len(rep.problems)} problems", highlight=False)
    if rep.problems:
        raise typer.Exit(cli_common.EXIT_INPUT)


def register(app: typer.Typer) -> None:
    app.add_typer(bullets_app, name="bullets")
