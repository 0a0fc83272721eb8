"""Point-mass speed and agreement, side by side with py-ballisticcalc (compiled engine), in one run.

Case (issue 2): .308 175 gr, G7 BC 0.243, 2600 ft/s, ICAO standard atmosphere, level bore, to 1000 m.
Issue 14 item 2: one trajectory through the public API, simulate(cases/shot_308_175gr.toml) (1 deg, 2 m/s crosswind,
every 100 m to 1000 m, its summary and output points) against the peer's fire() of the same shot.
Issue 14 item 5: a batch of point-mass trajectories at dt 15 ms (trajectories/s, wall and per CPU second, so a loaded
machine shows as such), the drop at 1000 m against the tight reference.
Run:  .venv/bin/pip install 'py-ballisticcalc[exts]' && .venv/bin/python benchmarks/bench_point_mass.py
py-ballisticcalc is installed only for this benchmark (it is not a dependency of reconstruct).
"""

from __future__ import annotations

import os
import statistics
import time
import warnings
from pathlib import Path

import numpy as np

from reconstruct.projectiles import bullets
from reconstruct.physics.atmosphere import StandardAtmosphere
from reconstruct.flight.integrate import Event, integrate
from reconstruct.flight.shot_path import muzzle_state
from reconstruct.flight.solvers import point_mass_fast as fast
from reconstruct.flight.solvers.point_mass import PointMass

MV = 2600 * 0.3048
STATIONS = [500.0, 1000.0]


def timeit(fn, reps):
    fn()
    t = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t) / reps


def median_time(fn, reps):
    """(median wall s, median process CPU s) of ``reps`` calls after one warm-up."""
    fn()
    wall, cpu = [], []
    for _ in range(reps):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return statistics.median(wall), statistics.median(cpu)


def load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


CASE = Path(__file__).resolve().parent.parent / "cases" / "shot_308_175gr.toml"


def peer_case():
    """The peer's fire() of cases/shot_308_175gr.toml: 1 deg, 2 m/s crosswind, every 100 m to 1000 m."""
    try:
        from py_ballisticcalc import (Ammo, Angular, Atmo, Calculator, Distance, DragModel, Shot, TableG7,
                                      Velocity, Weapon, Weight, Wind)
    except ImportError:
        return None
    warnings.simplefilter("ignore")
    import logging
    logging.getLogger("py_balcalc").setLevel(logging.WARNING)
    dm = DragModel(0.243, TableG7, Weight.Grain(175), Distance.Inch(0.308), Distance.Inch(1.24))
    calc = Calculator(engine="cythonized_rk4_engine")
    shot = Shot(ammo=Ammo(dm, Velocity.FPS(2600)), atmo=Atmo.icao(), weapon=Weapon(sight_height=Distance.Meter(0)),
                relative_angle=Angular.Degree(1), winds=[Wind(Velocity.MPS(2), Angular.Degree(90))])
    return lambda: calc.fire(shot, Distance.Meter(1000), Distance.Meter(100))


def interleaved(fns, rounds: int = 40, calls: int = 25):
    """Median wall time per call of each of ``fns``, measured in alternating rounds of ``calls`` calls, so a load that
    comes and goes on a shared machine falls on all of them alike."""
    for fn in fns:
        fn()
    times = [[] for _ in fns]
    for _ in range(rounds):
        for fn, ts in zip(fns, times, strict=True):
            for _ in range(calls):
                t = time.perf_counter()
                fn()
                ts.append(time.perf_counter() - t)
    return [statistics.median(ts) for ts in times]


def one_trajectory():
    """Issue 14 item 2: (ours ms, peer ms or None), medians of interleaved calls."""
    from reconstruct.flight.simulate import simulate
    from reconstruct.inputs.shot import load_shot
    shot = load_shot(CASE)
    pr = peer_case()
    if pr is None:
        return interleaved([lambda: simulate(shot)])[0] * 1e3, None
    ours, theirs = interleaved([lambda: simulate(shot), pr])
    return ours * 1e3, theirs * 1e3


def batch(n: int = 100_000, dt: float = 0.015, reps: int = 5):
    """Issue 14 item 5: (trajectories/s wall, trajectories/s per CPU second, drop error at 1000 m in mm) of
    fast.crossings on ``n`` level-bore trajectories (muzzle speeds spread +-1 %) at step ``dt``."""
    p, atm = bullets.load("litz-308-175-smk-g7"), StandardAtmosphere()
    y0 = muzzle_state(MV * np.linspace(0.99, 1.01, n), 0.0, n)
    wall, cpu = median_time(lambda: fast.crossings(p, atm, y0, STATIONS, dt=dt), reps)
    _, y = fast.crossings(p, atm, muzzle_state(MV, 0.0), STATIONS, dt=dt)
    return n / wall, n / cpu, 1000 * (y[0, -1, 1] - reference()[STATIONS[-1]][1])


def reference():
    """Tight-tolerance DOPRI5 on the numpy integrator (steps capped at 2 ms)."""
    p = bullets.load("litz-308-175-smk-g7")
    model = PointMass(p, StandardAtmosphere())
    ev = [Event(f"x{x}", lambda t, y, i, x=x: y[:, 0] - x, direction=1) for x in STATIONS]
    ev.append(Event("end", lambda t, y, i: y[:, 0] - 1001.0, terminal=True, direction=1))
    sol = integrate(model, 0.0, muzzle_state(MV, 0.0), 5.0, method="dopri5", rtol=1e-12, atol=1e-12,
                    max_step=0.002, events=ev)
    return {x: sol.events[f"x{x}"].y[0] for x in STATIONS}


