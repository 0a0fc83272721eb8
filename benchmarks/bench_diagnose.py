"""Identification rate per effect over the hidden-effect sweep (run by hand, not part of the test run).

    python benchmarks/bench_diagnose.py [--seeds N] [--effects a,b] [--out benchmarks/diagnose_results.md]
                                        [--workers N | --scheduler ADDRESS]   (the diagnoses as Dask tasks)

For every effect of the catalogue and N seeds: generate measured data with the effect hidden
(reconstruct.diagnosis.effects.hidden_effect_case), diagnose, and count
  named      the effect is among the selected ones (or, for air_density, reported indistinguishable from the
             selected drag_scale: one bullet on one day cannot separate them),
  recovered  its fitted parameter is within the tolerance of tests/test_diagnose.py::recovered,
  false      effects selected beyond the hidden one,
plus null cases (nothing hidden: the false-alarm rate) and the time per diagnosis.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from reconstruct.diagnosis.effects import CATALOGUE  # noqa: E402
from reconstruct.errors import InputError  # noqa: E402
from reconstruct.scaleout import check_options, iter_tasks  # noqa: E402
from tests.test_diagnose import named, recovered, run_case  # noqa: E402


def draw(task):
    """One diagnosis of the sweep: (effect or "(none)", k) -> (named, recovered, extra effects, seconds, failure)."""
    e, k = task
    seed = 1000 + 37 * k
    t0 = time.time()
    fail = None
    if e == "(none)":
        scen = "range" if k % 2 == 0 else "tracking"
        case, res = run_case(None, seed, scenario=scen)
        ok_n = not res.selected
        ok_r = ok_n
        extra = len(res.selected)
    else:
        case, res = run_case(e, seed)
        ok_n = named(res, e)
        ok_r, msg = recovered(case, res, e) if ok_n else (False, "not named")
        extra = len([s for s in res.selected if s != e and not (e == "air_density" and s == "drag_scale")])
        if not ok_r:
            fail = f"seed {seed}: {res.selected} {msg}"
    return bool(ok_n), bool(ok_r), extra, time.time() - t0, fail


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--effects", default=None)
    ap.add_argument("--out", default=None)
    ap.add_argument("--workers", type=int, default=None, metavar="N",
                    help="run the diagnoses on a local Dask cluster of N worker processes (same table)")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run the diagnoses on the running Dask cluster at ADDRESS, e.g. tcp://HOST:8786")
    a = ap.parse_args(argv)
    try:
        check_options(a.workers, a.scheduler)
    except InputError as exc:
        ap.error(str(exc))
    effects = a.effects.split(",") if a.effects else list(CATALOGUE)
    tasks = [(e, k) for e in effects + ["(none)"] for k in range(a.seeds)]
    # in task order (each draw's seed is its index's): the rows come out per effect, as the draws of one finish
    results = iter_tasks(draw, tasks, workers=a.workers, scheduler=a.scheduler, progress=None)
    rows = []
    for e in effects + ["(none)"]:
        draws = [next(results) for _ in range(a.seeds)]
        n_named = sum(d[0] for d in draws)
        n_rec = sum(d[1] for d in draws)
        n_false = sum(d[2] for d in draws)
        times = [d[3] for d in draws]
        fails = [d[4] for d in draws if d[4]]
        rows.append((e, a.seeds, n_named, n_rec, n_false, sum(times) / len(times), fails))
        print(f"{e:26s} named {n_named}/{a.seeds}  recovered {n_rec}/{a.seeds}  extra effects {n_false}  "
              f"{sum(times) / len(times):5.1f} s/diagnosis", flush=True)
        for f in fails:
            print("    " + f, flush=True)
    if a.out:
        L = ["# Diagnosis: identification rate per effect", "",
             f"`python benchmarks/bench_diagnose.py --seeds {a.seeds}`; seeds 1000 + 37 k. 'named' for (none) = no "
             "effect selected (no false alarm).", "",
             "| effect | draws | named | recovered | extra effects selected | s / diagnosis |", "|---|---|---|---|---|---|"]
        for e, n, nn, nr, nf, t, _ in rows:
            L.append(f"| {e} | {n} | {nn}/{n} | {nr}/{n} | {nf} | {t:.1f} |")
        L.append("")
        for e, *_, fails in rows:
            for f in fails:
                L.append(f"- {e}: {f}")
        Path(a.out).write_text("\n".join(L) + "\n")


if __name__ == "__main__":
    main()
