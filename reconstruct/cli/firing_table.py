"""`reconstruct firing-table SHOT.toml [--json] [--csv F]` (see docs/firing_table.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from reconstruct.cli import common as cli_common
from reconstruct.errors import InputError
from reconstruct.scaleout import SCHEDULER_HELP, WORKERS_HELP  # help texts only: dask loads when used
from reconstruct.scaleout import check_options as check_scaleout


def _fail(exc, json_out=False):
    cli_common.fail(exc, cli_common.EXIT_INPUT, json_out=json_out)


def firing_table(
    shot_file: Path = typer.Argument(..., help="SHOT.toml, optionally with a [firing_table] table of elevations "
                                    "(without one: a default set for the projectile; docs/firing_table.md)"),
    json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout"),
    csv_out: Optional[Path] = typer.Option(None, "--csv", help="write the table as CSV"),
    model_file: Optional[Path] = typer.Option(None, "--model-file", help="an extended model written by `diagnose --model-file-out`"),
    workers: Optional[int] = typer.Option(None, "--workers", metavar="N", help=WORKERS_HELP),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", metavar="ADDRESS", help=SCHEDULER_HELP),
):
    """Firing table: range, time of flight, drift, apex, angle of fall, remaining velocity and unit corrections
    for a range of quadrant elevations."""
    from reconstruct.firing import firing_table as ftmod  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.output import report  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.output.outputs import OutputSet  # deferred: heavy (the library and scipy load only for the command that runs)

    out, err = cli_common.out, cli_common.err
    cli_common.announce_compiles()
    outs = OutputSet("firing-table")   # from here on every file read counts as an input no output may replace
    try:
        check_scaleout(workers, scheduler)   # before any work: a bad --workers / --scheduler, or no dask installed
        shot, spec = ftmod.load_input(shot_file)
        ext_notes = []
        if model_file is not None:
            from reconstruct.diagnosis.model_file import apply_to_shot, read_model_file  # deferred: heavy (the library and scipy load only for the command that runs)
            shot, ext_notes = apply_to_shot(shot, read_model_file(model_file))
            shot.inputs = dict(shot.inputs, **{str(model_file): "model file"})
        # inputs are loaded: the output is checked now, before any work
        outs.add_inputs(shot.inputs)
        if json_out:
            outs.claim_stdout("--json")
        outs.add("--csv", csv_out, text=True)
        n = spec.elevations.size
        if n >= 8 and err.is_terminal:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn  # deferred: rich's progress/markup load only when printing
            with Progress(TextColumn("firing table"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                          TimeElapsedColumn(), console=err, transient=True) as bar:
                task = bar.add_task("ft", total=1.0)
                table = ftmod.compute(shot, spec, progress=lambda f: bar.update(task, completed=f),
                                      workers=workers, scheduler=scheduler)
        else:
            table = ftmod.compute(shot, spec, workers=workers, scheduler=scheduler)
    except InputError as exc:
        outs.abort()
        _fail(exc, json_out)
    except ValueError as exc:
        outs.abort()
        _fail(exc, json_out)
    table["notes"] = list(table.get("notes", [])) + ext_notes
    table["warnings"] = list(getattr(shot, "warnings", []))   # plausible-but-unusual inputs (limits.py)
    for w in table["warnings"]:
        cli_common.say_warning(w)
    table["projectile"] = {"name": shot.projectile.name, "id": shot.projectile.id}
    table["launch"] = {"muzzle_velocity_mps": shot.launch.muzzle_velocity}
    table["atmosphere"] = shot.atmosphere.describe() if hasattr(shot.atmosphere, "describe") else str(shot.atmosphere)
    table["wind"] = shot.wind.describe()
    if spec.factors is not None:
        table["fitting_factors"] = spec.factors.to_json()
    table["provenance"] = report.provenance(list(shot.inputs), settings={
        "solver": table["solver"], "method": shot.model.method, "dt_s": shot.model.dt, "rtol": shot.model.rtol})
    with outs:   # all or nothing (outputs.py)
        try:
            if csv_out is not None:
                outs.write_text("--csv", ftmod.to_csv(table))
            outs.commit()
        except InputError as exc:
            _fail(exc, json_out)
    if json_out:
        print(report.dumps(table))
        return
    if outs.uses_stdout:   # `--csv -`: stdout holds the CSV alone
        return
    from rich.markup import escape  # deferred: Rich's tables load only for the table output
    from rich.table import Table
    elements = [("QE deg", "qe_deg", ".2f"), ("range m", "range_m", ".1f"), ("TOF s", "tof_s", ".2f"),
                ("drift m", "drift_m", ".2f"), ("apex m", "apex_m", ".1f"), ("fall deg", "angle_of_fall_deg", ".2f"),
                ("V rem m/s", "remaining_velocity_mps", ".1f")]
    corrections = [("QE deg", "qe_deg", ".2f"), ("dX/MV m", "dX_muzzle_velocity_m", ".2f"),
                   ("dX/tail m", "dX_range_wind_m", ".2f"), ("dZ/cross m", "dZ_crosswind_m", ".2f"),
                   ("dX/1% rho m", "dX_air_density_m", ".2f"), ("dX/1°C m", "dX_air_temperature_m", ".2f")]
    groups = [elements + corrections[1:]] if out.width >= 140 else [elements, corrections]
    for j, cols in enumerate(groups):
        title = (f"Firing table — {escape(shot.projectile.name)} ({table['solver']}), MV {shot.launch.muzzle_velocity:.1f} m/s"
                 if j == 0 else "Unit corrections (range X, drift Z)")
        t = Table(title=title)
        for head, _, _ in cols:
            t.add_column(head, justify="right")
        for r in table["rows"]:
            t.add_row(*("—" if r.get(k) is None else format(r[k], s) for _, k, s in cols))
        out.print(t)
    out.print("corrections: central differences per +1 m/s MV, +1 m/s tailwind, +1 m/s crosswind (from the left), "
              "+1 % density, +1 °C (speed of sound only)", highlight=False)
    for n in table["notes"]:
        out.print(f"note: {n}", highlight=False, markup=False)  # notes name [firing_table] literally


def register(app):
    app.command("firing-table")(firing_table)
