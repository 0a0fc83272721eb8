"""Several bullet paths in one scene: did they come from one shooter position, from several, or each from its own
(issue 12, item 1)?

Each path is first solved on its own (reconstruct.inverse.solve on the one-path cases of Case.path_cases()), giving
its posterior p_i(x) of the shooter's plan position x. The hypotheses are groupings of the paths into shooters; each
shooter has one plan position, and every shot its own quadrant elevation, azimuth and muzzle height within the band
(a shooter may crouch or stand between shots; a shooter who walks between shots is outside this model: see
docs/solve.md). Under the scene prior pi(x) -- uniform over the plan area A that every path's limits admit, or the
case's map -- the evidence for a group G sharing one position against its paths' having independent positions is

    B_G = integral over x of  prod_{i in G} p_i(x) / pi(x)^(|G| - 1)          (= A^(|G|-1) * integral prod p_i)

the Bayes factor, and a grouping's marginal likelihood relative to "all independent" is the product over its groups.
With every grouping equally likely before the evidence (stated), the posterior of each grouping follows. B_G scales
with A^(|G|-1): the admissible area IS the prior here, so the output also gives the posteriors had that area been
four times smaller or larger (the prior sensitivity).

The densities p_i(x) are kernel estimates from each path's weighted solutions (resampled to RESAMPLE points), in the
coordinates the credible regions use -- log range and bearing from that path's first impact, with a Gaussian
kernel per range branch (Scott's rule) -- per plan area, each divided by the prior mass its kernel holds at x
(the share of the kernel inside the admissible area, weighted by the scene prior relative to its value at x). Without
that correction a kernel estimate sags to half its value at the edge of the admissible area, and the product of two
sagging densities to a quarter: the joint regions of shooters near the plan limits missed their truths (issue 12,
benchmarks/calibration_scenes_results.md). With it the estimate is the exact prior times a smoothed likelihood; the
regions' grid does the same (regions.hpd_regions). The integrals are Monte Carlo over the group's pooled
points (a mixture of its paths' posteriors as the proposal), with their standard error. The joint region of a group is
the HPD region (regions.hpd_regions) of the pooled points weighted by prod p_i / sum p_j, the importance weights of the
joint posterior.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from reconstruct.flight.solvers.point_mass_fast import start_thread_pool
from reconstruct.inverse.regions import EDGE_SHARE_FLOOR, hpd_regions
from reconstruct.inverse.weights import effective_size

RESAMPLE = 2000            # points per path for the densities and the integrals
EDGE_NODES = 8             # per axis: the stratified normal nodes (8 x 8) that measure a kernel's prior mass
AREA_GRID = 400            # cells per side of the grid that measures the admissible area
SENSITIVITY = (0.25, 4.0)  # the admissible area scaled by these: how the groupings' posteriors move
FITS_OTHERS = 0.05         # a path shares an origin with some other path with less than this probability: flagged
MIN_PATH_EFFECTIVE = 1000  # effective solutions a path's density should rest on; fewer: the path is solved again
MAX_GROWTH = 10            # with up to this many times the samples
MAX_SAMPLES_PER_PATH = 200_000


@dataclass
class SceneResult:
    case: object
    paths: list                      # one SolveResult per path, in the case's order
    summary: dict                    # JSON-ready: status, paths, origin
    status: str
    points: dict = field(default_factory=dict)   # per path id: resampled plan points (m, 2) (for figures)


def set_partitions(items: list) -> list[list[list]]:
    """Every way of splitting ``items`` into non-empty groups (Bell(k) of them)."""
    if not items:
        return [[]]
    first, rest = items[0], items[1:]
    out = []
    for p in set_partitions(rest):
        out.append([[first]] + p)
        for k in range(len(p)):
            out.append(p[:k] + [[first] + p[k]] + p[k + 1:])
    return out


class _PathDensity:
    """p_i(x) per plan area from one path's weighted solutions: Gaussian kernels in (log range, bearing) from its first
    impact, one bandwidth pair per range branch (Scott's rule on the branch's effective size)."""

    def __init__(self, e, n, w, branch, origin, rng, admissible=None, log_pi=None):
        self.admissible, self.log_pi = admissible, log_pi
        m = (w > 0) & np.isfinite(e) & np.isfinite(n)
        e, n, w, branch = e[m], n[m], w[m] / w[m].sum(), np.asarray(branch)[m]
        self.origin = np.asarray(origin[:2], float)
        de, dn = e - self.origin[0], n - self.origin[1]
        r = np.maximum(np.hypot(de, dn), 1e-6)
        self.b0 = math.atan2(float(np.sum(w * de / r)), float(np.sum(w * dn / r)))
        s, phi = np.log(r), self._phi(de, dn)
        # systematic resampling: RESAMPLE points, each of weight 1 / RESAMPLE
        u = (rng.random() + np.arange(RESAMPLE)) / RESAMPLE
        pick = np.minimum(np.searchsorted(np.cumsum(w), u), w.size - 1)
        self.xy = np.stack([e[pick], n[pick]], 1)
        self.s, self.phi, self.branch = s[pick], phi[pick], branch[pick]
        self.kern = {}
        for b in np.unique(branch):
            mb = branch == b
            mass = float(w[mb].sum())
            if mass <= 0:
                continue
            wb = w[mb] / mass
            ne = max(effective_size(wb), 2.0)
            hs, hp = [max(math.sqrt(float(np.sum(wb * (x - np.sum(wb * x)) ** 2))), fl) * ne ** (-1 / 6)
                      for x, fl in ((s[mb], 1e-4), (phi[mb], 1e-6))]
            self.kern[int(b)] = (hs, hp)

    def _phi(self, de, dn):
        return np.angle(np.exp(1j * (np.arctan2(de, dn) - self.b0)))

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        """Density per plan area (1/m^2) at plan points xy (k, 2)."""
        de, dn = xy[:, 0] - self.origin[0], xy[:, 1] - self.origin[1]
        r = np.maximum(np.hypot(de, dn), 1e-6)
        s, phi = np.log(r), self._phi(de, dn)
        out = np.zeros(xy.shape[0])
        start_thread_pool()
        lp_x = self.log_pi(xy) if self.admissible is not None and self.log_pi is not None else None
        for b, (hs, hp) in self.kern.items():
            mb = self.branch == b
            out += _kernel_sum(s, phi, np.ascontiguousarray(self.s[mb]), np.ascontiguousarray(self.phi[mb]), hs, hp) \
                / (2 * math.pi * hs * hp * RESAMPLE) / self._prior_mass(lp_x, s, phi, hs, hp)
        return out / (r * r)

    def _prior_mass(self, lp_x, s, phi, hs, hp):
        """The prior mass the kernel (hs, hp) centred at each point holds, relative to the prior there (log ``lp_x``):
        the share of the kernel inside the admissible area, weighted by pi(y) / pi(x); 1 away from every limit."""
        if self.admissible is None:
            return 1.0
        zs, zp = _EDGE_Z
        ys = s[:, None] + hs * zs[None, :]
        yp = phi[:, None] + hp * zp[None, :]
        rr = np.exp(ys)
        ye = self.origin[0] + rr * np.sin(yp + self.b0)
        yn = self.origin[1] + rr * np.cos(yp + self.b0)
        inside = self.admissible(ye, yn).astype(float)
        if lp_x is not None and inside.any():
            pts = np.stack([ye.ravel(), yn.ravel()], 1)
            with np.errstate(over="ignore", invalid="ignore"):
                rel = np.exp(self.log_pi(pts).reshape(ye.shape) - lp_x[:, None])
            inside = np.where(inside > 0, np.nan_to_num(rel, nan=0.0, posinf=0.0), 0.0)
        return np.maximum(inside.mean(axis=1), EDGE_SHARE_FLOOR)


def _edge_nodes():
    """EDGE_NODES^2 standard-normal pairs on the stratified grid of quantiles (i + 1/2) / EDGE_NODES."""
    from statistics import NormalDist
    q = np.array([NormalDist().inv_cdf((i + 0.5) / EDGE_NODES) for i in range(EDGE_NODES)])
    zs, zp = np.meshgrid(q, q, indexing="ij")
    return zs.ravel(), zp.ravel()


_EDGE_Z = _edge_nodes()


def _kernel_sum_py(s, phi, ss, pp, hs, hp):
    """sum over the kernel points (ss, pp) of exp(-z/2), z the squared scaled distance (bearing wrapped), at (s, phi)."""
    out = np.zeros(s.size)
    two_pi = 2.0 * math.pi
    for i in _prange(s.size):
        acc = 0.0
        for j in range(ss.size):
            a = (s[i] - ss[j]) / hs
            d = phi[i] - pp[j]
            d = (d + math.pi) % two_pi - math.pi
            b = d / hp
            z = a * a + b * b
            if z < 80.0:
                acc += math.exp(-0.5 * z)
        out[i] = acc
    return out


def _kernel_sum_numpy(s, phi, ss, pp, hs, hp, chunk=4000):
    out = np.zeros(s.size)
    for c0 in range(0, s.size, chunk):
        sl = slice(c0, c0 + chunk)
        d = (phi[sl, None] - pp[None, :] + math.pi) % (2 * math.pi) - math.pi
        z = ((s[sl, None] - ss[None, :]) / hs) ** 2 + (d / hp) ** 2
        out[sl] = np.exp(-0.5 * np.minimum(z, 80.0)).sum(axis=1) - (z >= 80.0).sum(axis=1) * math.exp(-40.0)
    return out


try:  # numba is optional: a speed path, never the only path
    import numba as _nb
    _prange = _nb.prange
    _kernel_sum = _nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")(_kernel_sum_py)
except Exception:  # pragma: no cover
    _prange = range
    _kernel_sum = _kernel_sum_numpy


def _scene_prior(case, path_cases):
    """(log density per plan area on the admissible set (callable), admissible(E, N), area A, description)."""
    cons = case.constraints
    impacts = [pc.path_items()[0].position for pc in path_cases]

    def admissible(E, N):
        ok = np.ones(np.broadcast(np.asarray(E), np.asarray(N)).shape, bool)
        for p in impacts:
            ok &= cons.plan_ok(E, N, p)
        return ok

    R = cons.max_range or 1500.0
    lo = np.min([p[:2] for p in impacts], axis=0) - R
    hi = np.max([p[:2] for p in impacts], axis=0) + R
    if cons.east is not None:
        lo[0], hi[0] = max(lo[0], cons.east[0]), min(hi[0], cons.east[1])
    if cons.north is not None:
        lo[1], hi[1] = max(lo[1], cons.north[0]), min(hi[1], cons.north[1])
    ge = np.linspace(lo[0], hi[0], AREA_GRID + 1)
    gn = np.linspace(lo[1], hi[1], AREA_GRID + 1)
    ce, cn = 0.5 * (ge[1:] + ge[:-1]), 0.5 * (gn[1:] + gn[:-1])
    E, N = np.meshgrid(ce, cn, indexing="ij")
    cell = (ge[1] - ge[0]) * (gn[1] - gn[0])
    ok = admissible(E, N)
    area = float(ok.sum() * cell)
    if case.prior.kind == "map":
        dens = np.exp(case.prior.log_density(E, N, np.zeros_like(E)))
        dens = np.where(ok & np.isfinite(dens), dens, 0.0)
        z = float(dens.sum() * cell)

        def log_pi(xy):
            return case.prior.log_density(xy[:, 0], xy[:, 1], np.zeros(xy.shape[0])) - math.log(z)
        meaning = f"the case's prior map, normalised over the {area:.0f} m^2 every path's limits admit"
    else:
        def log_pi(xy):
            return np.full(xy.shape[0], -math.log(area))
        meaning = (f"uniform per plan area over the {area:.0f} m^2 every path's limits admit"
                   + ("" if case.prior.kind == "uniform-area" else
                      f" (the case's prior '{case.prior.kind}' is relative to one impact, not a scene prior)"))
    return log_pi, admissible, area, meaning


def _restricted(res, admissible, log_pi):
    """A path's solutions re-weighted to the scene prior and restricted to the admissible area: (e, n, w, branch)."""
    sol = res.solutions
    w = np.asarray(sol["weight"], float).copy()
    e, n = np.asarray(sol["e_m"], float), np.asarray(sol["n_m"], float)
    ok = (w > 0) & admissible(e, n)
    xy = np.stack([e, n], 1)
    lw = np.where(ok, log_pi(xy) - sol["log_prior"], -np.inf)
    with np.errstate(invalid="ignore"):
        w = np.where(ok, w * np.exp(lw - np.max(lw[ok])) if ok.any() else 0.0, 0.0)
    return e, n, w, sol["branch"]


