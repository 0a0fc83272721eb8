"""`reconstruct solve CASE.toml`: the inverse solve on the command line (registered into the main typer app).

Exit codes: 0 a result; 3 a result that is a contradiction (the evidence and constraints cannot all hold; outputs are
still written and say so); 2 bad input (a message naming the file, the item and the field on stderr; nothing written).
"""

from __future__ import annotations

import csv
import io
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Optional
from urllib.parse import quote

import typer

from reconstruct.errors import InputError
from reconstruct.cli import common as cli_common

if TYPE_CHECKING:  # numpy, Rich and the figures' module load when the command runs, not for --help
    from rich.console import Console

MODELS = ("point-mass", "mpm", "6dof")
CSV_COLUMNS = ["e_m", "n_m", "u_m", "weight", "branch", "sample", "range_m", "muzzle_height_m",
               "quadrant_elevation_deg", "azimuth_deg", "time_of_flight_s", "impact_speed_mps", "muzzle_velocity_mps",
               "impact_e_m", "impact_n_m", "impact_u_m", "impact_azimuth_deg", "impact_path_angle_deg"]


def samples_csv(res) -> str:
    import numpy as np
    sol = res.solutions
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = [c for c in CSV_COLUMNS if c in sol] + [c for c in ("wind_e_mps", "wind_n_mps", "wind_u_mps") if c in sol] + (["bullet"] if "bullet" in sol else [])
    w.writerow(cols)
    if sol:
        m = np.isfinite(sol["e_m"])
        data = [np.asarray(sol[c])[m] for c in cols]
        for row in zip(*data, strict=True):
            w.writerow([f"{v:.6g}" if isinstance(v, (float, np.floating)) else int(v) for v in row])
    return buf.getvalue()


def report_is_html(report) -> bool:
    """`--report F.html` (or .htm) writes the self-contained HTML report; any other name the Markdown report."""
    return report is not None and str(report) != "-" and Path(report).suffix.lower() in (".html", ".htm")


def figures_folder(figures_dir, report) -> Path | None:
    """Where the figures go: --figures DIR, else `<report stem>_figures/` beside a --report file, else nowhere."""
    if figures_dir is not None:
        return Path(figures_dir)
    if report is not None and str(report) != "-":
        return Path(report).parent / f"{Path(report).stem}_figures"
    return None


def _figure_flag(name: str) -> str:
    return f"--figures ({name})"


def _check_figures_folder(folder: Path, given_by: str) -> bool:
    """Refuse a figures folder that cannot be one; True when it exists already (its files can be checked now)."""
    if folder.exists() and not folder.is_dir():
        raise InputError("command line", given_by, "a folder for the figures (it is a file; it would not be replaced)",
                         str(folder))
    if folder.is_dir():
        return True
    parent = folder.resolve().parent
    if not parent.is_dir():
        raise InputError("command line", given_by, "a figures folder whose parent folder exists", str(folder))
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError("command line", given_by, "a figures folder in a folder this user may write", str(folder))
    return False


def _remove_empty_folder(folder: Path) -> None:
    try:
        folder.rmdir()
    except OSError:  # not empty (someone else's files) or gone: leave it
        pass


