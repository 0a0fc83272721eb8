"""Every figure of issue 14 in one table, beside the peer's (py-ballisticcalc, cython+rk4) measured in the same run,
with the ratio, the issue's target and pass/fail; printed and written to benchmarks/results.md.

    .venv/bin/python benchmarks/run_all.py [--quick] [--out FILE.md] [--only KEY,KEY] [--list]

It calls the benchmark scripts' own functions (bench_point_mass, bench_six_dof, bench_inverse, bench_startup) and
the commands as whole processes; a figure whose script or function is missing is a row "not measured: why".
The full run takes several minutes of both cores (validate of every group, solves of 100 000 samples for every
example case, a 400 000-sample solve): run it once, in a quiet window. ``--quick`` is a smoke run (small sizes, one
repeat, one case, one validate group): its figures are NOT the issue's (every row says what it measured) and it
writes the table only with ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "tests"))

SHOT = "cases/shot_308_175gr.toml"
RADAR = "cases/sessions/radar_308_crosswind.toml"
DEFAULT_OUT = HERE / "results.md"


class NotMeasured(Exception):
    """A figure this run could not measure (a missing script or function, the peer not installed, an error)."""


@dataclass
class Row:
    key: str
    workload: str
    ours: float | None = None
    peer: float | None = None
    unit: str = ""
    target: str = "—"
    passed: bool | None = None
    higher_is_better: bool = False
    note: str = ""

    def cells(self) -> list[str]:
        ours = "—" if self.ours is None else _fmt(self.ours, self.unit)
        peer = "—" if self.peer is None else _fmt(self.peer, self.unit)
        ratio = "—"
        if self.ours and self.peer:
            faster = self.ours / self.peer if self.higher_is_better else self.peer / self.ours
            ratio = f"{faster:.2f}× faster" if faster >= 1 else f"{1 / faster:.2f}× slower"
        verdict = {True: "pass", False: "**FAIL**", None: "—"}[self.passed]
        return [self.workload, ours, peer, ratio, self.target, verdict, self.note]


def _fmt(v: float, unit: str) -> str:
    if unit == "ms":
        return f"{v:.3f} ms" if v < 10 else f"{v:.1f} ms"
    if unit == "s":
        return f"{v:.3f} s" if v < 10 else f"{v:.1f} s"
    if unit == "/s":
        return f"{v:,.0f}/s"
    if unit == "MB":
        return f"{v:.0f} MB"
    return f"{v:g} {unit}".strip()


# ----------------------------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------------------------
def _import(name: str):
    """A benchmark script as a module, or NotMeasured naming it (another helper may still be writing it)."""
    try:
        return __import__(name)
    except ImportError as exc:
        raise NotMeasured(f"benchmarks/{name}.py not importable ({exc})") from None


def _need(module, attr: str):
    fn = getattr(module, attr, None)
    if fn is None:
        raise NotMeasured(f"benchmarks/{module.__name__}.py has no {attr}")
    return fn


def _exe() -> str:
    exe = ROOT / ".venv" / "bin" / "reconstruct"
    return str(exe) if exe.exists() else "reconstruct"


def _env() -> dict:
    return dict(os.environ, CI="true")   # rerun quiet, as in CI


WRAPPER = r"""
import json, resource, subprocess, sys, time
t = time.perf_counter()
p = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
wall = time.perf_counter() - t
r = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"wall": wall, "cpu": r.ru_utime + r.ru_stime, "rss_kb": r.ru_maxrss, "rc": p.returncode,
                  "err": p.stderr[-400:]}))