def peer():
    try:
        from py_ballisticcalc import (Ammo, Angular, Atmo, Calculator, Distance, DragModel, Shot, TableG7,
                                      Velocity, Weapon, Weight)
    except ImportError:
        return None
    warnings.simplefilter("ignore")
    import logging
    logging.getLogger("py_balcalc").setLevel(logging.WARNING)
    dm = DragModel(0.243, TableG7, Weight.Grain(175), Distance.Inch(0.308), Distance.Inch(1.24))
    ammo = Ammo(dm, Velocity.FPS(2600))
    calc = Calculator(engine="cythonized_rk4_engine")
    shot = Shot(ammo=ammo, atmo=Atmo.icao(), weapon=Weapon(sight_height=Distance.Meter(0)), relative_angle=Angular.Degree(0))

    def run():
        return calc.fire(shot, Distance.Meter(1000), Distance.Meter(500))

    r = run()
    vals = {}
    for p in r.trajectory:
        x = p.distance >> Distance.Meter
        if round(x) in (500, 1000):
            vals[float(round(x))] = (p.height >> Distance.Meter, p.velocity >> Velocity.MPS)
    return run, vals


def issue14():
    """The two issue-14 figures, beside the peer in the same run (the table in benchmarks/README.md)."""
    print(f"\nissue 14 ({load()}, {os.cpu_count()} CPUs)")
    ours, theirs = one_trajectory()
    ratio = f"{theirs / ours:.2f}x faster than the peer" if theirs else "peer not installed"
    print(f"  one trajectory, simulate({CASE.name}) with summary and 11 points: {ours:.3f} ms; "
          f"py-ballisticcalc fire() of the same shot {theirs:.3f} ms: {ratio} (target <= 0.1 ms, >= 2.5x)")
    pr = peer()
    peer_rate = 1.0 / interleaved([pr[0]], rounds=10)[0] if pr is not None else None
    for dt in (0.015,):
        wall, cpu, err = batch(dt=dt)
        print(f"  batch of 100 000 at dt {1000 * dt:g} ms: {wall:,.0f} trajectories/s wall, {cpu:,.0f} per CPU second "
              f"(x 2 CPUs = {2 * cpu:,.0f}/s if both were free); peer {peer_rate:,.0f}/s (one call per trajectory): "
              f"{wall / peer_rate:.0f}x; drop at 1000 m {err:+.4f} mm from the reference (target >= 1 000 000/s, "
              f"0.1 mm)")
    print(f"  ({load()} after)")


def main():
    p = bullets.load("litz-308-175-smk-g7")
    atm = StandardAtmosphere()
    ref = reference()
    print("case: .308 175 gr, G7 BC 0.243, 2600 ft/s, ICAO, level bore, to 1000 m")
    print(f"reference (DOPRI5 rtol 1e-12, steps <= 2 ms): drop@500 {ref[500.0][1]:.5f} m, drop@1000 {ref[1000.0][1]:.5f} m, "
          f"v@1000 {np.linalg.norm(ref[1000.0][3:]):.4f} m/s")
    print(f"\n{'engine':42s} {'N':>7s} {'time':>10s} {'traj/s':>11s}")
    for N in (1, 1000, 100_000):
        y0 = muzzle_state(MV, 0.0, N)
        if fast.available():
            dt = timeit(lambda y0=y0: fast.crossings(p, atm, y0, STATIONS, dt=0.015), 3 if N > 1000 else 30)
            print(f"{'reconstruct compiled RK4 15 ms':42s} {N:7d} {dt * 1e3:8.3f}ms {N / dt:11.0f}")
        if N <= 1000:
            model = PointMass(p, atm)
            ev = [Event("end", lambda t, y, i: y[:, 0] - 1000.0, terminal=True, direction=1)]
            dt = timeit(lambda model=model, y0=y0, ev=ev: integrate(model, 0.0, y0, 5.0, method="rk4", dt=0.015, events=ev), 3)
            print(f"{'reconstruct numpy RK4 15 ms':42s} {N:7d} {dt * 1e3:8.3f}ms {N / dt:11.0f}")
    pr = peer()
    if pr is not None:
        run, vals = pr
        dt = timeit(run, 30)
        print(f"{'py-ballisticcalc cythonized_rk4 (1 call)':42s} {1:7d} {dt * 1e3:8.3f}ms {1 / dt:11.0f}")
    t, y = fast.crossings(p, atm, muzzle_state(MV, 0.0), STATIONS, dt=0.015) if fast.available() else (None, None)
    print("\nagreement at 500 m and 1000 m")
    for j, x in enumerate(STATIONS):
        line = f"  {x:6.0f} m  ref drop {ref[x][1]:10.5f} m  v {np.linalg.norm(ref[x][3:]):9.4f} m/s"
        if y is not None:
            line += f" | fast: d(drop) {1000 * (y[0, j, 1] - ref[x][1]):+.4f} mm  d(v) {np.linalg.norm(y[0, j, 3:]) - np.linalg.norm(ref[x][3:]):+.5f} m/s"
        if pr is not None and x in vals:
            h, v = vals[x]
            line += (f" | py-ballisticcalc drop {h:.5f} m ({100 * (h - ref[x][1]) / ref[x][1]:+.3f} %), "
                     f"v {v:.4f} ({100 * (v - np.linalg.norm(ref[x][3:])) / np.linalg.norm(ref[x][3:]):+.3f} %)")
        print(line)


if __name__ == "__main__":
    main()
    issue14()
