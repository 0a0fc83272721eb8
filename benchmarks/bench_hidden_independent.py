"""Identification and false-alarm rates of the diagnosis on hidden-effect sessions whose truth is another model
(issue 13 item 1; the truths are benchmarks/independent_sessions.py's). Run by hand, not part of the test run:

    nice python benchmarks/bench_hidden_independent.py [--draws 20] [--effects a,b,null] [--jobs 1]
        [--out benchmarks/hidden_independent_results.md]

Per effect (spin drift once per 6-DOF coefficient set) and for the null sessions (range, tracking, rocket 6-DOF in
turn), over ``--draws`` draws (seed 20260 + 1009 k + a per-row offset; draw k of every row before draw k + 1 of
any), each diagnosed with ``diagnose(session, loso=False, bootstrap=0)``:
  named      the effect is selected (air_density: or reported indistinguishable from the selected drag_scale;
             '+n indist.': n more draws reported indistinguishable from a selected effect);
             for the null rows: nothing selected (1 - false-alarm rate);
  within 2 se  |fitted - equivalent truth| <= 2 standard errors of the fit and the standard error <= |truth| / 2
             (a standard error as large as the size recovers nothing); the equivalent size of each family is
             defined in independent_sessions.py; unit slips: the right factor; lift_factor: no equivalent, '-';
  extra      effects selected beyond the hidden one (and its indistinguishable partner): 'present' = physically in
             the truth (e.g. a drag effect of the 6-DOF's yaw drag), 'absent' = not in the truth;
  confident wrong  an absent effect is selected while the diagnosis reports no unexplained structure;
  remains    unexplained.remains is true;
  s          wall time of the diagnosis (the truth's generation not included).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import numpy as np  # noqa: E402

from independent_sessions import NULL_KINDS, families, independent_case, null_case  # noqa: E402
from reconstruct.diagnosis.diagnose import diagnose  # noqa: E402
from reconstruct.diagnosis.effects import CATALOGUE  # noqa: E402
from reconstruct.inputs.observations import session_from_dict  # noqa: E402

PARTNERS = {"air_density": {"drag_scale"}}   # one bullet on one day cannot separate them (SEPARATE_BY)


def rows_to_run(effects: list[str]) -> list[tuple[str, str]]:
    """(effect or 'null', family or null kind) rows of the table."""
    out = []
    for e in effects:
        if e == "null":
            out.append(("null", "all"))
        else:
            out += [(e, f) for f in families(e)]
    return out


def _named(res, effect) -> bool:
    if effect in res.selected:
        return True
    return any(effect in g.effects and set(g.effects) & set(res.selected) & PARTNERS.get(effect, set())
               for g in res.indistinguishable)


def _fitted(res, effect):
    for d in res.selected_detail:
        if d.effect == effect:
            return d
    for d in res.selected_detail:
        if d.effect in PARTNERS.get(effect, set()):
            return d
    return None


def compare(case, res, effect) -> tuple[bool | None, float | None, str]:
    """(within 2 se, |fit - truth| / se, text); None where the family has no equivalent size."""
    truth = case["truth"]["values"][effect]
    d = _fitted(res, effect)
    if d is None:
        return False, None, "not fitted"
    p, se = d.parameters, d.standard_errors or {}
    if CATALOGUE[effect].discrete:
        ok = abs(p["factor"] / truth["factor"] - 1) < 1e-6
        return ok, None, f"factor {p['factor']:.5g} vs {truth['factor']:.5g}"
    if effect == "lift_factor":
        return None, None, f"F_l(proxy) - 1 = {p['fraction']:.3g}; 6-DOF F_l {truth['_F_l']:.3g} (no equivalent)"
    if effect == "boost_attitude_lag":
        return None, None, f"L = {p['length']:.3g} ± {se.get('length', math.nan):.2g} m (no equivalent: {truth['_physical']})"
    if effect == "spin_drift":
        a, sa = p["accel_over_g"], se.get("accel_over_g")
        s = abs(sa / a * d.drift_m) if sa and a else float("nan")
        fit, tv, k = d.drift_m, truth["drift_m"], "drift_m"
    else:
        k = {"drag_mach_shape": "slope_per_mach", "drag_factor_vs_elevation": "k0"}.get(effect)
        if k is None:
            k = next(n for n in truth if not n.startswith("_"))
        if k not in p:      # air_density fitted as its partner drag_scale: the same fraction
            k2 = "fraction"
            fit, s = p[k2], se.get(k2)
        else:
            fit, s = p[k], se.get(k)
        tv = truth[k]
    s = float(s) if s is not None else float("nan")
    z = abs(fit - tv) / s if s and np.isfinite(s) and s > 0 else float("inf")
    # a standard error as large as the size itself recovers nothing: within 2 se counts only when se <= |truth| / 2
    informative = bool(np.isfinite(s) and s <= 0.5 * abs(tv))
    return bool(z <= 2.0 and informative), float(z), (f"{k} {fit:.4g} ± {s:.2g} vs equivalent {tv:.4g}"
                                                      + ("" if informative else " (se > |truth|/2: size not determined)"))


def one_draw(job) -> dict:
    effect, family, k = job
    seed = draw_seed(effect, family, k)
    rng = np.random.default_rng(seed)
    t0 = time.time()
    if effect == "null":
        kind = NULL_KINDS[k % len(NULL_KINDS)]
        case = null_case(kind, rng)
        family = f"null-{kind}"
    else:
        case = independent_case(effect, rng, family=family)
    t_gen = time.time() - t0
    ses = session_from_dict(case["session"], f"independent-{effect}-{family}-{seed}", rows=case["rows"])
    t0 = time.time()
    try:
        res = diagnose(ses, loso=False, bootstrap=0)
    except Exception as exc:   # a diagnosis failure is a finding: record it, do not stop the sweep
        return {"effect": effect, "family": family, "seed": seed, "error": f"{type(exc).__name__}: {exc}",
                "t": time.time() - t0, "t_gen": t_gen}
    t_diag = time.time() - t0
    remains = bool(res.unexplained.get("remains")) if res.unexplained else False
    hidden = set() if effect == "null" else {effect} | PARTNERS.get(effect, set())
    # present in the truth: the family's list, and whatever the diagnosis reports indistinguishable from a present
    # or the hidden effect (one session cannot tell them apart: naming either is not a false alarm)
    present = set(case["truth"].get("present", []))
    for g in res.indistinguishable:
        if set(g.effects) & (present | hidden):
            present |= set(g.effects)
    # a wind named in turbulent air (nulls, other-base) of the size of the layers' mean over the path (within 2 of
    # its standard errors; independent_sessions.wind_equivalents) is a detection of real air, not a false alarm
    turbulence = case["truth"].get("turbulence", {})
    detected = []
    for d in res.selected_detail:
        if d.effect in turbulence and d.effect not in hidden:
            (name, eq), = turbulence[d.effect].items()
            fit, se = d.parameters.get(name), (d.standard_errors or {}).get(name)
            if fit is not None and se and abs(fit - eq) <= 2.0 * se:
                present.add(d.effect)
                detected.append(d.effect)
    extra = [s for s in res.selected if s not in hidden]
    # an absent effect the report itself calls confounded with a present or the hidden one (the session fixes only
    # what the two do together, and the report says so) is counted apart, not as a confident claim
    covered = present | hidden
    confounded_with = {n for c in res.confounded for n in c.effects if set(c.effects) & covered}
    absent_confounded = [s for s in extra if s not in present and s in confounded_with]
    absent = [s for s in extra if s not in present and s not in confounded_with]
    indist = [list(g.effects) for g in res.indistinguishable]
    out = {"effect": effect, "family": family, "seed": seed, "selected": list(res.selected), "remains": remains,
           "extra": extra, "absent": absent, "absent_confounded": absent_confounded,
           "confounded": [[*c.effects, c.correlation] for c in res.confounded], "turbulence_detected": detected,
           "turbulence": turbulence,
           "confident_wrong": bool(absent) and not remains,
           "t": t_diag, "t_gen": t_gen, "verdict": res.verdict, "indistinguishable": indist,
           "fits": {d.effect: {k: [float(v), float((d.standard_errors or {}).get(k) or math.nan)]
                               for k, v in d.parameters.items() if isinstance(v, (int, float))}
                    for d in res.selected_detail},
           "truth": {k: v for k, v in case["truth"].get("values", {}).get(effect, {}).items()
                     if isinstance(v, (int, float, str))} if effect != "null" else {}}
    if effect == "null":
        out["named"] = not res.selected
        out["named_indist"] = False
        out["within"], out["z"], out["text"] = None, None, ""
    else:
        out["named"] = _named(res, effect)
        # reported indistinguishable from a selected effect (one session cannot separate them; the report says
        # which measurement would): counted apart from named
        out["named_indist"] = not out["named"] and any(effect in g and set(g) & set(res.selected) for g in indist)
        if out["named"]:
            out["within"], out["z"], out["text"] = compare(case, res, effect)
        else:
            out["within"], out["z"], out["text"] = False, None, "not named"
    return out


def draw_seed(effect, family, k) -> int:
    return 20260 + 1009 * k + hash_offset(effect, family)


def hash_offset(effect, family) -> int:
    """A stable per-row seed offset (Python's hash() is salted per process)."""
    return sum((i + 1) * ord(c) for i, c in enumerate(f"{effect}/{family}")) % 997


def summarize(recs: list[dict]) -> dict:
    ok = [r for r in recs if "error" not in r]
    n = len(recs)
    comp = [r for r in ok if r["within"] is not None]
    return {"n": n, "errors": n - len(ok), "named": sum(r["named"] for r in ok),
            "named_indist": sum(bool(r.get("named_indist")) for r in ok),
            "within": sum(bool(r["within"]) for r in comp) if comp or not ok else None,
            "n_within": len(comp) if any(r["effect"] != "null" for r in ok) else 0,
            "no_equivalent": all(r["within"] is None for r in ok if r["named"]) and any(r["named"] for r in ok),
            "extra_present": Counter(s for r in ok for s in r["extra"]
                                     if s not in r["absent"] and s not in r.get("absent_confounded", [])),
            "extra_absent": Counter(s for r in ok for s in r["absent"]),
            "extra_confounded": Counter(s for r in ok for s in r.get("absent_confounded", [])),
            "turbulence": Counter(s for r in ok for s in r.get("turbulence_detected", [])),
            "confident_wrong": sum(r["confident_wrong"] for r in ok),
            "remains": sum(r["remains"] for r in ok),
            "t": float(np.mean([r["t"] for r in recs])) if recs else math.nan,
            "t_gen": float(np.mean([r["t_gen"] for r in recs])) if recs else math.nan}


def _present_text(s: dict) -> str:
    """The present extras, each with how many of them were the turbulence's mean wind."""
    turb = s["turbulence"]
    return ", ".join(f"{k} ×{v}" + (f" ({turb[k]} turb.)" if turb.get(k) else "")
                     for k, v in s["extra_present"].most_common()) or "0"


def _counter_text(c: Counter) -> str:
    return ", ".join(f"{k} ×{v}" for k, v in c.most_common()) or "0"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--draws", type=int, default=20)
    ap.add_argument("--effects", default=None, help="comma-separated catalogue names and/or 'null' (default: all)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "hidden_independent_results.md"))
    ap.add_argument("--records", default=None, help="write the per-draw records to this JSON file")
    ap.add_argument("--resume", default=None, help="a records file whose draws are reused (and written again)")
    ap.add_argument("--render", default=None, help="comma-separated record files: write the table from them, no run")
    a = ap.parse_args(argv)
    if a.render:
        allrecs, runs = [], []
        for f in a.render.split(","):
            d = json.loads(Path(f).read_text())
            allrecs += d["records"]
            runs.append(d["run"])
        table, recs = [], {}
        for r in allrecs:
            key = (r["effect"], "all" if r["effect"] == "null" else r["family"])
            if key not in recs:
                table.append(key)
                recs[key] = []
            recs[key].append(r)
        write(a, table, recs, sum(x["wall"] for x in runs), runs)
        return
    effects = a.effects.split(",") if a.effects else list(CATALOGUE) + ["null"]
    for e in effects:
        if e != "null" and e not in CATALOGUE:
            ap.error(f"unknown effect {e!r}")
    table = rows_to_run(effects)
    # draw k of every row before draw k + 1 of any: a run stopped early has about as many draws of each row
    jobs = [(e, f, k) for k in range(a.draws) for e, f in table]
    t_start = time.time()
    recs: dict[tuple, list] = {(e, f): [] for e, f in table}
    if a.resume:     # the draws already in a records file are taken from it, not run again
        for r in json.loads(Path(a.resume).read_text())["records"]:
            key = (r["effect"], "all" if r["effect"] == "null" else r["family"])
            if key in recs:
                recs[key].append(r)
        have = {(r["effect"], r["seed"]) for v in recs.values() for r in v}
        jobs = [j for j in jobs if (j[0], draw_seed(*j)) not in have]
    resumed = [r for v in recs.values() for r in v]
    command = " ".join(["bench_hidden_independent.py"] + (argv if argv is not None else sys.argv[1:]))

    def save(done):   # after every draw: a run stopped early still leaves its records (rendered with --render)
        run = {"command": command, "draws": a.draws, "effects": a.effects or "all", "wall": time.time() - t_start,
               "diagnoses": done, "planned": len(jobs) + len(resumed)}
        if a.records:
            tmp = Path(a.records + ".tmp")
            tmp.write_text(json.dumps({"run": run, "records": [r for v in recs.values() for r in v]}, default=float))
            tmp.replace(a.records)
        return run

    done = sum(len(v) for v in recs.values())
    if a.jobs > 1:
        with ProcessPoolExecutor(a.jobs) as pool:
            for job, r in zip(jobs, pool.map(one_draw, jobs), strict=True):
                recs[job[:2]].append(r)
                _progress(r)
                done += 1
                save(done)
    else:
        for job in jobs:
            r = one_draw(job)
            recs[job[:2]].append(r)
            _progress(r)
            done += 1
            save(done)
    run = save(done)
    write(a, table, recs, run["wall"], [run])


def _progress(r):
    if "error" in r:
        print(f"{r['effect']:26s} {r['family']:16s} seed {r['seed']}: ERROR {r['error']}", file=sys.stderr, flush=True)
        return
    print(f"{r['effect']:26s} {r['family']:16s} seed {r['seed']}: named {r['named']!s:5s} within {r['within']!s:5s} "
          f"sel {r['selected']} remains {r['remains']} {r['t']:.1f}s  {r['text']}", file=sys.stderr, flush=True)


def write(a, table, recs, wall, runs):
    L = ["# Diagnosis on independent truths: identification and false-alarm rates", "",
         "Runs: " + "; ".join(f"`nice python benchmarks/{r['command']}` ({r['diagnoses']} of {r.get('planned', '?')} "
                              f"diagnoses, {r['wall'] / 60:.1f} min)" for r in runs)
         + f"; {sum(len(v) for v in recs.values())} diagnoses in {wall / 60:.1f} min wall "
         f"({os.cpu_count()} cores, shared with other jobs: the seconds below are not speed figures). Truths: benchmarks/independent_sessions.py (module "
         "docstring: what each family's truth model is and how its equivalent size is defined). Each draw diagnosed "
         "with `diagnose(session, loso=False, bootstrap=0)`.", "",
         "Columns: *named* = the effect selected (air_density: or indistinguishable from the selected drag_scale; "
         "'+n indist.' = n more draws where the report calls it indistinguishable from a selected effect); "
         "for the null rows, nothing selected. *within 2 se* = |fitted − equivalent truth| ≤ 2 standard errors "
         "and se ≤ |truth|/2 (unit slips: the right factor; '–' = no equivalent size). *extra, present* = other effects selected that "
         "are physically in the truth (a wind named in the turbulent air of the nulls and other-base rows counts here when its "
         "size is the layers' equivalent mean within 2 se, marked 'turb.'); *extra, absent* = effects selected that are not in it; *absent, confounded* = "
         "absent effects the report itself calls confounded with a present one (`confounded`: partial canonical "
         "correlation ≥ 0.95, the session fixes only what the two do together), not counted as absent. *confident wrong* = "
         "an absent effect selected while no unexplained structure is reported. *remains* = `unexplained.remains`.",
         "",
         "| effect | truth family | draws | named | within 2 se | median \\|Δ\\|/se | extra, present | extra, absent "
         "| absent, confounded | confident wrong | remains | s / diagnosis | s / truth |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for e, f in table:
        rs = recs[(e, f)]
        s = summarize(rs)
        zs = [r["z"] for r in rs if r.get("z") is not None and np.isfinite(r["z"])]
        within = "–" if s["no_equivalent"] or e == "null" else f"{s['within']}/{s['n_within']}"
        named = (f"{s['named']}/{s['n'] - s['errors']}" + (f" (+{s['named_indist']} indist.)" if s["named_indist"] else "")
                 + (f" ({s['errors']} errors)" if s["errors"] else ""))
        L.append(f"| {e} | {f} | {s['n']} | {named} | {within} | {np.median(zs):.2f} | "
                 if zs else f"| {e} | {f} | {s['n']} | {named} | {within} | – | ")
        L[-1] += (f"{_present_text(s)} | {_counter_text(s['extra_absent'])} | "
                  f"{_counter_text(s['extra_confounded'])} | {s['confident_wrong']} | "
                  f"{s['remains']}/{s['n'] - s['errors']} | {s['t']:.1f} | {s['t_gen']:.1f} |")
        if e == "null":
            for kind in NULL_KINDS:
                sub = [r for r in rs if r["family"] == f"null-{kind}"]
                if sub:
                    ss = summarize(sub)
                    L.append(f"| null | null-{kind} | {ss['n']} | {ss['named']}/{ss['n'] - ss['errors']} | – | – | "
                             f"{_present_text(ss)} | {_counter_text(ss['extra_absent'])} | "
                             f"{_counter_text(ss['extra_confounded'])} | {ss['confident_wrong']} | {ss['remains']}/{ss['n'] - ss['errors']} | {ss['t']:.1f} | "
                             f"{ss['t_gen']:.1f} |")
    L += ["", "## Draws that were not named, not within 2 se, or named a cause absent from the truth", ""]
    for e, f in table:
        for r in recs[(e, f)]:
            if "error" in r:
                L.append(f"- {e} / {f}, seed {r['seed']}: error {r['error']}")
            elif not r["named"] or r["within"] is False or r["absent"]:
                L.append(f"- {e} / {r['family']}, seed {r['seed']}: selected {r['selected']}, remains {r['remains']}; "
                         f"{r['text']}")
    Path(a.out).write_text("\n".join(L) + "\n")
    print("\n".join(L[:len(table) + 12]))


if __name__ == "__main__":
    main()