"""


def _process(args: list[str], runs: int, warmup: bool = True) -> tuple[float, float, int]:
    """(median wall s, median CPU s, peak RSS MB) of a whole `reconstruct ...` process, after one unmeasured run
    (caches); each run inside a fresh wrapper process, so that the RSS is this command's alone; a failure is
    NotMeasured with its stderr."""
    cmd = [_exe(), *args]
    walls, cpus, rss = [], [], 0
    for k in range(0 if warmup else 1, runs + 1):
        p = subprocess.run([sys.executable, "-c", WRAPPER, *cmd], cwd=ROOT, env=_env(), capture_output=True, text=True)
        r = json.loads(p.stdout)
        if r["rc"] != 0:
            raise NotMeasured(f"`reconstruct {' '.join(args)}` exited {r['rc']}: {r['err'].strip()[-300:]}")
        if k:
            walls.append(r["wall"])
            cpus.append(r["cpu"])
            rss = max(rss, r["rss_kb"])   # kB on Linux
    return statistics.median(walls), statistics.median(cpus), rss // 1024


def _peer_version() -> str:
    try:
        from importlib.metadata import version
        return version("py-ballisticcalc")
    except Exception:
        return "not installed"


# ----------------------------------------------------------------------------------------------------------------
# the figures (each returns rows; NotMeasured turns into a row saying why)
# ----------------------------------------------------------------------------------------------------------------
def one_trajectory(q: bool) -> list[Row]:
    bpm = _import("bench_point_mass")
    ours, theirs = _need(bpm, "one_trajectory")()
    ok = ours <= 0.1 and (theirs is None or theirs / ours >= 2.5)
    return [Row("one_trajectory", "one trajectory, public API `simulate(shot)` (.308 175 gr G7, 1000 m, its summary "
                "and points)", ours, theirs, "ms", "≤ 0.1 ms and ≥ 2.5× faster than the peer", ok,
                note=f"{SHOT} (1° QE, 2 m/s crosswind, 11 points) against the peer's fire() of the same shot; "
                     "bench_point_mass.one_trajectory (medians of interleaved calls)")]


def startup(q: bool) -> list[Row]:
    bs = _import("bench_startup")
    res = _need(bs, "measure")(3 if q else 9, _exe())
    r = res["results"]
    peer = r.get("peer", {}).get("median_s")
    note = f"median of {res['runs']} after one unmeasured run; load {res['load_before']} → {res['load_after']}"
    return [Row("help", "`reconstruct --help`, whole process", r["help"]["median_s"], None, "s", "< 0.15 s",
                r["help"]["median_s"] < 0.15, note=note),
            Row("simulate_cli", f"`reconstruct simulate {SHOT} --json`, whole process", r["simulate"]["median_s"],
                peer, "s", "< 0.35 s", r["simulate"]["median_s"] < 0.35,
                note=note + "; peer: a script (import, one shot, JSON)")]


def six_dof(q: bool) -> list[Row]:
    """bench_six_dof's case (McCoy's M852 to 1000 m, every RK4 step an output point): the whole process and
    simulate(shot) in-process, timed with its own helper."""
    import tempfile

    from reconstruct.flight.simulate import simulate
    from reconstruct.inputs.shot import load_shot
    b6 = _import("bench_six_dof")
    if not hasattr(b6, "CASE") and hasattr(b6, "one_trajectory_seconds"):   # its earlier form
        t = b6.one_trajectory_seconds(n=2 if q else 7) * 1e3
        return [Row("six_dof_inprocess", "6-DOF one trajectory to 1000 m, in-process", t, unit="ms",
                    target="< 20 ms", passed=t < 20, note="bench_six_dof.one_trajectory_seconds (best of n)"),
                Row("six_dof_cli", "6-DOF `simulate` to 1000 m, CLI", note="not measured: bench_six_dof.py has no CASE")]
    case, timed = _need(b6, "CASE"), _need(b6, "timed")
    to = "200 m" if q else "1000 m"
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "six_dof.toml"
        path.write_text(case.replace('max_range = "1000 m"', f'max_range = "{to}"'))
        wall, _, _ = _process(["simulate", str(path)], 1 if q else 5)
        shot = load_shot(path)
    rows = [Row("six_dof_cli", f"6-DOF `simulate` to {to}, CLI (table output), whole process", wall, unit="s",
                target="< 0.5 s" if not q else "(quick; target at 1000 m)", passed=(wall < 0.5) if not q else None,
                note="bench_six_dof.CASE (M852, every RK4 step an output point), median after a warm-up run")]
    simulate(shot)   # the compiled kernels loaded
    med, _ = timed(lambda: simulate(shot), 3 if q else 15)
    rows.append(Row("six_dof_inprocess", f"6-DOF one flight to {to}, in-process `simulate(shot)`", med * 1e3,
                    unit="ms", target="< 20 ms" if not q else "(quick; target at 1000 m)",
                    passed=(med * 1e3 < 20) if not q else None, note="bench_six_dof.CASE and .timed (median)"))
    return rows


def batch(q: bool) -> list[Row]:
    bpm = _import("bench_point_mass")
    run, interleaved, peer = _need(bpm, "batch"), _need(bpm, "interleaved"), _need(bpm, "peer")
    from reconstruct.flight.solvers import point_mass_fast as fast
    from reconstruct.inputs.shot import ModelSettings
    if not fast.available():
        raise NotMeasured("the compiled point-mass engine is not available")
    n = 10_000 if q else 100_000
    pr = peer()
    peer_rate = 1.0 / interleaved([pr[0]], rounds=10)[0] if pr is not None else None
    rows = []
    for dt, label, target in ((ModelSettings().dt, "the default dt", None), (0.015, "dt", 1_000_000)):
        wall, cpu, err_mm = run(n=n, dt=dt, reps=1 if q else 5)
        ok = None if target is None or q else bool(wall >= target and abs(err_mm) <= 0.1)   # quick: 10 000 only
        rows.append(Row(f"batch_{'default' if target is None else '15ms'}",
                        f"batch of {n:,} point-mass trajectories to 1000 m ({label} = {1000 * dt:g} ms)", wall,
                        peer_rate, "/s", "≥ 1 000 000/s, drop at 1000 m within 0.1 mm of the tight reference"
                        if target else "—", ok, higher_is_better=True,
                        note=f"{cpu:,.0f} per CPU second; drop at 1000 m {err_mm:+.4f} mm from the DOPRI5 1e-12 "
                             "reference; bench_point_mass.batch; peer: one call per trajectory (it has no batch)"))
    return rows


def solve(q: bool) -> list[Row]:
    bi = _import("bench_inverse")
    speed = _need(bi, "speed")
    cases = bi.EXAMPLE_CASES[:1] if q else bi.EXAMPLE_CASES
    sizes = (2_000, 5_000) if q else (20_000, 100_000)
    med = speed(cases, sizes, repeats=1 if q else 3)
    rows = []
    for n, limit in zip(sizes, (0.6, 2.0), strict=True):
        worst_case = max(cases, key=lambda c: med[(c, n)])
        worst = med[(worst_case, n)]
        rows.append(Row(f"solve_{n}", f"`solve`, {n:,} samples, slowest of {len(cases)} example case"
                        f"{'s' if len(cases) > 1 else ''}, in-process", worst, unit="s",
                        target=f"< {limit:g} s every case" if not q else f"(quick; target at {20_000 if n == sizes[0] else 100_000:,})",
                        passed=(worst < limit) if not q else None,
                        note=f"slowest: {worst_case}; all: " + ", ".join(f"{c} {med[(c, n)]:.2f}" for c in cases)))
    n = 40_000 if q else 400_000
    _, _, rss = _process(["solve", "cases/outdoor-rifle-wall-300m.toml", "--samples", str(n), "--json"], 1,
                         warmup=False)
    rows.append(Row("solve_memory", f"`solve` peak memory, {n:,} samples (outdoor-rifle-wall-300m), whole process",
                    rss, unit="MB", target="< 500 MB" if not q else "(quick; target at 400 000)",
                    passed=(rss < 500) if not q else None, note="ru_maxrss of the child process"))
    return rows


def validate(q: bool) -> list[Row]:
    args = ["validate", "--json"] + (["--only", "peer-gehtsoft-g7_nowind"] if q else [])
    wall, cpu, _ = _process(args, 1, warmup=not q)
    return [Row("validate", "`validate` " + ("--only peer-gehtsoft-g7_nowind (quick)" if q else "(all groups)") +
                ", CPU of the whole process", cpu, unit="s", target="< 15 s CPU" if not q else "(quick)",
                passed=(cpu < 15) if not q else None, note=f"wall {wall:.1f} s")]


def diagnose(q: bool) -> list[Row]:
    wall, cpu, _ = _process(["diagnose", RADAR, "--json"], 1 if q else 3)
    from reconstruct.diagnosis.diagnose import diagnose as run
    from reconstruct.inputs.observations import load_session
    ses = load_session(ROOT / RADAR)
    run(ses)   # warm-up (tables, compiled kernels)
    times = []
    for _ in range(1 if q else 3):
        t = time.perf_counter()
        run(ses)
        times.append(time.perf_counter() - t)
    inproc = statistics.median(times)
    return [Row("diagnose", "`diagnose` of the radar example, in-process", inproc, unit="s", target="< 0.7 s",
                passed=inproc < 0.7, note=f"{RADAR}; the whole process (`--json`): {wall:.2f} s wall, {cpu:.2f} s CPU")]


FIRST_USE = r"""
import json, sys, time
t0 = time.perf_counter()
import numpy as np
from reconstruct.flight.simulate import simulate
from reconstruct.inputs.shot import load_shot
from reconstruct.flight.shot_path import muzzle_state
from reconstruct.flight.solvers import point_mass_fast as fast, six_dof
from reconstruct.projectiles import bullets
from reconstruct.physics.atmosphere import StandardAtmosphere
from reconstruct import scaleout
stages = {}
t = time.perf_counter(); simulate(load_shot(sys.argv[1])); stages["point mass (simulate)"] = time.perf_counter() - t
p = bullets.load("litz-308-175-smk-g7")
t = time.perf_counter(); fast.crossings(p, StandardAtmosphere(), muzzle_state(800.0, 0.0, 2000), [500.0, 1000.0], dt=0.015)
stages["parallel batch kernel"] = time.perf_counter() - t
shot = load_shot(sys.argv[1])
from reconstruct.inputs.shot import shot_from_dict
s6 = shot_from_dict({"bullet": "mccoy-308-168-m852-6dof", "launch": {"muzzle_velocity": "2600 ft/s",
                     "quadrant_elevation": "1 deg"}, "model": {"max_range": "300 m"}})