def run_solve(case_file: Path, *, samples=None, seed=None, model="point-mass", rrd=None, report_md=None,
              json_out=False, samples_out=None, model_file=None, refine_candidates=None, console_out: Console | None = None, console_err: Console | None = None,
              command: list[str] | None = None, figures_dir=None) -> int:
    from reconstruct.output import report  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.output.case_report import markdown  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.inverse import solve  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.inputs.scene import load_case  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.output.figures import FIGURE_FILES, SCENE_FIGURE_FILES   # names only: matplotlib loads when figures are drawn
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
    cli_common.announce_compiles()

    out = console_out or Console()
    err = console_err or cli_common.err   # one line per error off a terminal, not wrapped at 80 columns
    from reconstruct.output.outputs import OutputSet  # deferred: heavy (the library and scipy load only for the command that runs)
    outs = OutputSet("solve")   # from here on every file read counts as an input no output may replace
    try:
        if model not in MODELS:
            raise InputError("command line", "--model", "one of " + ", ".join(MODELS) +
                             " (mpm / 6dof: point-mass solve, then refinement of the final candidates)", model)
        if refine_candidates is not None and not 8 <= refine_candidates <= 5000:
            raise InputError("command line", "--refine-candidates", "an integer between 8 and 5000", refine_candidates)
        if samples is not None and not 100 <= samples <= 10_000_000:
            raise InputError("command line", "--samples", "an integer between 100 and 10 000 000", samples)
        if seed is not None and seed < 0:
            raise InputError("command line", "--seed", "a non-negative integer", seed)
        case = load_case(case_file)
        scene = len(case.paths) > 1
        if scene:
            for flag, given in (("--model", model != "point-mass"), ("--model-file", model_file is not None)):
                if given:
                    raise InputError("command line", flag, "a case with one bullet path (a scene with several paths "
                                     "is solved with the point-mass model, without a model file)",
                                     f"{len(case.paths)} paths")
        ext_notes = []
        if model_file is not None:
            if len(getattr(case, "bullets", None) or []) > 1:
                raise InputError("command line", "--model-file", "a case with a single bullet (this case lists "
                                 f"{len(case.bullets)} possible bullets)", str(model_file))
            from reconstruct.diagnosis.model_file import apply_to_case, read_model_file  # deferred: heavy (the library and scipy load only for the command that runs)
            case, ext_notes = apply_to_case(case, read_model_file(model_file))
            case.inputs = list(case.inputs) + [str(model_file)]
        if model != "point-mass":
            from reconstruct.inverse import refinement_inputs  # deferred: heavy (the library and scipy load only for the command that runs)
            refinement_inputs(case, model)
        # the outputs are checked once the inputs are known, before any work
        outs.add_inputs({str(case_file): "case file", **({str(model_file): "model file"} if model_file else {})})
        if case.constraints.terrain is not None:
            outs.add_inputs({case.constraints.terrain.path: "terrain grid (constraints.terrain)"})
        outs.add_inputs(case.inputs, "case input (bullet, terrain, profile or drag file)")
        if json_out:
            outs.claim_stdout("--json")
        outs.add("--report", report_md, text=True)
        outs.add("--rrd", rrd)
        outs.add("--samples-out", samples_out, text=True)
        fig_dir = figures_folder(figures_dir, report_md)
        fig_flag = "--figures" if figures_dir is not None else "--report (its figures folder)"
        if fig_dir is not None and _check_figures_folder(fig_dir, fig_flag):
            # an existing folder: every figure file is checked now, before any work
            for name in (SCENE_FIGURE_FILES if scene else FIGURE_FILES):
                outs.add(_figure_flag(name), fig_dir / name)
    except InputError as exc:
        outs.abort()
        from rich.markup import escape  # deferred: rich's progress/markup load only when printing
        err.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False)  # [solver] printed literally
        if json_out:
            cli_common.print_json_error(exc)
        return cli_common.EXIT_INPUT

    with outs, Progress(TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(), console=err,
                        transient=True, disable=not err.is_terminal) as bar:
        task = bar.add_task("solving", total=1.0)

        def progress(stage, frac):
            bar.update(task, description=stage, completed=frac)

        if scene:
            return _run_scene(case, samples, seed, progress, bar, outs, report_md, json_out, command, out, err,
                              fig_dir, fig_flag)
        res = solve(case, samples, seed, progress=progress, model=model, refine_candidates=refine_candidates)
        bar.stop()

        prov = report.provenance(case.inputs, seed=res.summary["samples"]["seed"], command=command, settings={
            "model": model, "method": res.numerics.get("method"), "dt_s": res.numerics.get("dt_s"),
            "samples": res.summary["samples"]["drawn"],
            **({"refinement": {k: res.summary["refinement"].get(k) for k in ("model", "draws", "iterations", "dt_s")}}
               if "refinement" in res.summary else {})})
        result = dict(res.summary)
        if model_file is not None:
            result["model_file"] = {"path": str(model_file), "notes": ext_notes}
        result["provenance"] = prov
        # plausible-but-unusual inputs (limits.py), and the solve's own reliability diagnostics (few effective
        # samples, heavy-tailed weights)
        result["warnings"] = list(getattr(case, "warnings", [])) + list(res.numerics.get("diagnostics", []))
        for w in result["warnings"]:
            cli_common.say_warning(w)
        md = markdown(res, prov)
        fig_files, report_text = {}, md
        if fig_dir is not None:
            from reconstruct.output import figures  # deferred: matplotlib loads only when figures are asked for
            fig_files = figures.render(res)
        if "--report" in outs:
            base = Path(report_md).parent if str(report_md) != "-" else Path.cwd()
            links = {n: quote(Path(os.path.relpath(fig_dir / n, base)).as_posix()) for n in fig_files}
            report_text = markdown(res, prov, figures=links)
            if report_is_html(report_md):
                from reconstruct.output.html_report import html_report  # deferred: markdown-it loads only for HTML
                # the report's images are the vector figures, embedded; nothing is fetched when it is opened
                report_text = html_report(report_text, {links[f"{st}.png"]: (f"{st}.svg", fig_files[f"{st}.svg"])
                                                        for st in ("plan", "side") if f"{st}.png" in links},
                                          title=f"Shooting reconstruction: {res.case.title}")
        def write_rrd(tmp):
            from reconstruct.output.recording_case import write_case_recording  # deferred: heavy (the library and scipy load only for the command that runs)
            write_case_recording(tmp, res, md, prov, seed=res.summary["samples"]["seed"], atomic=False)

        texts = {"--report": report_text} if "--report" in outs else {}
        if "--samples-out" in outs:
            texts["--samples-out"] = samples_csv(res)
        code = _write_outputs(outs, texts, write_rrd, fig_dir, fig_flag, fig_files, err, json_out)
        if code is not None:
            return code
    if json_out:
        print(report.dumps(result))
    elif not outs.uses_stdout:   # `--report -`: stdout holds the report alone
        _print(out, res)
    return 3 if res.status == "contradiction" else 0


