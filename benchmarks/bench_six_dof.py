"""6-DOF speed: McCoy's 168 gr to 1000 m (one trajectory; a batch of 1000 with dispersed muzzle yaw rate),
and the step study showing the fast (nutation) mode resolved.  Run: python benchmarks/bench_six_dof.py
(importing it runs nothing: benchmarks/run_all.py calls one_trajectory_seconds)"""

import math
import time
from dataclasses import replace

import numpy as np

from reconstruct.physics import aero as aeromod

from reconstruct.projectiles import bullets
from reconstruct.physics.atmosphere import StandardAtmosphere
from reconstruct.inputs.shot import Launch, ModelSettings, Shot
from reconstruct.flight.solvers import six_dof as S

A = aeromod.mccoy_308_168()
proj = replace(bullets.load("mccoy-308-168-sierra-m852"), diameter=A.diameter)
shot = Shot(proj, StandardAtmosphere(), Launch(792.48, math.radians(0.6), muzzle_height=50.0),
            model=ModelSettings(max_range=1000.0))


def best(f, n=5):
    ts = []
    for _ in range(n):
        t0 = time.perf_counter(); f(); ts.append(time.perf_counter() - t0)
    return min(ts)


def one_trajectory_seconds(steps_per_cycle: float = 25.0, n: int = 5) -> float:
    """Best of n: one 6-DOF trajectory to 1000 m in-process (recorded, Trajectory built), after a warm-up call
    (benchmarks/run_all.py calls this)."""
    S.simulate_6dof(shot, A, muzzle_yaw_rate=(25.0, 0.0), steps_per_cycle=steps_per_cycle)
    return best(lambda: S.simulate_6dof(shot, A, muzzle_yaw_rate=(25.0, 0.0), steps_per_cycle=steps_per_cycle), n)


def main():
    S.simulate_6dof(shot, A, muzzle_yaw_rate=(25.0, 0.0))          # load the cached compiled kernels
    print("step study (muzzle yaw rate 25 rad/s, 1000 m):")
    print(f"{'steps/cycle':>11s} {'dt us':>7s} {'ms':>7s} {'drop m':>10s} {'drift m':>9s} {'1st max yaw':>11s} {'yaw@1000m':>9s}")
    for spc in (10, 20, 25, 40, 80, 160):
        tr = S.simulate_6dof(shot, A, muzzle_yaw_rate=(25.0, 0.0), steps_per_cycle=spc)
        ms = best(lambda spc=spc: S.simulate_6dof(shot, A, muzzle_yaw_rate=(25.0, 0.0), steps_per_cycle=spc), 3) * 1e3
        s = tr.summary
        print(f"{spc:11g} {s['dt_s'] * 1e6:7.1f} {ms:7.1f} {s['end_y_m']:10.5f} {s['drift_m']:9.5f} "
              f"{s['first_max_yaw_deg']:11.4f} {tr.extra['alpha_total_deg'][-1]:9.4f}")

    for spc in (25, 40):
        t1 = best(lambda spc=spc: S.simulate_6dof(shot, A, muzzle_yaw_rate=(25.0, 0.0), steps_per_cycle=spc))
        rng = np.random.default_rng(1)
        N = 1000
        rate = rng.normal(0.0, 25.0, (N, 2))
        yaw = rng.normal(0.0, math.radians(0.3), (N, 2))
        t0 = time.perf_counter()
        out = S.simulate_6dof_batch(shot, A, muzzle_yaw=yaw, muzzle_yaw_rate=rate, steps_per_cycle=spc)
        tb = time.perf_counter() - t0
        z = out["end"][:, 2]
        print(f"steps/cycle {spc}: one trajectory (recorded, Trajectory built) {t1 * 1e3:.1f} ms; batch of {N} "
              f"(dispersed yaw and yaw rate) {tb:.2f} s = {tb / N * 1e3:.1f} ms/trajectory; drift at 1000 m "
              f"{z.mean() * 100:.1f} +- {z.std() * 100:.1f} cm, drop {out['end'][:, 1].mean():.2f} +- {out['end'][:, 1].std():.3f} m")


if __name__ == "__main__":
    main()
