"""Calibration of the several-path solve (issue 12, item 7): on scenes the solver did not make, do the joint regions
cover the true common position at their stated level, is the one-vs-several-shooters decision right, is
``one_position_probability`` calibrated, and how often are two shooters merged into one?

Truths are flown by the independent forward model (benchmarks/independent_forward.py; the truth-drawing pieces of
benchmarks/calibration_independent.py are imported, not copied): bullet litz-308-175-smk-g7, each shot its own
muzzle velocity ~ N(790, 15) m/s, its own drag factor from the bullet's bc_sigma, its own muzzle height uniform in
0.3-1.8 m above flat ground at 0, its own impact (uniform within +-15 m east and north of the scene's centre; half
walls facing the shooter 0.5-2.5 m up, half ground strikes). The case states exactly those uncertainties, position
sigma 1 cm, angle sigma 0.5 deg or 2 deg (the same truths at both: paired), and the plan limits east and north
-300..300 m, min_range 10 m (max_range 1500 m, which never binds inside the box). The admissible area A is then the
box minus the 10 m discs around every impact: the scene prior the solver states is uniform per plan area over A.

Settings (every shooter position drawn uniformly over exactly A, by rejection from the box):

  one2    2 paths, one shooter: coverage of the joint region of the one-position hypothesis (guaranteed by Bayes if
          the solver is right: the truths are draws from that hypothesis' prior).
  mix2    2 paths, the grouping drawn from the solver's grouping prior (one or two shooters, each 1/2): the decision
          table, the reliability of one_position_probability, wrongly merged pairs; coverage on its one-shooter half.
  mix3    3 paths, the grouping drawn uniformly over the 5 groupings (the solver's prior): the same, per pair.
  close2  2 paths, two shooters, the second uniform within 5 m of the first (differs on purpose: not the prior):
          how often two shooters standing close together are merged.

For every true group of two or more paths the joint region of THAT group is computed from the solver's own pieces
(reconstruct.inverse.origins: the same densities and Monte Carlo integral, the same seed) whether or not it is in the
best grouping (the posterior given the true grouping: what Bayes guarantees), and the solver's reported joint region
is scored too when the best grouping holds the group (conditional on the decision, which Bayes does not guarantee).

    .venv/bin/python benchmarks/calibration_scenes.py [--n 200] [--samples 3000] [--settings one2,mix2,mix3,close2]
                                                      [--sigmas 0.5,2] [--seed 0] [--jobs 1] [--out FILE.md]
                                                      [--json FILE.json.gz] [--merge FILE.json.gz ...]
                                                      [--workers N | --scheduler ADDRESS]   (on Dask)
"""

from __future__ import annotations

import argparse
import gzip
import itertools
import json
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import calibration_independent as ci   # noqa: E402
import independent_forward as fwd      # noqa: E402

BOX = (-300.0, 300.0)        # m, east and north limits of the case: the admissible area with MIN_RANGE
MIN_RANGE, MAX_RANGE = 10.0, 1500.0
IMPACT_SPREAD = 15.0         # m: impacts uniform within +-this east and north of the scene centre (0, 0)
CLOSE = 5.0                  # m: close2's second shooter within this of the first
SETTINGS = {"one2": "2 paths, one shooter", "mix2": "2 paths, grouping from the prior",
            "mix3": "3 paths, grouping from the prior", "close2": "2 paths, two shooters within 5 m"}
N_PATHS = {"one2": 2, "mix2": 2, "mix3": 3, "close2": 2}
MATCHED = ("one2", "mix2", "mix3")
BANDS = ci.BANDS
DEFAULT_RESULTS = HERE / "calibration_scenes_results.md"
RELIABILITY_BINS = (0.0, 0.1, 0.3, 0.5, 0.7, 0.9, 1.0)


def partitions(k: int) -> list[list[list[int]]]:
    """Every grouping of shots 0..k-1 into shooters (written out: the truth drawing shares nothing with the solver)."""
    if k == 2:
        return [[[0, 1]], [[0], [1]]]
    if k == 3:
        return [[[0, 1, 2]], [[0, 1], [2]], [[0, 2], [1]], [[0], [1, 2]], [[0], [1], [2]]]
    raise ValueError("2 or 3 paths")


