"""Credible regions of the shooter's plan position from weighted solutions (issue 11).

Highest-posterior-density (HPD) regions: the smallest plan area holding the stated fraction of the posterior. The
posterior density per plan area is estimated from the weighted solutions by a kernel density estimate per branch, in
coordinates that follow the shape of the solutions: log of the horizontal range from the first impact and the
bearing from it. Along a line of fire the solutions form a thin wedge (a bearing uncertainty that widens with range),
often spanning a factor ten in range; in (log range, bearing) that wedge is a band that a Gaussian kernel fits, and no
kernel reaches behind the impact (range <= 0). The density per plan area is the density in those coordinates over
range squared (dA = R^2 dlogR dphi). The region at level L is where that density exceeds the threshold that the
solutions holding a fraction L of the weight exceed (a sample-based HPD level, so the region holds L of the weighted
solutions whatever the kernel's smoothing), minus everything outside the admissible area, as polygons (one part
per connected piece, holes listed). Ellipses (weighted mean and covariance) stay as a labelled summary.
"""

from __future__ import annotations

import math

import contourpy
import numpy as np
from scipy import ndimage, signal

from reconstruct.inverse.weights import effective_size, weighted_quantile

MAX_CELLS = (900, 500)      # grid cells along log-range and bearing (the finest kernel gets >= 3 cells where possible)
EDGE_SHARE_FLOOR = 1 / 64   # a kernel's share inside the admissible area is never taken below this (no blow-up in slivers)


# ----------------------------------------------------------------------------------------------------------------
# ellipses (summary)
# ----------------------------------------------------------------------------------------------------------------
def ellipse_region(xy: np.ndarray, w: np.ndarray, level: float) -> dict:
    """The ellipse holding ``level`` of the weight: weighted mean, weighted covariance, Mahalanobis quantile."""
    w = w / w.sum()
    mu = w @ xy
    d = xy - mu
    C = (d * w[:, None]).T @ d
    C = C + np.eye(2) * max(1e-12, 1e-10 * np.trace(C))
    Ci = np.linalg.inv(C)
    m2 = np.einsum("ij,jk,ik->i", d, Ci, d)
    r2 = float(weighted_quantile(m2, w, level))
    evals, evecs = np.linalg.eigh(C)
    semi = np.sqrt(np.maximum(evals, 0) * r2)
    major = evecs[:, 1]
    orient = math.degrees(math.atan2(major[0], major[1])) % 180.0   # azimuth of the major axis, 0..180
    return {"level": level, "center_m": mu.tolist(), "semi_major_m": float(semi[1]), "semi_minor_m": float(semi[0]),
            "major_axis_azimuth_deg": orient, "area_m2": float(math.pi * semi[0] * semi[1]),
            "covariance_m2": C.tolist(), "mahalanobis2": r2}


def in_ellipse(region: dict, point) -> bool:
    p = np.asarray(point, float)[:2] - np.asarray(region["center_m"])
    return float(p @ np.linalg.inv(np.asarray(region["covariance_m2"])) @ p) <= region["mahalanobis2"]


def ellipse_outline(region: dict, n: int = 72) -> np.ndarray:
    C = np.asarray(region["covariance_m2"])
    evals, evecs = np.linalg.eigh(C)
    t = np.linspace(0, 2 * math.pi, n)
    circ = np.stack([np.cos(t), np.sin(t)], 1) * np.sqrt(np.maximum(evals, 0) * region["mahalanobis2"])
    return np.asarray(region["center_m"]) + circ @ evecs.T


# ----------------------------------------------------------------------------------------------------------------
# polygons
# ----------------------------------------------------------------------------------------------------------------
def _inside(poly, pts) -> np.ndarray:
    # deferred: matplotlib is heavy and only needed when a region is tested
    from matplotlib.path import Path
    return Path(np.asarray(poly, float)).contains_points(np.asarray(pts, float).reshape(-1, 2))


def in_part(part: dict, pts) -> np.ndarray:
    """Which plan points (k, 2) lie inside one part (its outer ring, not in its holes)."""
    pts = np.asarray(pts, float).reshape(-1, 2)
    if "polygon_m" not in part:
        return np.array([in_ellipse(part, p) for p in pts], bool)
    ins = _inside(part["polygon_m"], pts)
    for h in part.get("holes_m", []):
        ins &= ~_inside(h, pts)
    return ins


def in_region(region: dict, point) -> bool:
    """Is the plan-view point inside the credible region (any of its parts)?"""
    p = np.asarray(point, float)[:2]
    return bool(any(in_part(part, p)[0] for part in region["parts"]))


