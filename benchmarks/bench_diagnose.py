"""Identification rate per effect over the hidden-effect sweep (run by hand, not part of the test run).

    python benchmarks/bench_diagnose.py [--seeds N] [--effects a,b] [--out benchmarks/diagnose_results.md]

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
from tests.test_diagnose import named, recovered, run_case  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--effects", default=None)
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    effects = a.effects.split(",") if a.effects else list(CATALOGUE)
    rows = []
    for e in effects + ["(none)"]:
        n_named = n_rec = n_false = 0
        times = []
        fails = []
        for k in range(a.seeds):
            seed = 1000 + 37 * k
            t0 = time.time()
            if e == "(none)":
                scen = "range" if k % 2 == 0 else "tracking"
                case, res = run_case(None, seed, scenario=scen)
                ok_n = not res["selected"]
                ok_r = ok_n
                extra = len(res["selected"])
            else:
                case, res = run_case(e, seed)
                ok_n = named(res, e)
                ok_r, msg = recovered(case, res, e) if ok_n else (False, "not named")
                extra = len([s for s in res["selected"] if s != e and not (e == "air_density" and s == "drag_scale")])
                if not ok_r:
                    fails.append(f"seed {seed}: {res['selected']} {msg}")
            times.append(time.time() - t0)
            n_named += ok_n
            n_rec += ok_r
            n_false += extra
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
