"""6-DOF speed: McCoy's 168 gr (M852) to 1000 m with every RK4 step as an output point (19 177 points): the compiled
kernel alone, one flight through the public API `simulate(shot)`, the output (points, to_json, the JSON text), and
with --cli the whole process `reconstruct simulate CASE` (table, --json); then the step study showing the fast
(nutation) mode resolved and a batch of 1000 with dispersed muzzle yaw.

    .venv/bin/python benchmarks/bench_six_dof.py [--reps 15] [--cli] [--before COMMIT] [--quick]

--before COMMIT compiles that commit's reconstruct/flight/solvers/six_dof.py in this process and times it
interleaved with today's (same load for both; the outputs are compared bit for bit). Times are wall-clock medians
(min beside them); the load average is printed, the machine is shared. Importing it runs nothing:
benchmarks/run_all.py uses CASE and timed()."""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
import types
from dataclasses import replace
from pathlib import Path

import numpy as np

from reconstruct.flight.shot_path import account_for_requests, end_depth
from reconstruct.flight.simulate import simulate
from reconstruct.flight.solvers import six_dof as S
from reconstruct.inputs import shot as shotmod
from reconstruct.inputs.shot import Launch, ModelSettings, Shot
from reconstruct.output import report
from reconstruct.physics import aero as aeromod
from reconstruct.physics.atmosphere import StandardAtmosphere
from reconstruct.projectiles import bullets

ROOT = Path(__file__).resolve().parent.parent
CASE = """# McCoy's .308 168 gr (M852) 6-DOF to 1000 m; every RK4 step is an output point
title = ".308 168 gr M852 6-DOF, 2600 ft/s, 1 deg QE, 1000 m"
bullet = "mccoy-308-168-m852-6dof"

[launch]
muzzle_velocity = "2600 ft/s"
quadrant_elevation = "1 deg"
azimuth = "90 deg"

[atmosphere]
model = "standard"
altitude = "0 m"

[wind]
cross = "2 m/s"

[model]
solver = "6dof"
max_range = "1000 m"
"""


def timed(f, reps):
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), min(ts)


def line(label, med_min, unit="ms", scale=1e3):
    print(f"  {label:44s} {med_min[0] * scale:8.1f} {unit}  (min {med_min[1] * scale:.1f})")


def module_at(commit: str):
    """six_dof.py of an earlier commit, compiled here (no disk cache) under its own module name."""
    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{commit}:reconstruct/flight/solvers/six_dof.py"],
                         capture_output=True, text=True, check=True).stdout
    m = types.ModuleType(f"six_dof_{commit}")
    m.__file__ = f"six_dof_{commit}.py"
    sys.modules[m.__name__] = m
    exec(compile(src.replace("cache=True", "cache=False"), m.__file__, "exec"), m.__dict__)
    return m


def kernel_call(M, shot):
    r = M.prepare(shot)
    pk = M._pack(r.aero, r.mass, r.env)
    ev_t, ev_y = np.empty(3), np.empty((3, 12))
    off = 0 if "cap0" in M._run_one.py_func.__code__.co_varnames else False   # before: record was a bool
    return lambda: M._run_one(r.y0[0], r.dt, r.t_max, r.x_max, r.h_ground, off, *pk, ev_t, ev_y)