t = time.perf_counter(); scaleout.six_dof_monte_carlo(s6, 2, progress=None); stages["6-DOF"] = time.perf_counter() - t
compiled, cached = [], 0
for name, mod in list(sys.modules.items()):
    if not name.startswith("reconstruct"):
        continue
    for attr, d in list(vars(mod).items()):
        if type(d).__name__ not in ("CPUDispatcher", "Dispatcher") or not getattr(d, "signatures", None):
            continue
        hits = sum(d.stats.cache_hits.values()) if hasattr(d, "stats") else 0
        cached += hits
        if len(d.signatures) > hits:
            compiled.append(f"{name}.{attr}")
print(json.dumps({"stages": stages, "compiled": sorted(set(compiled)), "cached": cached,
                  "total_s": time.perf_counter() - t0}))
"""


def first_use(q: bool) -> list[Row]:
    runs = []
    for _ in range(2):   # the first builds any missing cache; the second is "after the first run"
        p = subprocess.run([sys.executable, "-c", FIRST_USE, str(ROOT / SHOT)], cwd=ROOT, env=_env(),
                           capture_output=True, text=True)
        if p.returncode != 0:
            raise NotMeasured(f"first-use probe failed: {p.stderr.strip()[-300:]}")
        runs.append(json.loads(p.stdout.strip().splitlines()[-1]))
    r = runs[-1]
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in r["stages"].items())
    return [Row("first_use", "first use in a new process after the first run: numba functions compiled again",
                len(r["compiled"]), unit="", target="0 (every kernel from its cache)", passed=not r["compiled"],
                note=f"{stages}; {r['cached']} loaded from cache" +
                     (f"; compiled: {', '.join(r['compiled'])}" if r["compiled"] else ""))]


def monte_carlo(q: bool) -> list[Row]:
    from reconstruct import scaleout
    from reconstruct.inputs.shot import shot_from_dict
    shot = shot_from_dict({"bullet": "mccoy-308-168-m852-6dof", "launch": {"muzzle_velocity": "2600 ft/s",
                           "quadrant_elevation": "1 deg"}, "model": {"max_range": "1000 m"}})
    n = 20 if q else 400
    scaleout.six_dof_monte_carlo(shot, 2, progress=None)
    t = time.perf_counter()
    scaleout.six_dof_monte_carlo(shot, n, seed=1, muzzle_velocity_sigma=3.0, muzzle_yaw_rate_sigma=20.0, progress=None)
    per = (time.perf_counter() - t) / n * 1e3
    return [Row("monte_carlo_6dof", f"6-DOF Monte Carlo, {n} flights to 1000 m, in-process, per flight", per,
                unit="ms", note="scaleout.six_dof_monte_carlo (issue: ~27 ms each on one core); on Dask: "
                "--workers / scheduler, same results (docs/scale_out.md)")]


FIGURES = {"one_trajectory": one_trajectory, "startup": startup, "six_dof": six_dof, "batch": batch,
           "solve": solve, "validate": validate, "diagnose": diagnose, "first_use": first_use,
           "monte_carlo": monte_carlo}


def measure(keys, quick: bool, log=print) -> list[Row]:
    rows = []
    for key in keys:
        t = time.perf_counter()
        try:
            got = FIGURES[key](quick)
        except NotMeasured as exc:
            got = [Row(key, key, note=f"not measured: {exc}")]
        except Exception as exc:   # one broken figure does not lose the others
            tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
            got = [Row(key, key, note=f"not measured: error {tb}")]
        rows += got
        log(f"[{time.perf_counter() - t:6.1f} s] {key}: " + "; ".join(
            f"{r.workload[:50]} = {r.cells()[1]}" for r in got), file=sys.stderr, flush=True)
    return rows


def markdown(rows: list[Row], quick: bool, elapsed: float, load_before: str, load_after: str) -> str:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    head = ["# Issue 14: speed, side by side with the peer", "",
            ("**QUICK SMOKE RUN** (`--quick`: small sizes, one repeat; these are NOT the issue's figures)" if quick
             else "`.venv/bin/python benchmarks/run_all.py`") +
            f" — commit {commit or '?'}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
            f"{os.cpu_count()} cores, load average {load_before} → {load_after}, {elapsed / 60:.1f} min; peer "
            f"py-ballisticcalc {_peer_version()} (cython+rk4).", "",
            "| workload | reconstruct | peer | ratio | target | | notes |", "|---|---|---|---|---|---|---|"]
    body = ["| " + " | ".join(c.replace("|", "\\|") for c in r.cells()) + " |" for r in rows]
    n_fail = sum(r.passed is False for r in rows)
    n_pass = sum(r.passed is True for r in rows)
    missing = sum(r.note.startswith("not measured") for r in rows)
    tail = ["", f"{n_pass} pass, {n_fail} fail, {missing} not measured."]
    return "\n".join(head + body + tail) + "\n"


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "?"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a smoke run: small sizes, one repeat (not the figures)")
    ap.add_argument("--out", type=Path, default=None, help=f"Markdown table (default {DEFAULT_OUT.relative_to(ROOT)}; "
                    "--quick writes only with --out)")
    ap.add_argument("--only", default=None, help="comma list of " + ", ".join(FIGURES))
    ap.add_argument("--list", action="store_true", help="list the figures and exit")
    a = ap.parse_args(argv)
    if a.list:
        for k, fn in FIGURES.items():
            print(f"{k:16s} {fn.__name__}")
        return 0
    keys = [k.strip() for k in a.only.split(",")] if a.only else list(FIGURES)
    bad = [k for k in keys if k not in FIGURES]
    if bad:
        ap.error(f"unknown figure {bad[0]!r}: one of {', '.join(FIGURES)}")
    load_before, t0 = _load(), time.perf_counter()
    rows = measure(keys, a.quick)
    text = markdown(rows, a.quick, time.perf_counter() - t0, load_before, _load())
    print(text)
    out = a.out if a.out is not None else (None if a.quick else DEFAULT_OUT)
    if out is not None:
        tmp = out.with_name(out.name + ".tmp")
        tmp.write_text(text)
        os.replace(tmp, out)   # all or nothing
        print(f"written: {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
