"""Inverse-solve benchmarks (run by hand: python benchmarks/bench_inverse.py [--cases N]).

1. speed: every example case with 20 000 and 100 000 samples, median of 3 (targets on 2 cores: issue 11 < 2 s and
   < 10 s; issue 14 100 000 < 2 s); a three-path scene at 20 000 samples per path (issue 12: < 10 s);
2. stability: area of the 95 % / 50 % regions and the best estimate across seeds (20 000 samples);
3. calibration: coverage of the 50 % and 95 % regions over many simulated pistol cases whose truth is drawn from
   the evidence model (as in tests/test_inverse.py, which holds it in a 3-sigma binomial band).
"""

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from reconstruct.projectiles import bullets  # noqa: E402
from reconstruct.inverse import solve  # noqa: E402
from reconstruct.inputs.scene import load_case  # noqa: E402


EXAMPLE_CASES = ("outdoor-rifle-wall-300m", "long-shot-tower", "roof-shooter-into-ground",
                 "indoor-pistol-two-perforations", "shooter-behind-fence-with-gap", "car-rear-window-556",
                 "ricochet-road-into-wall")      # the one-path examples (the two-path ones: scene_speed)


def speed(cases=EXAMPLE_CASES, sizes=(20_000, 100_000), repeats=3):
    """Median wall time of solve() in-process per example case and sample count (targets of issue 11: 20 000 < 2 s,
    100 000 < 10 s; issue 14: 100 000 < 2 s), after a warm-up solve (tables, imports, compiled kernels).
    Returns {(case, samples): median s} (benchmarks/run_all.py reads it)."""
    medians = {}
    for name in cases:
        case = load_case(ROOT / "cases" / f"{name}.toml")
        solve(case, 2000, 0)
        for n in sizes:
            times = []
            for _ in range(repeats):
                t = time.perf_counter()
                r = solve(case, n, 1)
                times.append(time.perf_counter() - t)
            print(f"speed: {name:<32} {n:>7} samples  median {np.median(times):6.2f} s  (min {min(times):.2f}; "
                  f"steps {r.numerics.get('steps')}, dt {1000 * r.numerics['dt_s']:.2f} ms, "
                  f"table paths {r.numerics['table_paths']}, roots {r.numerics['roots_integrated']}, "
                  f"Newton-corrected {r.numerics.get('newton_corrected')})", flush=True)
            medians[(name, n)] = float(np.median(times))
    return medians


def scene_speed(samples=20_000, repeats=3):
    """Issue 12's target: a three-path scene, 20 000 samples per path, under 10 s (cases/two-shots-one-balcony.toml
    with a third hole beside the second, measured along the same direction)."""
    import copy
    import tomllib
    from reconstruct.inputs.scene import case_from_dict
    from reconstruct.inverse.origins import solve_scene
    path = ROOT / "cases" / "two-shots-one-balcony.toml"
    doc = tomllib.loads(path.read_text())
    third = copy.deepcopy(doc["evidence"][1])
    third.update(id="H3", path="shot-3", position=["5.600 m", "0.000 m", "3.300 m"])
    doc["evidence"].append(third)
    case = case_from_dict(doc, str(path), path.parent)
    solve_scene(case, 2000, 0)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        sc = solve_scene(case, samples, 1)
        times.append(time.perf_counter() - t)
    o = sc.summary["origin"]
    print(f"scene speed: 3 paths x {samples} samples  median {np.median(times):6.2f} s (min {min(times):.2f}); "
          f"{len(o['hypotheses'])} groupings, best {o['best']['groups']} ({o['best']['posterior_probability']:.2f})",
          flush=True)


def stability(seeds=(1, 2, 3, 4, 5)):
    case = load_case(ROOT / "cases" / "outdoor-rifle-wall-300m.toml")
    a95, a50, pos, rng95 = [], [], [], []
    for s in seeds:
        sh = solve(case, 20_000, s).summary["shooter"]
        a95.append(sum(p["area_m2"] for p in sh["region"]["parts"]))
        a50.append(sum(p["area_m2"] for p in sh["region_50"]["parts"]))
        pos.append(sh["position_m"])
        rng95.append(sh["intervals"]["range_m"]["95"])
    a95, a50, pos, rng95 = map(np.array, (a95, a50, pos, rng95))
    print(f"stability (20 000 samples, {len(seeds)} seeds): 95 % area {a95.mean():.1f} m2 +- "
          f"{100 * a95.std() / a95.mean():.2f} %, 50 % area {a50.mean():.1f} m2 +- {100 * a50.std() / a50.mean():.2f} %, "
          f"best estimate spread {np.linalg.norm(pos.std(axis=0)):.2f} m, 95 % range interval "
          f"[{rng95[:, 0].mean():.1f} +- {rng95[:, 0].std():.2f}, {rng95[:, 1].mean():.1f} +- {rng95[:, 1].std():.2f}] m")


def calibration(n_cases):
    from test_inverse import PISTOL, coverage_run
    pistol = bullets.projectile_from_table(PISTOL, source="bench")
    t = time.perf_counter()
    h95, h50 = coverage_run(pistol, n_cases, seed=101, samples=2000)
    dt = time.perf_counter() - t
    sd95 = math.sqrt(0.95 * 0.05 / n_cases)
    sd50 = math.sqrt(0.25 / n_cases)
    print(f"calibration ({n_cases} simulated cases, 2000 samples each, {dt:.0f} s): 95 % region holds the truth "
          f"{h95}/{n_cases} = {100 * h95 / n_cases:.1f} % (binomial sd {100 * sd95:.1f} %); 50 % region "
          f"{h50}/{n_cases} = {100 * h50 / n_cases:.1f} % (sd {100 * sd50:.1f} %)")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--skip", nargs="*", default=[])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--speed-cases", nargs="*", default=list(EXAMPLE_CASES))
    a = ap.parse_args()
    if "speed" not in a.skip:
        speed(a.speed_cases, repeats=a.repeats)
    if "scene" not in a.skip:
        scene_speed(repeats=a.repeats)
    if "stability" not in a.skip:
        stability()
    if "calibration" not in a.skip:
        calibration(a.cases)