def _write_outputs(outs, texts: dict[str, str], write_rrd, fig_dir, fig_flag, fig_files: dict[str, bytes], err,
                   json_out) -> int | None:
    """Write everything built in memory, all or nothing: the texts (flag -> text, in order), the recording
    (``write_rrd(tmp)``, in a time-limited child when --rrd is given), then the figures (a new figures folder exists
    only for the moments before the commit). None when committed, else the exit code (the error printed)."""
    from reconstruct.output.outputs import OutputError, describe_os_error  # deferred: heavy (the library and scipy load only for the command that runs)

    created = False
    try:
        for flag, text in texts.items():
            outs.write_text(flag, text)
        if "--rrd" in outs:
            outs.write_with("--rrd", write_rrd, isolated=True)   # rerun's writer can block on a full disk: a child, time-limited
        if fig_files:
            if not fig_dir.is_dir():
                try:
                    fig_dir.mkdir()
                except OSError as exc:
                    outs.abort()
                    raise OutputError(fig_flag, fig_dir, describe_os_error(exc)) from None
                created = True
            for name, data in fig_files.items():
                if _figure_flag(name) not in outs:
                    outs.add(_figure_flag(name), fig_dir / name)
                outs.write_with(_figure_flag(name), lambda tmp, d=data: Path(tmp).write_bytes(d))
        outs.commit()
        created = False   # committed: the folder holds the figures now
    except InputError as exc:
        from rich.markup import escape  # deferred: rich's progress/markup load only when printing
        err.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False)
        if json_out:
            cli_common.print_json_error(exc)
        return cli_common.EXIT_INPUT
    finally:
        if created:   # nothing was committed: no figures folder of ours stays behind
            outs.abort()
            _remove_empty_folder(fig_dir)
    return None


SCENE_CSV_COLUMNS = ["path"]   # then the one-path columns (samples_csv), empty where a path has none