def outline(part: dict) -> np.ndarray:
    """The part's outer boundary as (k, 2) plan points (polygon, or the ellipse's outline)."""
    return np.asarray(part["polygon_m"], float) if "polygon_m" in part else ellipse_outline(part)


def _area(poly) -> float:
    p = np.asarray(poly, float)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def hpd_regions(e, n, w, branch, levels, origin, admissible=None, clip=None) -> dict:
    """HPD regions at ``levels`` of weighted plan positions (e, n) with branch labels; ``origin`` the first impact
    (E, N); ``admissible(E, N) -> bool array`` the plan positions the constraints allow, ``clip((k, 2)) -> (k, 2)``
    moves polygon vertices onto the admissible set (the contour runs between grid cells, up to half a cell outside).
    Returns {level: region}."""
    e, n, w = (np.asarray(a, float) for a in (e, n, w))
    m = (w > 0) & np.isfinite(e) & np.isfinite(n)
    e, n, w, branch = e[m], n[m], w[m] / w[m].sum(), np.asarray(branch)[m]
    de, dn = e - origin[0], n - origin[1]
    r = np.maximum(np.hypot(de, dn), 1e-6)
    # bearing measured from the weighted mean bearing, so the band does not wrap at north
    b0 = math.atan2(float(np.sum(w * de / r)), float(np.sum(w * dn / r)))
    phi = np.angle(np.exp(1j * (np.arctan2(de, dn) - b0)))
    s = np.log(r)
    # kernel bandwidths per branch (Scott's rule on the effective size, per axis)
    kern = []
    for b in np.unique(branch):
        mb = branch == b
        mass = float(w[mb].sum())
        if mass <= 0:
            continue
        ne = max(effective_size(w[mb]), 2.0)
        wb = w[mb] / mass
        hs, hp = [max(math.sqrt(float(np.sum(wb * (x - np.sum(wb * x)) ** 2))), fl) * ne ** (-1 / 6)
                  for x, fl in ((s[mb], 1e-4), (phi[mb], 1e-6))]
        kern.append((mb, hs, hp))
    hs_min = min(k[1] for k in kern)
    hp_min = min(k[2] for k in kern)
    hs_max = max(k[1] for k in kern)
    hp_max = max(k[2] for k in kern)
    s_lo, s_hi = float(s.min()) - 3 * hs_max, float(s.max()) + 3 * hs_max
    p_lo, p_hi = float(phi.min()) - 3 * hp_max, float(phi.max()) + 3 * hp_max
    ns = int(np.clip(math.ceil((s_hi - s_lo) / (hs_min / 3)), 40, MAX_CELLS[0]))
    nph = int(np.clip(math.ceil((p_hi - p_lo) / (hp_min / 3)), 40, MAX_CELLS[1]))
    se = np.linspace(s_lo, s_hi, ns + 1)
    pe = np.linspace(p_lo, p_hi, nph + 1)
    ds, dp = se[1] - se[0], pe[1] - pe[0]
    sc = 0.5 * (se[1:] + se[:-1])
    pc = 0.5 * (pe[1:] + pe[:-1])
    S, PH = np.meshgrid(sc, pc, indexing="ij")
    R = np.exp(S)
    E = origin[0] + R * np.sin(b0 + PH)
    N = origin[1] + R * np.cos(b0 + PH)
    inside = None if admissible is None else np.asarray(admissible(E, N), bool)
    D = np.zeros((ns, nph))
    for mb, hs, hp in kern:
        H, _, _ = np.histogram2d(s[mb], phi[mb], bins=(se, pe), weights=w[mb])
        sig = (hs / ds, hp / dp)
        Dk = ndimage.gaussian_filter(H, sigma=sig, mode="constant", truncate=4.0)
        if inside is not None:
            # cut and normalise: divided by the kernel's share inside the admissible area, the density does not sag to
            # half at a limit (joint regions of shooters near the plan limits missed their truths: origins' doc)
            share = ndimage.gaussian_filter(inside.astype(float), sigma=sig, mode="constant", truncate=4.0)
            Dk = Dk / np.maximum(share, EDGE_SHARE_FLOOR)
        D += Dk
    D /= ds * dp
    DA = D / (R * R)                                   # per plan area
    if inside is not None:
        DA = np.where(inside, DA, 0.0)
    # density at the solutions (bilinear on the cell centres)
    ci = (s - sc[0]) / ds
    cj = (phi - pc[0]) / dp
    d_at = ndimage.map_coordinates(DA, [ci, cj], order=1, mode="nearest")
    gen = contourpy.contour_generator(x=pc, y=sc, z=DA, fill_type=contourpy.FillType.OuterOffset)
    to_plan = lambda q: np.stack([origin[0] + np.exp(q[:, 1]) * np.sin(b0 + q[:, 0]),  # noqa: E731
                                  origin[1] + np.exp(q[:, 1]) * np.cos(b0 + q[:, 0])], 1)
    out = {}
    cell_area = R * R * ds * dp
    for lvl in levels:
        t = float(weighted_quantile(d_at, w, 1.0 - lvl))
        pts_list, offs_list = gen.filled(t, np.inf)
        parts = []
        for pts, offs in zip(pts_list, offs_list, strict=True):
            rings = [to_plan(pts[offs[k]:offs[k + 1]]) for k in range(len(offs) - 1)]
            if clip is not None:
                rings = [clip(ring) for ring in rings]
            outer, holes = rings[0], rings[1:]
            part = {"polygon_m": np.round(outer, 3).tolist()}
            if holes:
                part["holes_m"] = [np.round(h, 3).tolist() for h in holes]
            part["area_m2"] = _area(outer) - sum(_area(h) for h in holes)
            parts.append(part)
        xy = np.stack([e, n], 1)
        inside_any = np.zeros(e.size, bool)
        for part in parts:
            ins = in_part(part, xy)
            inside_any |= ins
            part["mass"] = float(w[ins].sum())
            bs, cnt = np.unique(branch[ins], return_counts=True)
            part["branch"] = int(bs[np.argmax(cnt)]) if bs.size else None
        parts.sort(key=lambda p: -p["mass"])
        out[lvl] = {"level": lvl, "parts": parts,
                    "area_m2": float(sum(p["area_m2"] for p in parts)),
                    "grid_area_m2": float(cell_area[DA >= t].sum()),
                    "mass_in_polygons": float(w[inside_any].sum()),
                    "density_threshold_per_m2": t}
    out["kernel"] = {"coordinates": "log horizontal range from the first impact x bearing from it",
                     "bandwidths": [{"log_range": float(k[1]), "bearing_deg": math.degrees(k[2])} for k in kern],
                     "cells": [ns, nph]}
    return out