def _group_integral(dens, group, log_pi, at=None):
    """log B_G and its standard error: Monte Carlo of prod p_i / pi^(|G|-1) over the pooled points of the group.
    ``at[i][j]``: density i at path j's points, when already evaluated."""
    pts = np.concatenate([dens[i].xy for i in group])
    if at is None:
        P = np.stack([dens[i](pts) for i in group])             # (|G|, m)
    else:
        P = np.stack([np.concatenate([at[i][j] for j in group]) for i in group])
    lp = log_pi(pts)
    with np.errstate(divide="ignore"):
        logt = np.log(P).sum(axis=0) - (len(group) - 1) * lp - np.log(P.mean(axis=0))
    fin = np.isfinite(logt)
    if not fin.any():
        return -math.inf, math.nan, pts, np.zeros(pts.shape[0])
    mx = float(logt[fin].max())
    t = np.where(fin, np.exp(logt - mx), 0.0)
    mean = float(t.mean())
    se = float(t.std(ddof=1) / math.sqrt(t.size)) if t.size > 1 else math.nan
    # the joint posterior's importance weights on the pooled points: prod p_i / sum p_j (pi constant or folded in)
    with np.errstate(divide="ignore", invalid="ignore"):
        lw = np.log(P).sum(axis=0) - (len(group) - 1) * lp - np.log(P.sum(axis=0))
    wj = np.where(np.isfinite(lw), np.exp(lw - np.nanmax(np.where(np.isfinite(lw), lw, np.nan))), 0.0) \
        if np.isfinite(lw).any() else np.zeros(pts.shape[0])
    return mx + math.log(mean) if mean > 0 else -math.inf, (se / mean if mean > 0 else math.nan), pts, wj