def scene_samples_csv(sc) -> str:
    """Every path's weighted solutions in one CSV, a ``path`` column first (the weights are each path's own)."""
    per = []
    for ps, res in zip(sc.summary["paths"], sc.paths, strict=True):
        rows = list(csv.reader(io.StringIO(samples_csv(res))))
        per.append((ps["path"], rows[0], rows[1:]))
    cols: list[str] = []
    for _, head, _ in per:
        cols += [c for c in head if c not in cols]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SCENE_CSV_COLUMNS + cols)
    for pid, head, rows in per:
        at = {c: k for k, c in enumerate(head)}
        for r in rows:
            w.writerow([pid] + [r[at[c]] if c in at else "" for c in cols])
    return buf.getvalue()


def _run_scene(case, samples, seed, progress, bar, outs, report_md, json_out, command, out, err, fig_dir=None,
               fig_flag="--figures") -> int:
    """A case with several bullet paths: each solved, then their origins compared (reconstruct.inverse.origins)."""
    from reconstruct.inverse.origins import solve_scene  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.output import report  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.output.scene_report import scene_markdown  # deferred: heavy (the library and scipy load only for the command that runs)

    sc = solve_scene(case, samples, seed, progress=progress)
    bar.stop()
    first = sc.paths[0].summary
    prov = report.provenance(case.inputs, seed=first["samples"]["seed"], command=command, settings={
        "model": "point-mass", "method": first["numerics"].get("method"), "samples": sc.summary["samples_requested"],
        "samples_per_path": sc.summary["samples_per_path"], "paths": [pc for pc in case.paths]})
    result = dict(sc.summary)
    result["provenance"] = prov
    result["warnings"] = list(getattr(case, "warnings", [])) + [
        f"path {ps['path']}: {d}" for ps in sc.summary["paths"] for d in ps["numerics"].get("diagnostics", [])]
    for w in result["warnings"]:
        cli_common.say_warning(w)
    md = scene_markdown(sc, prov)
    fig_files, texts = {}, {}
    if fig_dir is not None:
        from reconstruct.output import figures  # deferred: matplotlib loads only when figures are asked for
        fig_files = figures.render_scene(sc)
    if "--report" in outs:
        base = Path(report_md).parent if str(report_md) != "-" else Path.cwd()
        links = {n: quote(Path(os.path.relpath(fig_dir / n, base)).as_posix()) for n in fig_files}
        texts["--report"] = scene_markdown(sc, prov, figures=links)
        if report_is_html(report_md):
            from reconstruct.output.html_report import html_report  # deferred: markdown-it loads only for HTML
            texts["--report"] = html_report(texts["--report"],
                                            {links["plan.png"]: ("plan.svg", fig_files["plan.svg"])} if fig_files else {},
                                            title=f"Shooting reconstruction: {case.title}")
    if "--samples-out" in outs:
        texts["--samples-out"] = scene_samples_csv(sc)

    def write_rrd(tmp):
        from reconstruct.output.recording_scene import write_scene_recording  # deferred: heavy (rerun)
        write_scene_recording(tmp, sc, md, prov, seed=first["samples"]["seed"], atomic=False)

    code = _write_outputs(outs, texts, write_rrd, fig_dir, fig_flag, fig_files, err, json_out)
    if code is not None:
        return code
    if json_out:
        print(report.dumps(result))
    elif not outs.uses_stdout:
        _print_scene(out, sc)
    return 3 if sc.status == "contradiction" else 0