def range_modes(r, w, min_mass=0.02, valley=0.6) -> np.ndarray:
    """Labels (0 = nearest) of the separate modes of the weighted posterior of the horizontal range: a kernel density
    over log range (Silverman's bandwidth on the effective size), split at the lowest point between two peaks where
    that point is below ``valley`` times the lower peak and each side holds at least ``min_mass``. These are the
    "branches" a reader sees (near and far solutions); the backward solve's root order is not, because which root
    comes first depends on whether the sampled muzzle is above or below the impact."""
    r = np.asarray(r, float)
    w = np.asarray(w, float)
    lab = np.zeros(r.size, int)
    m = (w > 0) & np.isfinite(r) & (r > 0)
    if m.sum() < 10:
        return lab
    x, wx = np.log(r[m]), w[m] / w[m].sum()
    mu = float(np.sum(wx * x))
    sd = math.sqrt(float(np.sum(wx * (x - mu) ** 2)))
    q25, q75 = weighted_quantile(x, wx, [0.25, 0.75])
    spread = min(sd, float(q75 - q25) / 1.34) if q75 > q25 else sd
    if not spread > 0:
        return lab
    hb = 0.9 * spread * max(effective_size(wx), 2.0) ** (-0.2)
    edges = np.linspace(x.min() - 3 * hb, x.max() + 3 * hb, 513)
    H, _ = np.histogram(x, bins=edges, weights=wx)
    D = ndimage.gaussian_filter1d(H, hb / (edges[1] - edges[0]), mode="constant")
    peaks, _ = signal.find_peaks(np.concatenate([[0.0], D, [0.0]]))
    peaks = peaks - 1
    cuts = []
    cdf = np.cumsum(H)
    for a, b in zip(peaks[:-1], peaks[1:], strict=True):
        v = a + int(np.argmin(D[a:b + 1]))
        left = cdf[v] - (cdf[cuts[-1][1]] if cuts else 0.0)
        if D[v] < valley * min(D[a], D[b]) and left >= min_mass and 1.0 - cdf[v] >= min_mass:
            cuts.append((edges[v + 1], v))
    if cuts:
        lab[m] = np.searchsorted(np.array([c[0] for c in cuts]), x)
    return lab
