"""The `reconstruct` command line (typer). Every command is a thin layer over library calls.

This package holds `simulate`, `validate` and the entry point (`main`, `run`, the console script); each other command
lives in its own module and registers itself on `app`: `solve`, `diagnose`, `firing_table`, `tui`, `bullets`,
`examples`, with `common` (exit codes, errors, warnings, output paths) shared by all. It may import every folder; none
imports it. The library modules are imported inside the commands so that `reconstruct --help` and a bad argument stay
fast (deferred: heavy: scipy, numba, rerun and textual load only for the command that needs them)."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Optional

import typer

from reconstruct import __version__

from reconstruct.cli import common as cli_common
from reconstruct.errors import InputError
from reconstruct.scaleout import SCHEDULER_HELP, WORKERS_HELP  # help texts only: dask loads when used
from dataclasses import replace
import importlib
import os
import signal
import sys
import traceback
from typer._click.exceptions import ClickException

# Plain (click) help: option texts print literally ([solver] stays [solver]) and flags carry no <bool> placeholder.
CONTEXT = {"help_option_names": ["-h", "--help"]}
app = typer.Typer(add_completion=True, no_args_is_help=True, rich_markup_mode=None, context_settings=CONTEXT,
                  pretty_exceptions_enable=False,
                  help="Forensic exterior ballistics: simulate, reconstruct, diagnose.")



def __getattr__(name: str):
    """``out`` and ``err``: the shared consoles of cli.common, made on first use (Rich is not loaded for --help)."""
    if name in ("out", "err"):
        return getattr(cli_common, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _fail(exc: Exception, code: int = 2, json_out: bool = False):
    cli_common.fail(exc, code, json_out=json_out)


def _print_version(value: bool):
    if value:
        print(f"reconstruct {__version__}")
        raise typer.Exit(0)


@app.callback()
def _main_options(
    version_flag: bool = typer.Option(False, "--version", "-V", is_eager=True, callback=_print_version,
                                      help="print the version and exit"),
    debug: bool = typer.Option(False, "--debug", help="show the traceback of an internal error (a bug)"),
    bullets_db: Optional[list[Path]] = typer.Option(
        None, "--bullets-db", metavar="DIR",
        help="a folder of your own bullet files, used beside the shipped database (repeatable; also "
             "$RECONSTRUCT_BULLETS_DB, a list separated by ':' (';' on Windows))"),
):
    """Forensic exterior ballistics: simulate, reconstruct, diagnose."""
    cli_common.state["debug"] = debug
    if bullets_db or "reconstruct.projectiles.bullets" in sys.modules:  # else nothing to set or reset: not loaded yet
        from reconstruct.projectiles import bullets  # deferred: heavy (the library and scipy load only for the command that runs)
        bullets.configure(bullets_db or [])


@app.command()
def version():
    """Print the version."""
    cli_common.out.print(f"reconstruct {__version__}")


@app.command()
def simulate(
    shot_file: Optional[Path] = typer.Argument(None, help="SHOT.toml (see docs/formats.md); or use the flags"),
    bullet: Optional[str] = typer.Option(None, "--bullet", help="bullet id or alias from bullets_db"),
    mv: Optional[str] = typer.Option(None, "--mv", help="muzzle velocity with unit, e.g. '2800 ft/s'"),
    qe: Optional[str] = typer.Option(None, "--qe", help="quadrant elevation with unit, e.g. '2 deg'"),
    azimuth: Optional[str] = typer.Option(None, "--azimuth", help="azimuth of fire, e.g. '90 deg'"),
    latitude: Optional[str] = typer.Option(None, "--latitude", help="latitude for Coriolis, e.g. '45 deg'"),
    model: Optional[str] = typer.Option(None, "--model", help="point-mass | point-mass-2d | flat-fire | flat-fire-analytic | mpm | 6dof"),
    method: Optional[str] = typer.Option(None, "--method", help="rk4 | dopri5"),
    step: Optional[str] = typer.Option(None, "--step", help="output step, '50 m' or '0.1 s'"),
    max_range: Optional[str] = typer.Option(None, "--max-range", help="compute to this range, e.g. '1000 m' (below muzzle height too when no muzzle_height is stated)"),
    crosswind: Optional[str] = typer.Option(None, "--crosswind", help="crosswind toward +z (right), e.g. '3 m/s'"),
    tailwind: Optional[str] = typer.Option(None, "--tailwind", help="tailwind (downrange), e.g. '2 m/s'"),
    json_out: bool = typer.Option(False, "--json", help="print one JSON object (summary, points) on stdout"),
    csv_out: Optional[Path] = typer.Option(None, "--csv", help="write the points as CSV"),
    rrd_out: Optional[Path] = typer.Option(None, "--rrd", help="write a rerun recording"),
    model_file: Optional[Path] = typer.Option(None, "--model-file", help="an extended model written by `diagnose --model-file-out`"),
):
    """Simulate one shot and print its summary and trajectory table."""

    from reconstruct import limits  # deferred: heavy (the library and scipy load only for the command that runs)

    from reconstruct.output import report  # deferred: heavy (the library and scipy load only for the command that runs)

    from reconstruct.inputs import shot as shotmod  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.flight.simulate import flat_fire_departure, simulate as run  # deferred: heavy (the library and scipy load only for the command that runs)

    from reconstruct.output.outputs import OutputSet  # deferred: heavy (the library and scipy load only for the command that runs)
    cli_common.announce_compiles()
    outs = OutputSet("simulate")   # from here on every file read counts as an input no output may replace
    try:
        src = "command line"
        flag_warnings: list = []
        with limits.collecting(flag_warnings):
            # flags are checked as a file's fields are, and errors name the flag (--mv, not launch.muzzle_velocity)
            launch_kw = {}
            for flag, text, key, unit in (("--mv", mv, "muzzle_velocity", "velocity"),
                                          ("--qe", qe, "quadrant_elevation", "angle"),
                                          ("--azimuth", azimuth, "azimuth", "angle"),
                                          ("--latitude", latitude, "latitude", "angle")):
                if text:
                    launch_kw[key] = shotmod.checked(text, unit, key, flag, src)
            winds = {flag: shotmod.checked(text, "velocity", "wind", flag, src)
                     for flag, text in (("--tailwind", tailwind), ("--crosswind", crosswind)) if text}
        if shot_file is not None:
            s = shotmod.load_shot(shot_file)
            if bullet:
                s = replace(s, projectile=shotmod.bullets.load(bullet, source=src, field="--bullet"))
        else:
            if not (bullet and mv and qe):
                raise InputError(src, "--bullet/--mv/--qe", "a SHOT.toml file, or all of --bullet, --mv and --qe", None)
            doc = {"bullet": bullet, "launch": {"muzzle_velocity": mv, "quadrant_elevation": qe}}
            s = shotmod.shot_from_dict(doc, src, check_numerics=False)
            s.warnings = []   # the flags' own warnings (below) name the flags
        s.warnings = list(s.warnings) + [w for w in flag_warnings if w not in s.warnings]
        s = replace(s, launch=replace(s.launch, **launch_kw))
        mtab = {}
        if model:
            mtab["solver"] = model
        if method:
            mtab["method"] = method
        if step:
            mtab["step"] = step
        if max_range:
            mtab["max_range"] = max_range
        if mtab:
            flags = {"model.solver": "--model", "model.method": "--method", "model.step": "--step",
                     "model.max_range": "--max-range"}
            try:
                with limits.collecting() as model_warnings:
                    parsed = shotmod.parse_model(mtab, src)
            except InputError as exc:
                raise InputError(src, flags.get(exc.field, exc.field), exc.expected, exc.got) from None
            for w in model_warnings:
                for f, flag in flags.items():
                    w = w.replace(f"field '{f}'", f"field '{flag}'")
                s.warnings.append(w)
            upd = {}
            if model:
                upd["solver"] = parsed.solver
            if method:
                upd["method"] = parsed.method
            if step:
                upd.update(step_range=parsed.step_range, step_time=parsed.step_time, ranges=None)
            if max_range:
                upd["max_range"] = parsed.max_range
            given = dict(s.model.given)
            if step:
                given.pop("ranges", None)
                given["step"] = ("--step", step)
            if max_range:
                given["max_range"] = ("--max-range", max_range)
            upd["given"] = given
            s = replace(s, model=replace(s.model, **upd))
        if crosswind or tailwind:
            w = s.wind
            s = replace(s, wind=shotmod.ConstantWind(
                tail=winds["--tailwind"] if tailwind else getattr(w, "tail", 0.0),
                vertical=getattr(w, "vertical", 0.0),
                cross=winds["--crosswind"] if crosswind else getattr(w, "cross", 0.0)))
        with limits.collecting(s.warnings):   # the numerics against the flight, flags applied, before any work
            limits.check_shot_numerics(s)
        shot_src = str(shot_file) if shot_file is not None and not model else src
        solver_field = "--model" if model else "model.solver"
        where = f" (in {shot_file})" if shot_file is not None and model else ""
        # inputs are loaded: the outputs are checked now, before any work
        outs.add_inputs(s.inputs)
        outs.add_inputs({str(model_file): "model file"} if model_file is not None else None)
        if json_out:
            outs.claim_stdout("--json")
        outs.add("--csv", csv_out, text=True)
        outs.add("--rrd", rrd_out)
        if model_file is not None:
            if s.model.solver != "point-mass":
                raise InputError("command line", "--model-file", "the point-mass solver (an extended model is a point-mass model)",
                                 s.model.solver)
            from reconstruct.diagnosis.model_file import simulate_with_model  # deferred: heavy (the library and scipy load only for the command that runs)
            tr = simulate_with_model(s, model_file)
            s.inputs = dict(s.inputs, **{str(model_file): "model file"})
        else:
            try:
                tr = run(s)
            except InputError as exc:
                if exc.field != "aero":
                    raise
                raise InputError(shot_src, solver_field, f"a solver this projectile can fly: {s.model.solver} needs "
                                 f"{exc.expected}, which {s.projectile.name!r}{where} has not", s.model.solver) from None
            except ValueError as exc:   # a solver that cannot take this shot (flat-fire-analytic: a constant Cd)
                raise InputError(shot_src, solver_field, f"a solver that can take this shot{where} ({exc})",
                                 s.model.solver) from None
    except InputError as exc:
        outs.abort()
        _fail(exc, json_out=json_out)
    except ValueError as exc:
        outs.abort()
        _fail(exc, json_out=json_out)

    for w in s.warnings:
        cli_common.say_warning(w)
    result = tr.to_json()
    if s.warnings:
        result["warnings"] = list(s.warnings)
    result["projectile"] = {"name": s.projectile.name, "id": s.projectile.id, "drag": s.projectile.drag.label,
                            "mass_kg": s.projectile.mass, "diameter_m": s.projectile.diameter}
    if s.projectile.twist:
        from reconstruct.projectiles.bullets import aero_for_projectile  # deferred: heavy (the library and scipy load only for the command that runs)
        from reconstruct.physics.stability import stability_report  # deferred: heavy (the library and scipy load only for the command that runs)
        try:
            aero = aero_for_projectile(s.projectile)
        except Exception:
            aero = None
        st = stability_report(s.projectile, s.launch.muzzle_velocity, s.atmosphere, aero)
        if "sg_muzzle" in st:
            result["summary"]["sg_muzzle"] = st["sg_muzzle"]
            result["stability"] = st
            tr.notes.extend(st.get("warnings", []))
    if s.model.solver == "flat-fire":
        dep = flat_fire_departure(s, tolerance_m=0.01)
        result["flat_fire_departure"] = {"tolerance_m": 0.01, "range_m": dep,
                                         "meaning": "first range where flat-fire drop/drift differs from point-mass by more than the tolerance"}
        if dep is not None:
            tr.notes.append(f"flat fire departs from point mass by more than 1 cm beyond {dep:.0f} m")
            result["notes"] = tr.notes
    result["atmosphere"] = s.atmosphere.describe() if hasattr(s.atmosphere, "describe") else str(s.atmosphere)
    result["wind"] = s.wind.describe()
    result["provenance"] = report.provenance(list(s.inputs), settings={
        "solver": s.model.solver, "method": s.model.method, "dt_s": s.model.dt, "rtol": s.model.rtol,
        "max_step_s": s.model.max_step})

    with outs:   # all outputs or none (outputs.py)
        try:
            if csv_out is not None:
                buf = io.StringIO()
                cols = ["t_s", "x_m", "y_m", "z_m", "v_mps", "mach"]
                w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore")
                w.writeheader()
                for p in result["points"]:
                    w.writerow({k: f"{p[k]:.6f}" for k in cols})
                outs.write_text("--csv", buf.getvalue())
            if rrd_out is not None:
                from reconstruct.output.recording import write_trajectories  # deferred: heavy (the library and scipy load only for the command that runs)
                outs.write_with("--rrd", lambda tmp: write_trajectories(
                    tmp, {s.model.solver.replace("-", "_"): tr}, provenance=result["provenance"], atomic=False),
                                isolated=True)   # rerun's writer can block on a full disk: a child, time-limited
            outs.commit()
        except InputError as exc:
            _fail(exc, json_out=json_out)
    if json_out:
        print(report.dumps(result))
        return
    if outs.uses_stdout:   # `--csv -`: stdout holds the CSV alone
        return
    _print_simulation(s, tr, result)


def _fmt(v, spec=".2f"):
    return "—" if v is None else format(v, spec)


def _print_simulation(s, tr, result):
    import numpy as np  # deferred: --help and the --json path need neither numpy here nor Rich's tables
    from rich.table import Table
    out = cli_common.out
    sm = tr.summary
    out.print(f"[bold]{s.projectile.name}[/] — {s.projectile.drag.label}")
    out.print(f"solver {s.model.solver} ({s.model.method}), {result['atmosphere']}, {result['wind']}")
    t = Table(title="Summary", show_header=False)
    for label, key, spec in [("range (return to muzzle height) (m)", "range_m", ".2f"), ("apex (m)", "apex_m", ".3f"),
                             ("time of flight (s)", "tof_s", ".4f"), ("impact velocity (m/s)", "impact_velocity_mps", ".2f"),
                             ("impact angle (deg)", "impact_angle_deg", ".3f"), ("drift (m)", "drift_m", ".3f"),
                             ("muzzle gyroscopic Sg", "sg_muzzle", ".2f")]:
        if key in sm:
            t.add_row(label, _fmt(sm.get(key), spec))
    if "stability" in result:
        st = result["stability"]
        t.add_row("Sg method", st.get("sg_method", ""))
        if "sd_muzzle" in st:
            t.add_row("muzzle dynamic Sd", f"{st['sd_muzzle']:.2f}")
    t.add_row("path ends", sm.get("end", ""))
    out.print(t)
    pts = result["points"]
    if len(pts) > 40:
        sel = np.unique(np.linspace(0, len(pts) - 1, 40).astype(int))
        pts = [pts[i] for i in sel]
    tab = Table(title="Trajectory (shot frame: x downrange, y up, z right)")
    for c in ("t (s)", "x (m)", "y (m)", "z (m)", "v (m/s)", "Mach"):
        tab.add_column(c, justify="right")
    for p in pts:
        tab.add_row(f"{p['t_s']:.3f}", f"{p['x_m']:.1f}", f"{p['y_m']:.3f}", f"{p['z_m']:.3f}",
                    f"{p['v_mps']:.1f}", f"{p['mach']:.3f}")
    out.print(tab)
    for n in tr.notes:
        out.print(f"note: {n}")


@app.command()
def validate(json_out: bool = typer.Option(False, "--json", help="print one JSON object (groups, provenance) on stdout"),
             only: Optional[str] = typer.Option(None, "--only", help="run one group, e.g. 'seed002-table4' "
                                                "(an unknown name lists the groups)"),
             no_diagnosis: bool = typer.Option(False, "--no-diagnosis", help="do not diagnose the tables we cannot reproduce"),
             workers: Optional[int] = typer.Option(None, "--workers", metavar="N", help=WORKERS_HELP),
             scheduler: Optional[str] = typer.Option(None, "--scheduler", metavar="ADDRESS",
                                                     help=SCHEDULER_HELP)):
    """Reproduce the seed papers' tables and print paper value, ours, and the difference."""
    from reconstruct.output import report  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.validation.group import print_results  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.validation.validate import run_all  # deferred: heavy (the library and scipy load only for the command that runs)
    cli_common.announce_compiles()
    try:  # an unknown or empty --only, a missing or damaged reference file (named), a bad --workers / --scheduler
        results = run_all(only=only, progress=cli_common.err, diagnose=not no_diagnosis, workers=workers, scheduler=scheduler)
    except InputError as exc:
        _fail(exc, json_out=json_out)
    if json_out:
        print(report.dumps({"groups": [g.to_json() for g in results], "provenance": report.provenance()}))
        return
    print_results(results, cli_common.out)