def _print_scene(out: Console, sc):
    from rich.markup import escape
    from rich.table import Table
    s = sc.summary
    o = s["origin"]
    out.print(f"[bold]{escape(sc.case.title)}[/] ({escape(sc.case.id)}) — {len(s['paths'])} bullet paths")
    names = {ps["projectile"]["name"] for ps in s["paths"]}
    if len(names) == 1:
        out.print(f"bullet: {escape(next(iter(names)))}")
    t = Table(title="Each path on its own", show_header=True)
    for c in ("path",) + (("bullet",) if len(names) > 1 else ()) + ("position E, N, U (m)", "range (m)",
                                                                    "95 % range (m)", "95 % region (m²)"):
        t.add_column(c, justify="right")
    for ps in s["paths"]:
        first = [escape(ps["path"])] + ([escape(ps["projectile"]["name"])] if len(names) > 1 else [])
        if ps["status"] != "ok":
            t.add_row(*first, "contradiction", "", "", "")
            continue
        sh = ps["shooter"]
        e, n, u = sh["position_m"]
        r95 = sh["intervals"]["range_m"]["95"]
        t.add_row(*first, f"{e:.2f}, {n:.2f}, {u:.2f}", f"{sh['range_m']:.1f}", f"{r95[0]:.1f} – {r95[1]:.1f}",
                  f"{sh['region']['area_m2']:.1f}")
    out.print(t)
    out.print(f"[bold]origin:[/] {escape(o.get('verdict', ''))}")
    for h in o.get("hypotheses", [])[:6]:
        g = "; ".join(" + ".join(x) for x in h["groups"])
        ps = h["prior_sensitivity"]
        out.print(f"  {escape(g)}: probability {h['posterior_probability']:.3f} (admissible area x0.25: "
                  f"{ps['area_x0.25']:.3f}, x4: {ps['area_x4']:.3f})")
    for jr in o.get("joint_regions", []):
        ratios = ", ".join(f"{escape(k)} {v:.2f}" for k, v in jr["area_ratio_to_path"].items() if v is not None)
        out.print(f"joint position of {escape(' + '.join(jr['paths']))}: E {jr['position_m'][0]:.2f}, N "
                  f"{jr['position_m'][1]:.2f} m; 95 % region {jr['region']['area_m2']:.1f} m² ({ratios} of each "
                  "path's own)")
    out.print(f"prior: {escape(o['prior']['meaning'])}; {escape(o['prior']['groupings_prior'])}")


def _print(out: Console, res):
    from rich.markup import escape
    from rich.table import Table
    s = res.summary
    what = (f"one of {len(s['bullets'])} possible bullets" if s.get("bullets") else s["projectile"]["name"])
    out.print(f"[bold]{res.case.title}[/] ({res.case.id}) — {what}")
    if s["status"] == "contradiction":
        out.print("[bold red]contradiction:[/] the evidence and the constraints cannot all hold")
        for r in s["contradiction"]["reasons"]:
            out.print(f"  - {r}")
        return
    sh = s["shooter"]
    iv = sh["intervals"]
    t = Table(title="Shooter (muzzle), scene frame ENU", show_header=True)
    for c in ("quantity", "estimate", "50 %", "95 %"):
        t.add_column(c, justify="right")
    e, n, u = sh["position_m"]
    t.add_row("position E, N, U (m)", f"{e:.2f}, {n:.2f}, {u:.2f}", "", "")
    for label, key, spec in (("horizontal range (m)", "range_m", ".1f"), ("muzzle height (m)", "muzzle_height_m", ".2f"),
                             ("QE (deg)", "quadrant_elevation_deg", ".2f"), ("azimuth of fire (deg)", "azimuth_deg", ".2f"),
                             ("time of flight (s)", "time_of_flight_s", ".3f"), ("impact speed (m/s)", "impact_speed_mps", ".0f")):
        i = iv[key]
        t.add_row(label, format(sh[key], spec), f"{format(i['50'][0], spec)} – {format(i['50'][1], spec)}",
                  f"{format(i['95'][0], spec)} – {format(i['95'][1], spec)}")
    out.print(t)
    hl = sh["headline"]
    for q in hl.get("possibilities", []):
        out.print(f"possibility ({100 * q['probability']:.0f} %): E {q['position_m'][0]:.2f}, N {q['position_m'][1]:.2f}, "
                  f"U {q['position_m'][2]:.2f} m, range {q['range_m']:.1f} m")
    reg, r50 = sh["region"], sh["region_50"]
    out.print(f"95 % region (plan view, highest posterior density): {reg['area_m2']:.1f} m² in {len(reg['parts'])} "
              f"part(s); 50 %: {r50['area_m2']:.1f} m²; intervals over the whole posterior")
    out.print(f"prior: {escape(sh['prior']['meaning'])}" + ("" if sh["prior"]["stated_in_case"] else " (default)"))
    los = s.get("line_of_sight")
    if los:
        most = max(los["obstacles"], key=lambda o: o["mass_removed"])
        out.print(f"line of sight: {100 * los['mass_removed']:.1f} % of the posterior removed by "
                  f"{len(los['obstacles'])} obstacle(s)" + (f", most by {escape(most['id'])} "
                                                           f"({100 * most['mass_removed']:.1f} %)"
                                                           if los["mass_removed"] > 0 else ""))
    st = s["straight_line"]
    if st.get("position_m"):
        out.print(f"straight line ({st['status']}): E {st['position_m'][0]:.2f}, N {st['position_m'][1]:.2f}, "
                  f"U {st['position_m'][2]:.2f} m, range {st['range_m']:.1f} m"
                  + (f", {st['offset_from_curved_m']:.2f} m from the curved estimate" if "offset_from_curved_m" in st else ""))
    else:
        out.print(f"straight line: {st.get('note')}")
    for b in s.get("bullets") or []:
        out.print(f"bullet {b['id']}: prior {b['prior']:.2f}, posterior "
                  + (f"{b['posterior']:.3f}" if b["posterior"] is not None else "—")
                  + (f", range {b['range_m']['median']:.1f} m" if "range_m" in b else ""))
    rf = s.get("refinement")
    if rf and rf.get("status") == "ok":
        r = rf["shooter"]
        ch = rf["change_from_point_mass"]
        out.print(f"{rf['model']} refinement ({rf['candidates']} candidates): E {r['position_m'][0]:.2f}, "
                  f"N {r['position_m'][1]:.2f}, U {r['position_m'][2]:.2f} m; QE {r['quadrant_elevation_deg']:.3f} deg, "
                  f"azimuth {r['azimuth_deg']:.3f} deg — moved {ch['horizontal_m']:.2f} m, azimuth "
                  f"{ch['azimuth_deg']['median']:+.3f} deg, QE {ch['quadrant_elevation_deg']['median']:+.3f} deg "
                  "from the point-mass estimate")
    elif rf:
        out.print(f"{rf['model']} refinement: {rf.get('note')}")
    out.print(f"samples {s['samples']['drawn']}, accepted {s['samples']['accepted']}, effective "
              f"{s['samples']['effective']:.0f}; dt {1000 * s['numerics']['dt_s']:.2f} ms, step error "
              f"{s['numerics'].get('step_error_m') or 0:.1e} m")