def canonical(groups) -> str:
    """A grouping as text independent of order: '0+1|2'."""
    return "|".join(sorted("+".join(map(str, sorted(g))) for g in groups))


@dataclass
class Shot:
    kind: str                  # "wall" | "ground"
    muzzle: list               # ENU m
    impact: list               # ENU m, where the independent model's path strikes
    mv: float
    drag_scale: float
    range_m: float
    qe_deg: float
    arrival_azimuth_deg: float
    arrival_path_angle_deg: float


@dataclass
class Scene:
    setting: str
    index: int
    groups: list               # true grouping: lists of shot indices
    shooters: list             # plan position (E, N) per group
    shots: list                # Shot per path


def admissible(e, n, impacts) -> np.ndarray:
    """The case's plan limits, written out here: inside the box, at least MIN_RANGE from every impact."""
    e, n = np.asarray(e, float), np.asarray(n, float)
    ok = (e >= BOX[0]) & (e <= BOX[1]) & (n >= BOX[0]) & (n <= BOX[1])
    for p in impacts:
        d = np.hypot(e - p[0], n - p[1])
        ok &= (d >= MIN_RANGE) & (d <= MAX_RANGE)
    return ok


def uniform_admissible(rng, impacts, centre=None, radius=None) -> np.ndarray:
    """One plan position uniform over the admissible area (or over its part within ``radius`` of ``centre``)."""
    for _ in range(100000):
        if centre is None:
            x = rng.uniform(BOX[0], BOX[1], 2)
        else:
            r, t = radius * math.sqrt(rng.random()), rng.uniform(0, 2 * math.pi)
            x = np.asarray(centre, float) + r * np.array([math.sin(t), math.cos(t)])
        if admissible(x[0], x[1], impacts):
            return x
    raise RuntimeError("no admissible position drawn")


def draw_scene(setting: str, index: int, seed: int = 0, bc_sigma: float | None = None) -> Scene:
    """One scene: impacts, the true grouping, shooter positions uniform over the admissible area, each shot flown."""
    k = N_PATHS[setting]
    sig = ci.case_bc_sigma() if bc_sigma is None else bc_sigma
    for attempt in range(20):                      # a shot the aim cannot make is redrawn with the next stream
        rng = ci._scene_rng(seed, setting, index, 7 + 1000 * attempt)
        kinds = ["wall" if rng.random() < 0.5 else "ground" for _ in range(k)]
        impacts = [np.array([*rng.uniform(-IMPACT_SPREAD, IMPACT_SPREAD, 2),
                             rng.uniform(0.5, 2.5) if kd == "wall" else ci.GROUND]) for kd in kinds]
        if setting == "one2":
            groups = [[0, 1]]
        elif setting == "close2":
            groups = [[0], [1]]
        else:
            parts = partitions(k)
            groups = parts[int(rng.integers(len(parts)))]
        shooters = [uniform_admissible(rng, impacts)]
        for _ in groups[1:]:
            shooters.append(uniform_admissible(rng, impacts, shooters[0], CLOSE) if setting == "close2"
                            else uniform_admissible(rng, impacts))
        shots = [None] * k
        try:
            for g, xy in zip(groups, shooters, strict=True):
                for j in g:
                    h = rng.uniform(*ci.MUZZLE_BAND)
                    mv = float(rng.normal(ci.MV, ci.MV_SIGMA))
                    ks = 1.0 + sig * float(np.clip(rng.standard_normal(), -3.5, 3.5))
                    bullet = fwd.Bullet(ci.BULLET.mass_kg, ci.BULLET.diameter_m, ci.BULLET.bc_g7 / ks)
                    muzzle = np.array([xy[0], xy[1], ci.GROUND + h])
                    qe, _, hit = fwd.aim(muzzle, impacts[j], mv, bullet, kinds[j], ground_height=ci.GROUND)
                    if hit.kind != kinds[j] or np.linalg.norm(hit.position - impacts[j]) > 1e-3:
                        raise RuntimeError(f"shot {j} struck the {hit.kind} at {hit.position}")
                    shots[j] = Shot(kinds[j], muzzle.tolist(), hit.position.tolist(), mv, ks,
                                    math.hypot(*(hit.position[:2] - muzzle[:2])), math.degrees(qe),
                                    math.degrees(hit.azimuth), math.degrees(hit.path_angle))
        except (RuntimeError, ValueError):
            continue
        return Scene(setting, index, groups, [s.tolist() for s in shooters], shots)
    raise RuntimeError(f"scene {setting}{index}: no flyable draw")