def _posteriors(parts, log_b, ids, scale=1.0):
    """Posterior probability of each grouping (equal prior probability), with the admissible area scaled."""
    logs = np.array([sum(log_b[tuple(g)] + (len(g) - 1) * math.log(scale) for g in p if len(g) > 1) for p in parts])
    if not np.isfinite(logs).any():
        return np.full(len(parts), 1.0 / len(parts))
    m = logs[np.isfinite(logs)].max()
    q = np.where(np.isfinite(logs), np.exp(logs - m), 0.0)
    return q / q.sum()


def origin_analysis(case, path_cases, results, seed=0):
    """The 'origin' block of a scene's summary (see the module docstring), and the resampled points per path."""
    ids = [pc.path_id for pc in path_cases]
    log_pi, admissible, area, meaning = _scene_prior(case, path_cases)
    rng = np.random.default_rng(seed)
    dens, own_area, usable = [], {}, []
    for pc, res in zip(path_cases, results, strict=True):
        if res.status != "ok":
            dens.append(None)
            continue
        e, n, w, br = _restricted(res, admissible, log_pi)
        if not (w > 0).any():
            dens.append(None)
            continue
        dens.append(_PathDensity(e, n, w, br, pc.path_items()[0].position, rng, admissible, log_pi))
        own_area[pc.path_id] = float(res.summary["shooter"]["region"]["area_m2"])
        usable.append(len(dens) - 1)
    out = {"meaning": "which paths came from one shooter position: Bayes factors of each grouping of the paths into "
                      "shooters against independent positions, under the scene prior; every grouping equally likely "
                      "before the evidence",
           "prior": {"meaning": meaning, "admissible_area_m2": area,
                     "groupings_prior": "every grouping of the paths into shooters equally likely"},
           "paths": ids, "usable_paths": [ids[i] for i in usable]}
    if len(usable) < 2:
        out["verdict"] = "fewer than two paths have a solution: nothing to compare"
        return out, {}
    parts = set_partitions(usable)
    # every path's density at every path's points, once (the groups' integrals reuse them)
    at = {i: {j: dens[i](dens[j].xy) for j in usable} for i in usable}
    log_b, se_b, joint = {}, {}, {}
    for p in parts:
        for g in p:
            key = tuple(g)
            if len(g) > 1 and key not in log_b:
                lb, se, pts, wj = _group_integral(dens, g, log_pi, at)
                log_b[key], se_b[key], joint[key] = lb, se, (pts, wj)
    post = _posteriors(parts, log_b, ids)
    sens = {f"area_x{s:g}": _posteriors(parts, log_b, ids, s) for s in SENSITIVITY}
    order = np.argsort(-post)
    hyps = []
    for k in order:
        p = parts[k]
        lb = sum(log_b[tuple(g)] for g in p if len(g) > 1)
        hyps.append({"groups": [[ids[i] for i in g] for g in p],
                     "shooters": len(p),
                     "log10_bayes_factor_vs_independent": lb / math.log(10) if math.isfinite(lb) else None,
                     "posterior_probability": float(post[k]),
                     "prior_sensitivity": {key: float(v[k]) for key, v in sens.items()}})
    out["hypotheses"] = hyps
    groups = {}
    for key in log_b:
        groups[",".join(ids[i] for i in key)] = {
            "paths": [ids[i] for i in key],
            "log10_bayes_factor": log_b[key] / math.log(10) if math.isfinite(log_b[key]) else None,
            "relative_standard_error": se_b[key] if math.isfinite(se_b[key]) else None}
    out["groups"] = list(groups.values())
    everyone = next(k for k, p in enumerate(parts) if len(p) == 1)
    out["one_position_probability"] = float(post[everyone])
    # per path: the probability that it shares its position with at least one other path
    share = []
    for i in usable:
        pr = float(sum(post[k] for k, p in enumerate(parts) for g in p if i in g and len(g) > 1))
        share.append({"id": ids[i], "shares_origin_probability": pr, "fits_others": pr >= FITS_OTHERS})
    out["path_fit"] = share
    best = parts[order[0]]
    out["best"] = hyps[0]
    grouped = any(len(g) > 1 for g in hyps[0]["groups"])
    out["verdict"] = _verdict(hyps[0], [s for s in share if not s["fits_others"]] if grouped else [], len(usable))
    # joint regions of the best grouping's groups of two or more
    regions = []
    for g in best:
        if len(g) < 2:
            continue
        pts, wj = joint[tuple(g)]
        if not (wj > 0).any():
            continue
        first = dens[g[0]].origin
        reg = hpd_regions(pts[:, 0], pts[:, 1], wj, np.zeros(pts.shape[0], int), (0.95, 0.5), first,
                          admissible=admissible)
        wn = wj / wj.sum()
        r95 = reg[0.95]
        regions.append({"paths": [ids[i] for i in g], "position_m": (wn @ pts).tolist(),
                        "region": {"level": 0.95, "parts": r95["parts"], "area_m2": r95["area_m2"]},
                        "region_50": {"level": 0.5, "parts": reg[0.5]["parts"], "area_m2": reg[0.5]["area_m2"]},
                        "effective_points": effective_size(wj),
                        "area_ratio_to_path": {ids[i]: (r95["area_m2"] / own_area[ids[i]]
                                                        if own_area.get(ids[i]) else None) for i in g}})
    out["joint_regions"] = regions
    points = {ids[i]: dens[i].xy for i in usable}
    return out, points