def register(app: typer.Typer) -> None:
    @app.command("solve")
    def solve_cmd(
        case_file: Path = typer.Argument(..., help="CASE.toml (see docs/solve.md)"),
        samples: Optional[int] = typer.Option(None, "--samples", help="Monte Carlo samples (default 20000)"),
        seed: Optional[int] = typer.Option(None, "--seed", help="random seed (default: [solver] seed or 0)"),
        model: str = typer.Option("point-mass", "--model", help="flight model: point-mass; mpm or 6dof refine the "
                                  "final candidates after the point-mass solve"),
        refine_candidates: Optional[int] = typer.Option(None, "--refine-candidates",
                                                        help="weighted draws refined with --model mpm|6dof (default 128)"),
        rrd: Optional[Path] = typer.Option(None, "--rrd", help="write a rerun recording"),
        report_md: Optional[Path] = typer.Option(None, "--report", help="write the report: Markdown, or one "
                                                 "self-contained HTML file when F ends in .html (figures embedded); "
                                                 "its figures go to --figures, by default F_figures/ beside it"),
        figures_dir: Optional[Path] = typer.Option(None, "--figures", help="write the plan and side views (PNG and "
                                                   "SVG, to scale) into this folder (created if missing; default "
                                                   "<report name>_figures/ beside --report); the report links them"),
        json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout"),
        samples_out: Optional[Path] = typer.Option(None, "--samples-out", help="write the weighted solutions as CSV"),
        model_file: Optional[Path] = typer.Option(None, "--model-file", help="an extended model written by `diagnose --model-file-out`"),
    ):
        """Where was the shooter: reconstruct the muzzle position from the evidence in CASE.toml."""
        code = run_solve(case_file, samples=samples, seed=seed, model=model, rrd=rrd, report_md=report_md,
                         json_out=json_out, samples_out=samples_out, model_file=model_file,
                         refine_candidates=refine_candidates, command=list(sys.argv), figures_dir=figures_dir)
        if code:
            raise typer.Exit(code)