def case_dict(scene: Scene, sigma_deg: float, *, samples: int, seed: int, noise_seed: int = 0) -> dict:
    """The scene as a case: one path per shot, evidence = truth + the stated noise, the box as plan limits."""
    items = []
    for j, s in enumerate(scene.shots):
        rng = ci._scene_rng(noise_seed, scene.setting, scene.index, 1 + round(100 * sigma_deg) + 10000 * (j + 1))
        pos = np.asarray(s.impact, float) + rng.standard_normal(3) * ci.POSITION_SIGMA
        az, pa = ci.noisy_direction(math.radians(s.arrival_azimuth_deg), math.radians(s.arrival_path_angle_deg),
                                    math.radians(sigma_deg), rng)
        items.append({"id": f"E{j + 1}", "path": f"p{j + 1}", "description": f"strike on the {s.kind}",
                      "position": [f"{x:.6f} m" for x in pos], "position_sigma": f"{100 * ci.POSITION_SIGMA:g} cm",
                      "azimuth": f"{math.degrees(az):.9f} deg", "path_angle": f"{math.degrees(pa):.9f} deg",
                      "angle_sigma": f"{sigma_deg:g} deg"})
    lim = [f"{BOX[0]:g} m", f"{BOX[1]:g} m"]
    return {"bullet": ci.BULLET_ID,
            "case": {"id": f"scene-{scene.setting}-{scene.index}",
                     "title": f"Calibration scene {scene.setting}{scene.index}",
                     "description": "truths flown forward by benchmarks/independent_forward.py"},
            "launch": {"muzzle_velocity": f"{ci.MV:g} m/s", "muzzle_velocity_sigma": f"{ci.MV_SIGMA:g} m/s"},
            "evidence": items,
            "constraints": {"ground_height": f"{ci.GROUND:g} m",
                            "muzzle_height": [f"{ci.MUZZLE_BAND[0]:g} m", f"{ci.MUZZLE_BAND[1]:g} m"],
                            "min_range": f"{MIN_RANGE:g} m", "max_range": f"{MAX_RANGE:g} m",
                            "east": lim, "north": lim},
            "solver": {"samples": samples, "seed": seed}}


def group_regions(result, groups: list, seed: int) -> dict:
    """The joint 95 % and 50 % regions of each group (tuple of path indices), whether or not the best grouping has it:
    the solver's own densities (same seed, same order) and integral (reconstruct.inverse.origins)."""
    from reconstruct.inverse import origins
    from reconstruct.inverse.regions import hpd_regions
    case, subs = result.case, result.case.path_cases()
    log_pi, adm, _, _ = origins._scene_prior(case, subs)
    rng = np.random.default_rng(seed)
    dens = []
    for pc, res in zip(subs, result.paths, strict=True):
        d = None
        if res.status == "ok":
            e, n, w, br = origins._restricted(res, adm, log_pi)
            if (w > 0).any():
                d = origins._PathDensity(e, n, w, br, pc.path_items()[0].position, rng, adm, log_pi)
        dens.append(d)
    out = {}
    for g in groups:
        g = tuple(g)
        if any(dens[i] is None for i in g):
            out[g] = None
            continue
        _, _, pts, wj = origins._group_integral(dens, list(g), log_pi)
        if not (wj > 0).any():
            out[g] = None
            continue
        out[("ess",) + g] = float(np.sum(wj) ** 2 / np.sum(wj ** 2))   # Kish: how many points carry the region
        out[g] = hpd_regions(pts[:, 0], pts[:, 1], wj, np.zeros(pts.shape[0], int), (0.95, 0.5), dens[g[0]].origin,
                             admissible=adm)
    return out