def _verdict(best, misfits, k) -> str:
    p = best["posterior_probability"]
    groups = best["groups"]
    if len(groups) == 1:
        s = f"all {k} paths from one position (probability {p:.2f})"
    elif all(len(g) == 1 for g in groups):
        s = f"each path from its own position (probability {p:.2f})"
    else:
        s = (f"{len(groups)} positions: " + "; ".join("+".join(g) for g in groups) + f" (probability {p:.2f})")
    if misfits:
        s += "; " + ", ".join(m["id"] for m in misfits) + " fits no other path"
    return s


def solve_scene(case, samples=None, seed=None, *, progress=None, **solve_kw) -> SceneResult:
    """Solve every path of a several-path case on its own, then compare their origins (origin_analysis)."""
    from reconstruct.inverse import solve      # the package's solve; this module is imported after it

    subs = case.path_cases()
    results, grown = [], {}
    for j, pc in enumerate(subs):
        def prog(stage, frac, pid=pc.path_id, j=j):
            if progress is not None:
                progress(f"path {pid} ({j + 1}/{len(subs)}): {stage}", frac)
        res = solve(pc, samples, seed, progress=prog, **solve_kw)
        # the origins compare the paths' densities: a density resting on few effective solutions is lumpy, and a
        # product of two lumpy densities concentrates in the wrong place (benchmarks/calibration_scenes_results.md:
        # joint regions under-covered at 2000 samples per path). Draw more until MIN_PATH_EFFECTIVE, once.
        n0 = res.summary["samples"]["drawn"]
        ess = res.summary["samples"]["effective"] if res.status == "ok" else 0.0
        few = res.status != "ok" and res.summary["samples"]["accepted"] > 0   # a contradiction for lack of samples
        if (res.status == "ok" and ess < MIN_PATH_EFFECTIVE) or few:
            n1 = int(min(n0 * MAX_GROWTH, max(2 * n0, n0 * math.ceil(1.25 * MIN_PATH_EFFECTIVE / max(ess, 1.0)))))
            n1 = min(n1, MAX_SAMPLES_PER_PATH)
            if n1 > n0:
                res = solve(pc, n1, seed, progress=prog, **solve_kw)
                grown[pc.path_id] = {"from": n0, "to": n1, "effective_before": ess,
                                     "effective_after": res.summary["samples"]["effective"]
                                     if res.status == "ok" else 0.0}
        results.append(res)
    if progress is not None:
        progress("comparing the paths' origins", 0.0)
    origin, points = origin_analysis(case, subs, results, seed=0 if seed is None else int(seed))
    status = "ok" if any(r.status == "ok" for r in results) else "contradiction"
    summary = {"status": status, "case": {"id": case.id, "title": case.title, "file": case.source},
               "paths": [dict(r.summary, path=pc.path_id) for pc, r in zip(subs, results, strict=True)],
               "origin": origin}
    summary["samples_requested"] = results[0].summary["samples"]["drawn"] if not grown or subs[0].path_id not in grown \
        else grown[subs[0].path_id]["from"]
    summary["samples_per_path"] = {pc.path_id: r.summary["samples"]["drawn"] for pc, r in zip(subs, results, strict=True)}
    if grown:
        summary["origin"]["samples_grown"] = grown
    return SceneResult(case, results, summary, status, points)