def one_flight(reps: int, before: str | None):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "six_dof_1000m.toml"
        path.write_text(CASE)
        shot = shotmod.load_shot(path)
    deep = replace(shot, launch=replace(shot.launch, muzzle_height=end_depth(shot)))
    tr = simulate(shot)                                  # load the cached compiled kernels
    print(f"one flight to 1000 m, every step an output point ({tr.t.size} points), load {os.getloadavg()[0]:.1f}:")
    line("compiled kernel alone (no record)", timed(kernel_call(S, deep), reps))
    line("simulate(shot), Trajectory built", timed(lambda: simulate(shot), reps))
    line("Trajectory.points()", timed(tr.points, reps))
    line("Trajectory.to_json()", timed(tr.to_json, reps))
    line("report.dumps(to_json()) (the --json text)", timed(lambda: report.dumps(tr.to_json()), max(3, reps // 3)))
    if before:
        B = module_at(before)
        a = account_for_requests(shot, B.simulate_6dof(deep))
        same = (all(np.array_equal(getattr(a, k), getattr(tr, k)) for k in ("t", "pos", "vel", "mach"))
                and all(np.array_equal(a.extra[k], tr.extra[k]) for k in a.extra) and a.summary == tr.summary)
        kb, kn = kernel_call(B, deep), kernel_call(S, deep)
        kb()
        res = {"before kernel": [], "now kernel": [], "before flight": [], "now flight": []}
        for _ in range(reps):   # interleaved: the same load for both
            for k, f in (("before kernel", kb), ("now kernel", kn),
                         ("before flight", lambda: account_for_requests(shot, B.simulate_6dof(deep))),
                         ("now flight", lambda: simulate(shot))):
                t0 = time.perf_counter()
                f()
                res[k].append(time.perf_counter() - t0)
        print(f"interleaved with {before} (outputs bit-identical: {same}), load {os.getloadavg()[0]:.1f}:")
        for k, v in res.items():
            line(k, (statistics.median(v), min(v)))


def cli(reps: int):
    exe = ROOT / ".venv" / "bin" / "reconstruct"
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "six_dof_1000m.toml"
        path.write_text(CASE)
        env = dict(os.environ, CI="true")
        for label, extra in (("table", []), ("--json", ["--json"])):
            argv = [str(exe), "simulate", str(path), *extra]
            subprocess.run(argv, capture_output=True, env=env, check=True)   # warm-up: caches loaded once
            med = timed(lambda argv=argv: subprocess.run(argv, capture_output=True, env=env, check=True), reps)
            line(f"reconstruct simulate CASE ({label}), whole process", med, "s", 1.0)
        print(f"  (load {os.getloadavg()[0]:.1f})")


def mccoy_shot():
    """McCoy's 168 gr with its own coefficient set, 0.6 deg, 1000 m (the step study's shot)."""
    A = aeromod.mccoy_308_168()
    proj = replace(bullets.load("mccoy-308-168-sierra-m852"), diameter=A.diameter)
    return A, Shot(proj, StandardAtmosphere(), Launch(792.48, math.radians(0.6), muzzle_height=50.0),
                   model=ModelSettings(max_range=1000.0))


def one_trajectory_seconds(steps_per_cycle: float = 25.0, n: int = 5) -> float:
    """Best of n: one 6-DOF trajectory to 1000 m in-process (recorded, Trajectory built), after a warm-up call
    (benchmarks/run_all.py's fallback; it times CASE with timed())."""
    A, shot = mccoy_shot()
    S.simulate_6dof(shot, A, muzzle_yaw_rate=(25.0, 0.0), steps_per_cycle=steps_per_cycle)
    return timed(lambda: S.simulate_6dof(shot, A, muzzle_yaw_rate=(25.0, 0.0), steps_per_cycle=steps_per_cycle), n)[1]


def step_study():
    A, shot = mccoy_shot()
    S.simulate_6dof(shot, A, muzzle_yaw_rate=(25.0, 0.0))
    print("step study (muzzle yaw rate 25 rad/s, 1000 m):")
    print(f"{'steps/cycle':>11s} {'dt us':>7s} {'ms':>7s} {'drop m':>10s} {'drift m':>9s} {'1st max yaw':>11s} {'yaw@1000m':>9s}")
    for spc in (10, 20, 25, 40, 80, 160):
        tr = S.simulate_6dof(shot, A, muzzle_yaw_rate=(25.0, 0.0), steps_per_cycle=spc)
        ms = timed(lambda spc=spc: S.simulate_6dof(shot, A, muzzle_yaw_rate=(25.0, 0.0), steps_per_cycle=spc), 3)[1] * 1e3
        s = tr.summary
        print(f"{spc:11g} {s['dt_s'] * 1e6:7.1f} {ms:7.1f} {s['end_y_m']:10.5f} {s['drift_m']:9.5f} "
              f"{s['first_max_yaw_deg']:11.4f} {tr.extra['alpha_total_deg'][-1]:9.4f}")
    for spc in (25, 40):
        rng = np.random.default_rng(1)
        N = 1000
        rate = rng.normal(0.0, 25.0, (N, 2))
        yaw = rng.normal(0.0, math.radians(0.3), (N, 2))
        t0 = time.perf_counter()
        out = S.simulate_6dof_batch(shot, A, muzzle_yaw=yaw, muzzle_yaw_rate=rate, steps_per_cycle=spc)
        tb = time.perf_counter() - t0
        z = out["end"][:, 2]
        print(f"steps/cycle {spc}: batch of {N} (dispersed yaw and yaw rate) {tb:.2f} s = {tb / N * 1e3:.1f} "
              f"ms/trajectory; drift at 1000 m {z.mean() * 100:.1f} +- {z.std() * 100:.1f} cm, drop "
              f"{out['end'][:, 1].mean():.2f} +- {out['end'][:, 1].std():.3f} m")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=15)
    ap.add_argument("--cli", action="store_true", help="also time the whole process (table and --json)")
    ap.add_argument("--before", metavar="COMMIT", help="time that commit's six_dof.py beside today's")
    ap.add_argument("--quick", action="store_true", help="leave out the step study and the batch")
    a = ap.parse_args()
    one_flight(a.reps, a.before)
    if a.cli:
        cli(max(3, a.reps // 3))
    if not a.quick:
        step_study()


if __name__ == "__main__":
    main()