def pair_probabilities(origin: dict, k: int) -> dict:
    """P(paths i and j share a position) for every pair, from the groupings' posteriors."""
    ids = [f"p{j + 1}" for j in range(k)]
    out = {}
    for i, j in itertools.combinations(range(k), 2):
        out[f"{i}-{j}"] = float(sum(h["posterior_probability"] for h in origin.get("hypotheses", [])
                                    if any(ids[i] in g and ids[j] in g for g in h["groups"])))
    return out


def solve_scene(scene: Scene, sigma_deg: float, *, samples: int, seed: int) -> dict:
    """Solve the scene with reconstruct and score it against the truth."""
    from reconstruct.inputs.scene import case_from_dict
    from reconstruct.inverse import in_region
    from reconstruct.inverse.origins import solve_scene as solve_paths
    k = len(scene.shots)
    solver_seed = 1000 + scene.index
    doc = case_dict(scene, sigma_deg, samples=samples, seed=solver_seed, noise_seed=seed)
    case = case_from_dict(doc, f"<calibration scene {scene.setting}{scene.index}>")
    t = time.perf_counter()
    res = solve_paths(case, samples, solver_seed)
    seconds = time.perf_counter() - t
    origin = res.summary["origin"]
    ids = [f"p{j + 1}" for j in range(k)]
    truth_key = canonical(scene.groups)
    out = {"setting": scene.setting, "index": scene.index, "sigma_deg": sigma_deg, "samples": samples,
           "paths": k, "status": res.status, "seconds": seconds,
           "truth_groups": scene.groups, "truth_key": truth_key, "truth_shooters": len(scene.groups),
           "kinds": [s.kind for s in scene.shots], "ranges_m": [s.range_m for s in scene.shots],
           "shooter_separation_m": (math.dist(*scene.shooters[:2]) if len(scene.shooters) > 1 else 0.0)}
    hyps = origin.get("hypotheses")
    if not hyps:
        out.update(best_key=None, best_shooters=None, one_position_probability=math.nan, posteriors={},
                   pair_probability={}, groups_bf=[], group_cover=[], path_cover=[])
        return out
    best = [[ids.index(p) for p in g] for g in origin["best"]["groups"]]
    out.update(best_key=canonical(best), best_shooters=len(best), best_probability=origin["best"]["posterior_probability"],
               one_position_probability=origin["one_position_probability"],
               posteriors={canonical([[ids.index(p) for p in g] for g in h["groups"]]): h["posterior_probability"]
                           for h in hyps},
               prior_sensitivity={canonical([[ids.index(p) for p in g] for g in h["groups"]]): h["prior_sensitivity"]
                                  for h in hyps},
               pair_probability=pair_probabilities(origin, k),
               groups_bf=[{"paths": [ids.index(p) for p in g["paths"]], "log10_bayes_factor": g["log10_bayes_factor"],
                           "relative_standard_error": g["relative_standard_error"]} for g in origin.get("groups", [])],
               admissible_area_m2=origin["prior"]["admissible_area_m2"])
    # every true group of 2+ paths: the joint region of that group (posterior given the true grouping) and, when the
    # best grouping holds it, the solver's reported joint region
    true_multi = [g for g in scene.groups if len(g) > 1]
    regions = group_regions(res, true_multi, solver_seed) if true_multi else {}
    reported = {canonical([[ids.index(p) for p in jr["paths"]]]): jr for jr in origin.get("joint_regions", [])}
    cover = []
    for g in true_multi:
        xy = scene.shooters[scene.groups.index(g)]
        reg = regions.get(tuple(g))
        c = {"group": g, "in95": bool(reg and in_region(reg[0.95], xy)), "in50": bool(reg and in_region(reg[0.5], xy)),
             "area95_m2": reg[0.95]["area_m2"] if reg else math.nan, "in_best": canonical([g]) in reported,
             "effective_points": regions.get(("ess",) + tuple(g))}
        rep = reported.get(canonical([g]))
        if rep is not None:
            c.update(best_in95=bool(in_region(rep["region"], xy)), best_in50=bool(in_region(rep["region_50"], xy)),
                     best_area95_m2=rep["region"]["area_m2"],
                     same_as_reported=bool(reg) and abs(rep["region"]["area_m2"] - reg[0.95]["area_m2"]) < 1e-6)
        cover.append(c)
    out["group_cover"] = cover
    pc = []
    for j, ps in enumerate(res.summary["paths"]):
        xy = scene.shooters[next(q for q, g in enumerate(scene.groups) if j in g)]
        sh = ps.get("shooter") if ps.get("status") == "ok" else None
        pc.append({"in95": bool(sh and in_region(sh["region"], xy)), "in50": bool(sh and in_region(sh["region_50"], xy)),
                   "area95_m2": sh["region"]["area_m2"] if sh else math.nan,
                   "effective_samples": res.paths[j].numerics.get("effective_samples")})
    out["path_cover"] = pc
    return out