def _register_optional():
    """Commands that live in their own modules (one module, one job)."""
    for mod in ("solve", "diagnose", "firing_table", "tui", "bullets", "examples"):
        try:
            m = importlib.import_module(f"reconstruct.cli.{mod}")
        except ModuleNotFoundError as exc:  # a command whose module is not part of this build
            if exc.name != f"reconstruct.cli.{mod}":
                raise
            continue
        m.register(app)


_register_optional()


class Terminated(BaseException):
    """SIGTERM, raised like KeyboardInterrupt so that every cleanup path (temporary outputs) runs."""


class Interrupted(BaseException):
    """SIGINT. Not a KeyboardInterrupt: typer turns that into a silent exit 130 before main() could say what was
    (not) written; cleanup paths catch BaseException, so they still run."""


def _on_sigterm(signum, frame):
    raise Terminated()


def _on_sigint(signum, frame):
    raise Interrupted()


def _written() -> str:
    """What an interrupt leaves: an OutputSet removes its temporaries, so either nothing or a complete set."""
    from reconstruct.output.outputs import committed  # deferred: heavy (the library and scipy load only for the command that runs)
    done = committed()
    return "nothing written" if not done else "after all outputs were written (" + ", ".join(done) + ")"


def main(argv: list[str] | None = None) -> int:
    """The console entry point: no traceback ever reaches the user (exit 70 names a bug, --debug shows it)."""


    args = list(sys.argv[1:] if argv is None else argv)
    json_out = "--json" in args
    debug = "--debug" in args or os.environ.get("RECONSTRUCT_DEBUG") == "1"
    try:
        signal.signal(signal.SIGTERM, _on_sigterm)
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # an ignored SIGINT (nohup) stays ignored
            signal.signal(signal.SIGINT, _on_sigint)
    except ValueError:  # not the main thread (tests calling main() from a worker)
        pass
    try:
        rv = app(args=args, prog_name="reconstruct", standalone_mode=False)
        if rv == cli_common.EXIT_SIGINT:  # typer's silent exit 130 for a KeyboardInterrupt raised elsewhere
            cli_common.say_error(f"interrupted, {_written()}")
        return int(rv or 0) if isinstance(rv, int) else 0
    except typer.Exit as exc:
        return exc.exit_code
    except SystemExit as exc:  # Rich on a broken pipe, sys.exit in a library
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except ClickException as exc:  # usage errors: unknown option, missing argument
        exc.show()
        if json_out:
            cli_common.print_json_error(exc, "usage", exc.exit_code)
        return exc.exit_code
    except (KeyboardInterrupt, Interrupted, typer.Abort):
        cli_common.say_error(f"interrupted, {_written()}")
        return cli_common.EXIT_SIGINT
    except Terminated:
        cli_common.say_error(f"terminated, {_written()}")
        return cli_common.EXIT_SIGTERM
    except InputError as exc:  # a command that let one through: still bad input, not a bug
        cli_common.say_error(str(exc))
        if json_out:
            cli_common.print_json_error(exc)
        return cli_common.EXIT_INPUT
    except BrokenPipeError:  # `reconstruct ... | head`
        return 0
    except Exception as exc:
        if debug or cli_common.state["debug"]:
            traceback.print_exc()
        cli_common.say_error(f"internal error ({type(exc).__name__}: {exc}); this is a bug in reconstruct. "
                             "Run again with --debug (reconstruct --debug COMMAND ...) to see the traceback, "
                             "and please report it.")
        if json_out:
            cli_common.print_json_error(exc, "internal", cli_common.EXIT_INTERNAL)
        return cli_common.EXIT_INTERNAL


def run() -> None:  # pragma: no cover - the console script
    exit_without_teardown(main())


def exit_without_teardown(code: int) -> None:
    """End the process as the interpreter would, less its teardown of every module: once numba, scipy and pint are
    loaded that teardown costs 0.3-0.6 s of CPU and produces nothing. What a teardown would still do is done here:
    the output streams are flushed, non-daemon threads joined and the atexit handlers run (rerun's flush, dask's
    cluster shutdown, multiprocessing's children, tempfile's finalizers); outputs are committed before main returns."""
    import atexit
    import threading
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # a closed pipe (`reconstruct ... | head`): nothing more can be said there
            pass
    shutdown = getattr(threading, "_shutdown", None)   # the interpreter's own first step at exit
    if shutdown is not None:
        shutdown()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):   # what the handlers printed
        try:
            stream.flush()
        except Exception:
            pass
    os._exit(code if isinstance(code, int) else 1)

