"""Diagnostic for benchmarks/calibration_scenes_results.md: where in the joint posterior the true common position lies.

For calibration scenes of SETTING (one2: two paths, one shooter) at angle sigma SIGMA, solved with NS samples per path
and RS resampled points per path density (origins.RESAMPLE), one JSON line per scene: whether the joint 95 % / 50 %
regions hold the truth, and the truth's HPD level under the target density p1*p2 itself (the share of the joint
posterior's weight at points where p1*p2 is higher than at the truth: uniform on 0..1 if the joint is calibrated),
and each path's own level.

    .venv/bin/python benchmarks/joint_region_rank.py FIRST LAST SIGMA SETTING NS RS > levels.jsonl
"""
import sys, json
import numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
import calibration_scenes as cs
from reconstruct.inverse import origins, in_region
from reconstruct.inverse.regions import hpd_regions
from reconstruct.inputs.scene import case_from_dict

n0, n1, sig, setting = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
NS, RS = int(sys.argv[5]), int(sys.argv[6]); origins.RESAMPLE = RS
for idx in range(n0, n1):
    sc = cs.draw_scene(setting, idx, seed=0)
    solver_seed = 1000 + idx
    case = case_from_dict(cs.case_dict(sc, sig, samples=NS, seed=solver_seed, noise_seed=0), "<exp>")
    res = origins.solve_scene(case, NS, solver_seed)
    subs = case.path_cases()
    log_pi, adm, _, _ = origins._scene_prior(case, subs)
    rng = np.random.default_rng(solver_seed)
    dens = []
    for pc, r in zip(subs, res.paths, strict=True):
        e, n, w, br = origins._restricted(r, adm, log_pi)
        dens.append(origins._PathDensity(e, n, w, br, pc.path_items()[0].position, rng, adm, log_pi))
    _, _, pts, wj = origins._group_integral(dens, [0, 1], log_pi)
    wn = wj / wj.sum()
    xy = np.array(sc.shooters[0][:2])[None, :]
    f_s = dens[0](pts) * dens[1](pts)
    f_t = float(dens[0](xy)[0] * dens[1](xy)[0])
    rank_target = float(wn[f_s > f_t].sum())
    # per path: own-density rank of the truth (path i's resampled points equal weight)
    rank_path = []
    for d in dens:
        fs = d(d.xy); ft = float(d(xy)[0]); rank_path.append(float(np.mean(fs > ft)))
    reg = hpd_regions(pts[:, 0], pts[:, 1], wj, np.zeros(pts.shape[0], int), (0.95, 0.5), dens[0].origin, admissible=adm)
    out = {"idx": idx, "sigma": sig, "range": float(np.mean([s.range_m for s in sc.shots])),
           "in95": bool(in_region(reg[0.95], xy[0])), "in50": bool(in_region(reg[0.5], xy[0])),
           "rank_target": rank_target, "rank_path": rank_path, "ess": float(wj.sum() ** 2 / np.sum(wj ** 2)),
           "hs_hp": [list(d.kern.values()) for d in dens]}
    print(json.dumps(out), flush=True)