def _job(args):
    setting, index, seed, sigmas, samples, bc_sigma = args
    scene = draw_scene(setting, index, seed, bc_sigma)
    return scene, [solve_scene(scene, s, samples=samples, seed=seed) for s in sigmas]


def run(settings, sigmas, n, samples, seed, jobs=1, log=None, workers=None, scheduler=None):
    """All scenes: ({(setting, sigma): [record, ...]}, [Scene, ...]). ``workers`` / ``scheduler``: the scenes as Dask
    tasks (reconstruct.scaleout), the same records (each scene's seeds come from its index)."""
    bc_sigma = ci.case_bc_sigma()
    tasks = [(s, k, seed, tuple(sigmas), samples, bc_sigma) for s in settings for k in range(n)]
    records = {(s, sg): [] for s in settings for sg in sigmas}
    scenes = []
    t0 = time.perf_counter()
    if workers is not None or scheduler is not None:
        from reconstruct.scaleout import iter_tasks
        it = iter_tasks(_job, tasks, workers=workers, scheduler=scheduler, progress=None)
        _collect(it, len(tasks), records, scenes, t0, log)
    elif jobs > 1:
        import multiprocessing as mp
        with mp.get_context("fork").Pool(jobs) as pool:
            it = pool.imap_unordered(_job, tasks)
            _collect(it, len(tasks), records, scenes, t0, log)
    else:
        _collect(map(_job, tasks), len(tasks), records, scenes, t0, log)
    for recs in records.values():
        recs.sort(key=lambda r: r["index"])
    scenes.sort(key=lambda s: (s.setting, s.index))
    return records, scenes


def _collect(it, total, records, scenes, t0, log):
    for j, (scene, recs) in enumerate(it, 1):
        scenes.append(scene)
        for r in recs:
            records[(r["setting"], r["sigma_deg"])].append(r)
        if log:
            marks = " ".join(f"s{r['sigma_deg']:g}: best {r.get('best_key')} P1 {r['one_position_probability']:.2f}"
                             + "".join(f" J{'9' if c['in95'] else '-'}{'5' if c['in50'] else '-'}"
                                       for c in r.get("group_cover", [])) for r in recs)
            log(f"[{j}/{total} {time.perf_counter() - t0:5.0f} s] {scene.setting}{scene.index} truth "
                f"{canonical(scene.groups)}  {marks}")


# ----------------------------------------------------------------------------------------------------------------
# summary
# ----------------------------------------------------------------------------------------------------------------
def proportion(k: int, n: int) -> tuple[float, float]:
    """(k / n, binomial standard error)."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    return p, math.sqrt(p * (1 - p) / n)


def _pct(k: int, n: int, level: float | None = None) -> str:
    if n == 0:
        return "–"
    p, se = proportion(k, n)
    s = f"{k}/{n} = {100 * p:.1f} % ± {100 * se:.1f}"
    if level is not None:
        lo, hi = BANDS[level]
        s += " (pass)" if lo <= p <= hi else " (**FAIL**)"
    return s


def coverage_table(recs) -> dict:
    """Coverage counts: joint regions of the true groups (all, and the solver's when best), each path's own region."""
    g = [c for r in recs for c in r.get("group_cover", [])]
    # a scene whose solve gave no comparison (a path without solutions) covers none of its true groups
    g += [{"group": t, "in95": False, "in50": False, "in_best": False, "area95_m2": math.nan}
          for r in recs if r.get("best_key") is None for t in r["truth_groups"] if len(t) > 1]
    b = [c for c in g if c["in_best"]]
    p = [c for r in recs for c in r.get("path_cover", [])]
    out = {}
    for name, items, k95, k50 in (("joint", g, "in95", "in50"), ("joint_best", b, "best_in95", "best_in50"),
                                  ("path", p, "in95", "in50")):
        out[name] = {"n": len(items), "in95": sum(bool(c.get(k95)) for c in items),
                     "in50": sum(bool(c.get(k50)) for c in items)}
    out["no_comparison"] = sum(r.get("best_key") is None for r in recs)
    out["median_joint_area95_m2"] = float(np.nanmedian([c["area95_m2"] for c in g])) if g else math.nan
    out["median_path_area95_m2"] = float(np.nanmedian([c["area95_m2"] for c in p])) if p else math.nan
    return out


def decision_table(recs) -> dict:
    """{(truth shooters, best shooters): count} and the share with the exact grouping right."""
    t = {}
    for r in recs:
        if r.get("best_shooters") is None:
            t["none"] = t.get("none", 0) + 1     # no comparison: counted, not silently dropped
            continue
        key = (r["truth_shooters"], r["best_shooters"])
        t[key] = t.get(key, 0) + 1
    exact = sum(r.get("best_key") == r["truth_key"] for r in recs)
    return {"table": t, "exact": exact, "n": len(recs)}


def pair_outcomes(recs) -> dict:
    """Per pair of paths: (probability they share a position, truly shared?)."""
    out = []
    for r in recs:
        for key, pr in r.get("pair_probability", {}).items():
            i, j = map(int, key.split("-"))
            same = any(i in g and j in g for g in r["truth_groups"])
            out.append((pr, same))
    return out


def merge_rates(recs) -> dict:
    """Pairs from two true shooters called one with probability > 0.5 and > 0.9; pairs of one shooter called apart."""
    po = pair_outcomes(recs)
    diff = [p for p, s in po if not s]
    same = [p for p, s in po if s]
    return {"diff_n": len(diff), "merged_05": sum(p > 0.5 for p in diff), "merged_09": sum(p > 0.9 for p in diff),
            "same_n": len(same), "split_05": sum(p < 0.5 for p in same)}


def reliability(pairs) -> list[dict]:
    """Binned predicted probability against the observed frequency, with binomial standard errors."""
    rows = []
    p = np.array([a for a, _ in pairs], float)
    y = np.array([b for _, b in pairs], bool)
    for lo, hi in zip(RELIABILITY_BINS[:-1], RELIABILITY_BINS[1:], strict=True):
        m = (p >= lo) & ((p < hi) if hi < 1.0 else (p <= hi))
        n = int(m.sum())
        k = int(y[m].sum())
        f, se = proportion(k, n)
        rows.append({"bin": (lo, hi), "n": n, "mean_predicted": float(p[m].mean()) if n else math.nan,
                     "observed": f, "se": se, "k": k})
    return rows


def bayes_factor_errors(recs, floor: float = -1.0) -> tuple[float, float, int]:
    """(median, largest) Monte Carlo relative standard error of the Bayes factors that can move a decision (log10 B
    >= ``floor``: the groups far below it carry no posterior whatever their error), and how many there are."""
    e = [g["relative_standard_error"] for r in recs for g in r.get("groups_bf", [])
         if g["log10_bayes_factor"] is not None and g["log10_bayes_factor"] >= floor
         and g["relative_standard_error"] is not None]
    return (float(np.median(e)), float(max(e)), len(e)) if e else (math.nan, math.nan, 0)


def markdown(records: dict, command: str, samples: int, seed: int, elapsed: float, commit: str | None = None,
             load: str = "") -> str:
    commit = commit or ci.solver_version()
    lines = ["# Calibration of the several-path solve (issue 12, item 7)", "",
             f"Command: `{command}`  ",
             (f"Commit: {commit}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {samples} samples per path, "
              f"seed {seed}, {elapsed / 60:.1f} min wall{(', ' + load) if load else ''}."), "",
             ("Truths flown by `benchmarks/independent_forward.py` (see the header of "
              "`benchmarks/calibration_scenes.py`): shooters uniform per plan area over the admissible area the case "
              "states (east and north −300..300 m, ≥ 10 m from every impact), impacts within ±15 m of the centre, "
              "each shot its own muzzle height (0.3–1.8 m), muzzle velocity (790 ± 15 m/s) and drag factor; "
              "position σ 1 cm. ± is the binomial standard error. Bands of the issue: 95 %: 92–98.5 %, "
              "50 %: 42–58 %."), "",
             "## Coverage of the true common position", "",
             ("*joint (true group)*: the joint region of each true group of two or more paths, computed with the "
              "solver's own densities whatever the best grouping (the posterior given the true grouping: Bayes "
              "guarantees its coverage when the truths are drawn from the prior). *joint (best)*: the solver's "
              "reported joint region, when its best grouping holds the true group. *each path*: each path's own "
              "region around its own shooter."), "",
             "| setting | angle σ | scenes | joint 95 % (true group) | joint 50 % (true group) | joint 95 % (best) | "
             "joint 50 % (best) | each path 95 % | each path 50 % | median area 95 % joint / path | no comparison |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for (setting, sigma), recs in records.items():
        if not recs:
            continue
        c = coverage_table(recs)
        j, b, p = c["joint"], c["joint_best"], c["path"]
        lines.append(f"| {setting} | {sigma:g}° | {len(recs)} | {_pct(j['in95'], j['n'], 0.95)} | "
                     f"{_pct(j['in50'], j['n'], 0.5)} | {_pct(b['in95'], b['n'])} | {_pct(b['in50'], b['n'])} | "
                     f"{_pct(p['in95'], p['n'], 0.95)} | {_pct(p['in50'], p['n'], 0.5)} | "
                     f"{c['median_joint_area95_m2']:.0f} / {c['median_path_area95_m2']:.0f} m² | "
                     f"{c['no_comparison']} |")
    lines += ["", "## Decision: true number of shooters × best grouping's", "",
              ("Rows: truth; columns: the best grouping's number of shooters. *exact*: the best grouping is the true "
               "one. *merged*: pairs of paths from two different true shooters with P(same position) > 0.5 / > 0.9; "
               "*split*: pairs from one shooter with P(same) < 0.5. Last column: the Monte Carlo relative standard "
               "error of the Bayes factors with log10 B ≥ −1 (those that can move a decision), median / largest "
               "(how many)."), "",
              "| setting | angle σ | truth 1: best 1 / 2 / 3 | truth 2: best 1 / 2 / 3 | truth 3: best 1 / 2 / 3 | "
              "exact | merged > 0.5 | merged > 0.9 | split < 0.5 | BF rel. s.e. |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for (setting, sigma), recs in records.items():
        if not recs:
            continue
        d, m = decision_table(recs), merge_rates(recs)
        cells = []
        for t in (1, 2, 3):
            row = [d["table"].get((t, b), 0) for b in (1, 2, 3)]
            cells.append(" / ".join(map(str, row)) if sum(row) else "–")
        lines.append(f"| {setting} | {sigma:g}° | {' | '.join(cells)} | {_pct(d['exact'], d['n'])} | "
                     f"{_pct(m['merged_05'], m['diff_n'])} | {_pct(m['merged_09'], m['diff_n'])} | "
                     f"{_pct(m['split_05'], m['same_n'])} | {'{:.3f} / {:.3f} ({})'.format(*bayes_factor_errors(recs))} |")
    lines += ["", "## Reliability of the probabilities", "",
              ("For the matched mixed settings (grouping drawn from the solver's prior): "
               "`one_position_probability` binned against how often all paths truly came from one position, and "
               "P(two paths share a position) for every pair against how often they did."), ""]
    for (setting, sigma), recs in records.items():
        if setting not in ("mix2", "mix3") or not recs:
            continue
        one = [(r["one_position_probability"], r["truth_shooters"] == 1) for r in recs
               if math.isfinite(r["one_position_probability"])]
        for title, pairs in (("one_position_probability", one), ("pairwise P(same)", pair_outcomes(recs))):
            if setting == "mix2" and title != "one_position_probability":
                continue                     # with two paths the pair is the scene
            lines += [f"**{setting}, σ {sigma:g}°, {title}** ({len(pairs)} draws)", "",
                      "| predicted | n | mean predicted | observed |", "|---|---|---|---|"]
            for row in reliability(pairs):
                lo, hi = row["bin"]
                obs = "–" if not row["n"] else f"{row['k']}/{row['n']} = {row['observed']:.2f} ± {row['se']:.2f}"
                mp = "–" if not row["n"] else f"{row['mean_predicted']:.2f}"
                lines.append(f"| {lo:.1f}–{hi:.1f} | {row['n']} | {mp} | {obs} |")
            lines.append("")
    return "\n".join(lines)


def write_records(path: Path, scenes, records) -> None:
    data = json.dumps({"scenes": [asdict(s) for s in scenes],
                       "records": [r for recs in records.values() for r in recs]}, indent=None).encode()
    tmp = path.with_name(path.name + ".tmp")   # atomic: write then rename
    tmp.write_bytes(gzip.compress(data) if path.suffix == ".gz" else data)
    tmp.replace(path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=200, help="scenes per setting (default 200)")
    ap.add_argument("--samples", type=int, default=3000, help="solver samples per path (default 3000)")
    ap.add_argument("--settings", default="one2,mix2,mix3,close2", help=f"comma list of {', '.join(SETTINGS)}")
    ap.add_argument("--sigmas", default="0.5,2", help="evidence angle sigmas, deg (default 0.5,2)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1, help="processes (default 1: the machine is shared)")
    ci.add_scaleout_options(ap)
    ap.add_argument("--out", type=Path, default=DEFAULT_RESULTS, help="Markdown results (default %(default)s)")
    ap.add_argument("--json", type=Path, default=None, help="also write every scene and record here (.gz: gzipped)")
    ap.add_argument("--merge", type=Path, nargs="+", default=None, help="combine the --json records of earlier runs "
                    "into one table (--out); no solving")
    a = ap.parse_args(argv)
    if a.merge:
        recs = [r for f in a.merge for r in ci.read_records(f)["records"]]
        groups: dict = {}
        for r in sorted(recs, key=lambda r: (list(SETTINGS).index(r["setting"]), r["sigma_deg"], r["index"])):
            groups.setdefault((r["setting"], r["sigma_deg"]), []).append(r)
        command = "python benchmarks/calibration_scenes.py --merge " + " ".join(f.name for f in a.merge)
        text = markdown(groups, command, int(np.median([r["samples"] for r in recs])), a.seed,
                        sum(r["seconds"] for r in recs))
        text = text.replace(" min wall", " min of solving (sum over scenes)")
        print(text)
        ci.write_atomic(a.out, text)
        return 0
    settings = [s.strip() for s in a.settings.split(",") if s.strip()]
    if any(s not in SETTINGS for s in settings) or a.n < 1:
        ap.error(f"settings must be among {', '.join(SETTINGS)}; --n >= 1")
    sigmas = [float(x) for x in a.sigmas.split(",")]
    ci.check_scaleout_options(ap, a)
    command = "python benchmarks/calibration_scenes.py " + " ".join(argv if argv is not None else sys.argv[1:])
    commit = ci.solver_version()
    t0 = time.perf_counter()
    records, scenes = run(settings, sigmas, a.n, a.samples, a.seed, a.jobs,
                          log=lambda m: print(m, file=sys.stderr, flush=True), workers=a.workers,
                          scheduler=a.scheduler)
    load = "load average " + " ".join(f"{x:.1f}" for x in __import__("os").getloadavg())
    text = markdown(records, command.strip(), a.samples, a.seed, time.perf_counter() - t0, commit, load)
    print(text)
    ci.write_atomic(a.out, text)
    if a.json:
        write_records(a.json, scenes, records)
    return 0


if __name__ == "__main__":
    sys.exit(main())
