"""Where was the shooter: a Monte Carlo inverse solve from scene evidence (see docs/solve.md).

The folder `inverse/` holds this one module (inverse.py before the layout of issue 10, kept whole: splitting it is not
a pure move). It may import `flight/`, `inputs/` (a Case comes in), `projectiles/`, `physics/` and the top-level
modules; `output/` (the case report and recording) imports it, never the reverse.

Method
------
Every stated uncertainty is sampled: the impact points (``position_sigma``), the direction of travel (measured
angles, or the hole ellipse's width, length and axis orientation), the muzzle velocity, the wind if stated, and the
muzzle height, which the constraint says lies somewhere in a band above the ground (a priori uniform in the band).
For one sample these fix everything except the bullet's speed at the first impact, ``v_imp``. Integrating the
point-mass equations backward in time from the impact with speed ``v_imp`` along the sampled direction, the speed
rises; the muzzle is where it reaches the sampled muzzle velocity (an event on ``|v| - mv``). The impact speed is
the root of

    F(v_imp) = height of that muzzle point above the ground - sampled muzzle height = 0.

A backward path that climbs and (past its backward apex) comes down again can meet the muzzle height twice: a near
and a far solution ("branches"); both are kept, each as likely a priori as the other, and reported separately.

Finding the root for every sample by iterating full integrations would cost several integrations per sample.
Instead:

1. *Predictor table.* In calm air without Coriolis the backward path depends only on the path angle, the impact
   speed and the muzzle velocity (azimuth and impact point only move it rigidly). One batched ``integrate`` call
   runs a small grid of backward paths over (path angle x ratio v_imp/mv x muzzle velocity) and stores, at the
   muzzle event, the distance back along the initial line, the drop off that line and the time.
2. *Roots.* For every sample the table is interpolated (linear in path angle, quadratic in muzzle velocity,
   cubic in log v_imp), F is evaluated on the table's v_imp nodes, and every sign change is refined.
3. *Exact paths.* All roots of all samples are then integrated backward in ONE batched ``integrate`` call with the
   full model (wind, Coriolis), fixed-step RK4, terminating on the muzzle-velocity event. This exact path, not the
   table, gives the shooter position, launch angles, time of flight. The predictor's miss in muzzle height is
   measured and reported (it only perturbs the uniform prior on the muzzle height, by far less than the band).
4. *Weights.* A solution counts (weight 1) when its exact muzzle height lies in the band and its position inside
   the region limits; a measured impact speed multiplies the weight by its Gaussian likelihood; on a path with two
   or more items the direction is the line through the sampled points and each measured direction at an item
   multiplies the weight by its likelihood (importance weights).

The step is chosen so that the numerical error at the muzzle (step-halving estimate) is below a twentieth of the
smallest evidence uncertainty; the estimate is reported.

Credible regions are ellipses in plan view (east, north) centred on the weighted mean with the shape of the
weighted covariance and the size set by the weighted quantile of the samples' Mahalanobis distances, so that the
ellipse holds exactly the stated fraction of the weighted samples (per branch). Along the path: equal-tailed
intervals of horizontal range, muzzle height, QE, azimuth, time of flight, impact speed.

The straight-line estimate uses the same samples with the bullet path taken as the straight line through the
impact along the measured direction (a trajectory rod or laser), meeting the same muzzle height band.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from reconstruct.flight.integrate import Event, integrate
from reconstruct.inputs.scene import Case, angles_from_direction, tangent_basis
from reconstruct.flight.solvers import point_mass_fast
from reconstruct.flight.solvers.point_mass import PointMass
from reconstruct.projectiles.bullets import aero_for_projectile, bc_sigma_of
from dataclasses import replace
from reconstruct.errors import InputError
from reconstruct.flight.solvers import six_dof
from reconstruct.flight.solvers.mpm import ModifiedPointMass
from reconstruct.flight.solvers.six_dof import SixDof
from reconstruct.inputs.scene import direction_from_angles
from reconstruct.flight.solvers.six_dof import auto_dt
from reconstruct.inverse.regions import (ellipse_outline, ellipse_region, hpd_regions, in_ellipse, in_region,  # noqa: F401
                                         outline, range_modes)
from reconstruct.inputs import direction_methods, materials
from reconstruct.inverse import obstacles, table_kernel, targets
from reconstruct.inverse.obstacles import PATH_POINTS
from reconstruct.inverse.weights import K_HAT_GOOD, effective_size, log_jacobian, psis, weighted_quantile

LEVELS = (0.5, 0.95)
DEFAULT_SAMPLES = 20000
DEFAULT_MAX_RANGE = 3000.0   # m, farthest shooter considered when no max_range is stated
MIN_EFFECTIVE = 100          # fewer effective samples than this: the result says its regions are coarse
MIN_EFFECTIVE_HARD = 5       # fewer than this: no region can be stated at all
MIN_ACCEPTED = 5             # fewer accepted solutions than this (or 1e-3 of the samples): a contradiction
HALF_DEGREE = math.radians(0.5)  # default spacing of the predictor table in elevation
MIN_ANGLE_NODES = 5          # path-angle nodes of a predictor table, at least
CONSISTENCY_P = 1e-3         # items on one path disagreeing with p below this is a contradiction


class _Shifted:
    """An atmosphere seen from a different reference height (PointMass adds ``altitude_m`` to the height)."""

    def __init__(self, base, dz: float):
        self.base = base
        self.altitude_m = base.altitude_m + dz
        self.density_and_sound_speed = base.density_and_sound_speed


@dataclass
class SolveResult:
    case: Case
    status: str                          # "ok" | "contradiction"
    summary: dict                        # the JSON-ready result (without provenance)
    solutions: dict                      # arrays over solutions (weights, ENU positions, ...)
    straight: dict                       # arrays over the straight-line samples
    numerics: dict
    best_index: int | None = None        # row of the solution closest to the best estimate
    reasons: list = field(default_factory=list)
    model: object = None                 # the PointMass used (for the recording)
    atmosphere: object = None
    refined: dict | None = None          # per-candidate arrays of a refinement (see refine)


# ----------------------------------------------------------------------------------------------------------------
# forward simulation (tests, benchmarks, the recording's best trajectory)
# ----------------------------------------------------------------------------------------------------------------
def forward_impact(projectile, atmosphere, muzzle_enu, mv, qe, azimuth, plane_point, plane_normal, *,
                   dt=2e-4, max_time=20.0, wind_enu=None, latitude=None):
    """Fire from ``muzzle_enu`` (atmosphere altitude = ENU u of 0) and stop where the path crosses the plane.

    Returns (impact position ENU, velocity ENU, time of flight). Vectorised over leading axes of the inputs (n,).
    """
    muzzle = np.atleast_2d(np.asarray(muzzle_enu, float))
    n = muzzle.shape[0]
    mv = np.broadcast_to(np.asarray(mv, float), (n,))
    qe = np.broadcast_to(np.asarray(qe, float), (n,))
    az = np.broadcast_to(np.asarray(azimuth, float), (n,))
    fwd, right = _frames(az)
    pp = np.broadcast_to(np.asarray(plane_point, float), (n, 3))
    pn = np.broadcast_to(np.asarray(plane_normal, float), (n, 3))
    # plane in each shot frame: g = (pos_enu - pp) . pn with pos_enu = muzzle + x fwd + y up + z right
    a_x = np.einsum("ij,ij->i", fwd, pn)
    a_y = pn[:, 2]
    a_z = np.einsum("ij,ij->i", right, pn)
    c0 = np.einsum("ij,ij->i", muzzle - pp, pn)
    sgn = np.sign(c0)
    sgn[sgn == 0] = 1.0

    def g(t, y, idx):
        return sgn[idx] * (c0[idx] + a_x[idx] * y[:, 0] + a_y[idx] * y[:, 1] + a_z[idx] * y[:, 2])

    wind_off = None
    if wind_enu is not None:
        wind_off = _wind_in_shot_frame(np.broadcast_to(np.asarray(wind_enu, float), (n, 3)), az)
    # the shot frame's reference height is the first muzzle's u (differences of metres within a batch change the
    # air density by ~1e-4: neglected)
    model = PointMass(projectile, _Shifted(atmosphere, float(muzzle[0, 2])), None, latitude=latitude,
                      azimuth=float(az[0]), wind_offset=wind_off)
    y0 = np.zeros((n, 6))
    y0[:, 3] = mv * np.cos(qe)
    y0[:, 4] = mv * np.sin(qe)
    sol = integrate(model, 0.0, y0, max_time, method="rk4", dt=dt,
                    events=[Event("plane", g, terminal=True, direction=-1)])
    hit = sol.events["plane"]
    pos, vel = _to_enu(muzzle, az, hit.y)
    return pos, vel, hit.t


# ----------------------------------------------------------------------------------------------------------------
# sampling the evidence model
# ----------------------------------------------------------------------------------------------------------------
def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _path_direction(points: np.ndarray) -> np.ndarray:
    """Direction of travel (n, 3) of the straight line through k ordered points (n, k, 3), first -> last."""
    if points.shape[1] == 2:
        return _unit(points[:, 1] - points[:, 0])
    c = points - points.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", c, c)
    _, vecs = np.linalg.eigh(cov)
    d = vecs[:, :, -1]
    flip = np.einsum("ni,ni->n", d, points[:, -1] - points[:, 0]) < 0
    d[flip] *= -1
    return d


def path_consistency(case: Case) -> list[dict]:
    """For a path with several items: the line through the measured points against each measured direction."""
    items = case.path_items()
    if len(items) < 2:
        return []
    pts = np.array([e.position for e in items])[None]
    chord = _path_direction(pts)[0]
    sep = np.linalg.norm(items[-1].position - items[0].position)
    sig_c = math.sqrt(sum(float(np.mean(e.position_sigma ** 2)) for e in (items[0], items[-1]))) / sep
    out = []
    for e in items:
        d0 = e.nominal_direction()
        if d0 is None:
            continue
        ang = math.degrees(math.acos(float(np.clip(chord @ d0, -1, 1))))
        s_item = e.direction_sigma()
        # chi^2 with the chord's own uncertainty added per axis
        e1, e2 = tangent_basis(d0)
        u = np.array([chord @ e1, chord @ e2])
        chi2 = float(np.sum(u ** 2) / (s_item ** 2 + sig_c ** 2)) if chord @ d0 > 0 else math.inf
        p = math.exp(-0.5 * chi2)
        out.append({"item": e.id, "angle_deg": ang, "combined_sigma_deg": math.degrees(math.hypot(s_item, sig_c)),
                    "chi2": chi2, "p_value": p, "consistent": p >= CONSISTENCY_P})
    return out


def sample_evidence(case: Case, n: int, rng: np.random.Generator) -> dict:
    items = case.path_items()
    pts = np.stack([e.position + e.position_sigma * rng.standard_normal((n, 3)) for e in items], axis=1)
    logw = np.zeros(n)
    bclass = targets.bullet_class(case.projectile, case.muzzle_velocity)
    if len(items) >= 2:
        # straight lines between the path's perforations (targets.py), each item's rod against the line leaving it
        segs = targets.segment_lines(pts, items, _path_direction)
        d = segs[0][2]
        for j, e in enumerate(items):
            logw += e.direction_loglik(targets.line_direction_at(j, segs))
        if len(segs) > 1:
            logw += targets.deflection_loglik(items, segs, bclass)
    else:
        d = items[0].sample_directions(rng, n)
    has_roles = any(e.role != "impact" for e in items)
    if has_roles:
        # the direction arriving at the first item: through its perforation or ricochet (its own stream, so the
        # other draws of a seed stay what they were)
        d, lw_first, _ = targets.arriving_at_first(items, d, rng.spawn(1)[0], bclass)
        logw += lw_first
    mv = case.muzzle_velocity + case.muzzle_velocity_sigma * rng.standard_normal(n)
    lo, hi = case.constraints.muzzle_height
    h = rng.uniform(lo, hi, n) if hi > lo else np.full(n, lo)
    wind = case.wind.sample_enu(rng, n) if not case.wind.calm else None
    az, pa = angles_from_direction(d)
    # the BC is sampled like the muzzle velocity (bc_sigma of the bullet, see _drag_scale); its normal deviates come
    # from a spawned stream so that every other draw of a seed stays what it was
    bc_z = rng.spawn(1)[0].standard_normal(n)
    return {"P": pts[:, 0], "points": pts, "d": d, "az": az, "pa": pa, "mv": mv, "h": h, "wind": wind,
            "logw": logw, "bc_z": bc_z}


def _bc_sigma(projectile) -> float:
    return bc_sigma_of(projectile)


def _drag_scale(projectile, S_) -> np.ndarray | None:
    """Per-sample drag factor k ~ N(1, bc_sigma), |k - 1| <= 3.5 bc_sigma (drag is proportional to 1/BC, so k is
    the sampled BC's nominal/actual ratio); None when the bullet states no BC uncertainty."""
    sig = _bc_sigma(projectile)
    if sig <= 0 or "bc_z" not in S_:
        return None
    return 1.0 + sig * np.clip(S_["bc_z"], -3.5, 3.5)  # |z| > 3.5: 1 sample in 2000


# ----------------------------------------------------------------------------------------------------------------
# the solver
# ----------------------------------------------------------------------------------------------------------------
def _wind_in_shot_frame(W, az):
    """A wind (n, 3) ENU as (tail, vertical, cross) in each trajectory's shot frame of azimuth ``az`` (n,)."""
    fwd, right = _frames(az)
    return np.stack([np.einsum("ij,ij->i", W, fwd), W[:, 2], np.einsum("ij,ij->i", W, right)], 1)


def _frames(az):
    n = az.size
    fwd = np.stack([np.sin(az), np.cos(az), np.zeros(n)], 1)
    right = np.stack([np.cos(az), -np.sin(az), np.zeros(n)], 1)
    return fwd, right


def _reach(cons, P0, max_range):
    """(horizontal distance, height above the first impact) beyond which no shooter is considered."""
    R = max_range
    if cons.east is not None and cons.north is not None:
        corners = np.array([[e, n] for e in cons.east for n in cons.north])
        R = min(R, float(np.max(np.hypot(corners[:, 0] - P0[0], corners[:, 1] - P0[1]))))
    R = 1.2 * R + 20.0
    if cons.terrain is not None:
        gmax = float(np.nanmax(cons.terrain.u))
    elif cons.east is not None and cons.north is not None:
        gmax = max(float(cons.ground(e, n)) for e in cons.east for n in cons.north)
    else:
        gmax = cons.ground_height + (abs(cons.ground_slope[0]) + abs(cons.ground_slope[1])) * (R + np.abs(P0[:2]).sum())
    top = gmax + cons.muzzle_height[1] - P0[2]
    if cons.up is not None:
        top = min(top, cons.up[1] - P0[2])
    return R, max(top, 0.0) * 1.2 + 20.0


def _plausible(cons, enu, P, margin_frac=0.1, margin_m=2.0):
    """Roots whose predicted muzzle is not clearly outside the region limits (generous margins)."""
    rng = np.hypot(enu[:, 0] - P[:, 0], enu[:, 1] - P[:, 1])
    m = margin_m + margin_frac * rng
    ok = np.isfinite(enu).all(axis=1)
    if cons.min_range is not None:
        ok &= rng >= cons.min_range - m
    if cons.max_range is not None:
        ok &= rng <= cons.max_range + m
    for k, lim in enumerate((cons.east, cons.north, cons.up)):
        if lim is not None:
            ok &= (enu[:, k] >= lim[0] - m) & (enu[:, k] <= lim[1] + m)
    return ok


def _muzzle_event(mv):
    return Event("muzzle", lambda t, y, idx: np.sqrt(y[:, 3] ** 2 + y[:, 4] ** 2 + y[:, 5] ** 2) - mv[idx],
                 terminal=True, direction=1)


def _back_to_muzzle(model: PointMass, y0, mv, t_end, dt, *, x_low=-np.inf, y_high=np.inf, record_times=None,
                    progress=None):
    """Backward RK4 paths of ``model`` from the impact states ``y0`` until the speed reaches the muzzle velocity
    ``mv`` (N,) (or x falls through ``x_low``, the height rises through ``y_high``, or ``t_end``): a
    point_mass_fast.SpeedCrossing, with the positions at ``record_times`` (N, M) (negative, decreasing) if given. On the compiled engine (both cores) when numba is there -- the same steps and the
    same event location as integrate(model, ...), held against it in tests/test_point_mass_fast.py -- else on the
    numpy integrator."""
    n = y0.shape[0]
    compiled_physics = (model.env.calm and not model.yaw2 and model.mach_tilt is None and model.earth_rotation is None
                        and np.isscalar(model.density_scale) and model.density_scale == 1.0
                        and np.isscalar(model.sound_scale) and model.sound_scale == 1.0)
    if point_mass_fast.available() and compiled_physics:
        return point_mass_fast.to_speed(
            model.projectile, model.atmosphere, y0, mv, t_end, dt,
            drag_scale=None if np.isscalar(model.drag_scale) and model.drag_scale == 1.0 else model.drag_scale,
            wind_offset=model.wind_offset, omega=model.omega, x_low=x_low, y_high=y_high, gravity=model.gravity,
            record_times=record_times, progress=progress)
    ev = [_muzzle_event(mv)]
    if np.isfinite(x_low):
        ev.append(Event("far", lambda t, y, idx: x_low - y[:, 0], terminal=True, direction=1))
    if np.isfinite(y_high):
        ev.append(Event("high", lambda t, y, idx: y[:, 1] - y_high, terminal=True, direction=1))
    M = 0 if record_times is None else record_times.shape[1]
    ev += [Event(f"record{k}", lambda t, y, idx, k=k: t - record_times[idx, k], direction=-1) for k in range(M)]
    sol = integrate(model, 0.0, y0, np.broadcast_to(t_end, (n,)), method="rk4", dt=dt, events=ev, progress=progress)
    hit = sol.events["muzzle"]
    rec = None
    if M:
        rec = np.stack([sol.events[f"record{k}"].y[:, :3] for k in range(M)], 1)
        after = np.isfinite(hit.t)[:, None] & (record_times < hit.t[:, None])   # past the muzzle: not on the path
        rec[after] = np.nan
    return point_mass_fast.SpeedCrossing(hit.t, hit.y, sol.t, sol.y, sol.n_steps, rec)


class _Table:
    """Backward paths on a grid (path angle x v_imp/mv x mv): distance back along the line, drop off it, time."""

    def __init__(self, projectile, atmosphere, theta, mv, lr_range, dt, max_range, progress=None, k=40,
                 dtheta=HALF_DEGREE, n_mv=7, ds=None, n_ds=7):
        th_lo, th_hi = float(theta.min()), float(theta.max())
        pad = 1e-4
        # at least MIN_ANGLE_NODES: the local quadratic in path angle must resolve the flat-fire fold, where the
        # near and far roots merge within a few hundredths of a degree (a straight line between two nodes hides it)
        n_th = int(np.clip(max(math.ceil((th_hi - th_lo) / dtheta) + 1, MIN_ANGLE_NODES), 2, 41))
        self.th = np.linspace(th_lo - pad, th_hi + pad, n_th)
        mv_lo, mv_hi = float(mv.min()), float(mv.max())
        self.mvs = np.array([mv_lo]) if mv_hi - mv_lo < 1e-9 else np.linspace(mv_lo, mv_hi, n_mv)
        # drag-scale nodes (the sampled BC): one node when the BC is exact, else n_ds (local quadratic in between)
        ds_lo, ds_hi = (1.0, 1.0) if ds is None else (float(ds.min()), float(ds.max()))
        self.dss = np.array([ds_lo]) if ds_hi - ds_lo < 1e-9 else np.linspace(ds_lo, ds_hi, n_ds)
        # log(v_imp / mv) nodes; when the interval starts at 0, node 0 is the impact itself (no integration)
        self.lr = np.linspace(lr_range[0], lr_range[1], k)
        self.from_impact = lr_range[0] == 0.0
        first = 1 if self.from_impact else 0
        TH, LR, MV, DS = np.meshgrid(self.th, self.lr[first:], self.mvs, self.dss, indexing="ij")
        th, lr, m = TH.ravel(), LR.ravel(), MV.ravel()
        v = np.exp(lr) * m
        y0 = np.zeros((th.size, 6))
        y0[:, 3] = v * np.cos(th)
        y0[:, 4] = v * np.sin(th)
        model = PointMass(projectile, atmosphere, drag_scale=DS.ravel() if self.dss.size > 1 else float(self.dss[0]))
        reach, top = max_range
        t_max = min(60.0, 3.0 * math.hypot(reach, top) / max(float(v.min()), 1.0) + 0.05)
        sol = _back_to_muzzle(model, y0, m, np.full(th.size, -t_max), dt, x_low=-reach, y_high=top,
                              progress=progress)
        # paths stopped beyond the reach (too far, too high, too long) keep their last state: the muzzle lies
        # beyond it, so the sign of F there is right and no bracket is lost
        got = sol.found
        yy = np.where(got[:, None], sol.y, sol.end_y)
        tt = np.where(got, sol.t, sol.end_t)
        x, y = yy[:, 0], yy[:, 1]
        s = -(x * np.cos(th) + y * np.sin(th))
        q = -x * np.sin(th) + y * np.cos(th)
        shape = (n_th, k - first, self.mvs.size, self.dss.size)
        z = np.zeros((n_th, first, self.mvs.size, self.dss.size))
        self.S = np.concatenate([z, s.reshape(shape)], axis=1)
        self.Q = np.concatenate([z, q.reshape(shape)], axis=1)
        self.T = np.concatenate([z, tt.reshape(shape)], axis=1)
        # (angle, mv, drag scale, v_imp node, quantity): each sample's gather is one contiguous (K, 3) block
        self._B = np.ascontiguousarray(np.moveaxis(np.stack([self.S, self.Q, self.T], axis=-1), 1, 3))
        self.n_paths = th.size
        self.n_steps = sol.n_steps

    def at(self, theta, mv, ds=None, cols=None):
        """Interpolate S, Q, T (n, K) at the samples' path angles, muzzle velocities and drag scales (only at the
        v_imp nodes ``cols`` (n, c) when given: (n, c) each)."""
        # local quadratic (Lagrange) through the three nodes nearest each path angle, muzzle velocity and drag scale:
        # Cd(Mach) makes the dependence on mv far from polynomial over the whole span, and the fold in path angle
        # needs the curvature
        jt, wt = _lagrange3(self.th, np.clip(theta, self.th[0], self.th[-1]))
        jm, wm = _lagrange3(self.mvs, mv)
        jd, wd = _lagrange3(self.dss, np.ones(theta.size) if ds is None else ds)
        r = table_kernel.weighted_sum(self._B, jt, wt, jm, wm, jd, wd, cols)
        return [r[:, :, 0], r[:, :, 1], r[:, :, 2]]


def _lagrange3(nodes, x):
    """Indices (n, m) and weights (n, m) of the local quadratic through the three equally spaced ``nodes`` nearest
    each x (m = 3), or the single node (m = 1)."""
    M = nodes.size
    if M == 1:
        return np.zeros((x.size, 1), int), np.ones((x.size, 1))
    dm = nodes[1] - nodes[0]
    j = np.clip(np.rint((x - nodes[0]) / dm).astype(int), 1, M - 2) if M > 3 else np.ones(x.size, int)
    t = (x - nodes[j]) / dm
    idx = np.stack([j - 1, j, j + 1], 1)
    w = np.stack([0.5 * t * (t - 1), 1 - t * t, 0.5 * t * (t + 1)], 1)
    return idx, w


def _hermite_slopes(F, j, h):
    """Catmull-Rom slopes (dF/dlr) at nodes j and j+1 of each row (one-sided at the ends or next to NaN)."""
    n, K = F.shape
    r = np.arange(n)
    f0, f1 = F[r, j], F[r, j + 1]
    jm = np.maximum(j - 1, 0)
    jp = np.minimum(j + 2, K - 1)
    fm, fp = F[r, jm], F[r, jp]
    m0 = np.where(np.isfinite(fm), (f1 - fm) / ((j - jm + 1) * h), (f1 - f0) / h)
    m1 = np.where(np.isfinite(fp), (fp - f0) / ((jp - j) * h), (f1 - f0) / h)
    m0 = np.where(np.isfinite(m0), m0, (f1 - f0) / h)
    m1 = np.where(np.isfinite(m1), m1, (f1 - f0) / h)
    return f0, f1, m0, m1


def _cubic(t, f0, f1, m0, m1, h):
    t2, t3 = t * t, t * t * t
    return (2 * t3 - 3 * t2 + 1) * f0 + (t3 - 2 * t2 + t) * h * m0 + (-2 * t3 + 3 * t2) * f1 + (t3 - t2) * h * m1


def _cubic_slope(t, f0, f1, m0, m1, h):
    """d/dlr of :func:`_cubic` at t (the cell's length h)."""
    return ((6 * t * t - 6 * t) * f0 / h + (3 * t * t - 4 * t + 1) * m0 + (-6 * t * t + 6 * t) * f1 / h
            + (3 * t * t - 2 * t) * m1)


def _cubic_root(lr, F, j, t0=None, t1=None):
    """Refine a root of F (n, K) bracketed in the cell between nodes j and j+1 (in its part [t0, t1] of the cell,
    default all of it) by bisection on the cubic Hermite in log rho with Catmull-Rom slopes."""
    n = F.shape[0]
    h = lr[1] - lr[0]
    f0, f1, m0, m1 = _hermite_slopes(F, j, h)
    a = np.zeros(n) if t0 is None else np.asarray(t0, float).copy()
    b = np.ones(n) if t1 is None else np.asarray(t1, float).copy()
    sa = np.sign(_cubic(a, f0, f1, m0, m1, h))
    for _ in range(40):
        mid = 0.5 * (a + b)
        same = np.sign(_cubic(mid, f0, f1, m0, m1, h)) == sa
        a = np.where(same, mid, a)
        b = np.where(same, b, mid)
    t = 0.5 * (a + b)
    return lr[j] + t * (lr[j + 1] - lr[j])


def _root_function(case, S_, table, rows, cols=None):
    """F (n, K) = muzzle height above ground - sampled muzzle height on the table's nodes (or on the nodes ``cols``
    (n, c) only), and E, N, U, T there."""
    g = case.constraints
    th, az, P, mv, h = S_["pa"][rows], S_["az"][rows], S_["P"][rows], S_["mv"][rows], S_["h"][rows]
    ds = S_.get("ds")
    Sx, Qx, Tx = table.at(th, mv, None if ds is None else ds[rows], cols=cols)
    ct, st = np.cos(th)[:, None], np.sin(th)[:, None]
    x = -Sx * ct - Qx * st
    y = -Sx * st + Qx * ct
    E = P[:, 0:1] + x * np.sin(az)[:, None]
    N = P[:, 1:2] + x * np.cos(az)[:, None]
    U = P[:, 2:3] + y
    F = U - g.ground(E, N) - h[:, None]
    return F, E, N, U, Tx


def _roots_on(F, lr, max_roots, verify=None):
    """Roots of F along the nodes (first = nearest the impact), at most max_roots per row: (row, branch, cell j, t0,
    t1), the root bracketed in [t0, t1] of cell j. Besides sign changes, a cell whose ends have the same sign can hold
    two roots where the path only just reaches the muzzle height (the flat-fire fold, where near and far solutions
    merge): found where the cell's cubic Hermite has an extremum inside it on the other side of zero (and, with
    ``verify(rows, cells, t) -> F`` given, where F evaluated there from the interpolated position and the ground
    itself agrees: a terrain grid's kinks make the cubic through F's nodes swing where F does not)."""
    K = F.shape[1]
    h = lr[1] - lr[0]
    fin = np.isfinite(F[:, :-1]) & np.isfinite(F[:, 1:])
    s0 = np.sign(F[:, :-1])
    s1 = np.sign(F[:, 1:])
    cross = fin & (s0 != s1) & (s1 != 0)
    cross[:, 0] &= s0[:, 0] != 0
    # double roots inside a cell: the cubic's stationary points
    n = F.shape[0]
    cand = fin & (s0 == s1) & (s0 != 0)
    # only where the Catmull-Rom slopes at the two ends differ in sign (F turns inside the cell)
    Fp = np.concatenate([F[:, :1], F, F[:, -1:]], axis=1)
    d0 = Fp[:, 2:-1] - Fp[:, :-3]          # ~ slope at node j
    d1 = Fp[:, 3:] - Fp[:, 1:-2]           # ~ slope at node j + 1
    with np.errstate(invalid="ignore"):
        cand &= (d0 * d1) < 0
    rr, jj = np.nonzero(cand)
    dbl = np.zeros_like(cross)
    t_ext = np.zeros(F[:, :-1].shape)
    if rr.size:
        f0, f1, m0, m1 = _hermite_slopes(F[rr], jj, h)
        # F(t) = c0 + c1 t + c2 t^2 + c3 t^3 (Hermite basis expanded)
        c1 = h * m0
        c2 = -3 * f0 - 2 * h * m0 + 3 * f1 - h * m1
        c3 = 2 * f0 + h * m0 - 2 * f1 + h * m1
        disc = c2 * c2 - 3 * c3 * c1
        ok = disc >= 0
        sq = np.sqrt(np.where(ok, disc, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = np.where(np.abs(c3) > 1e-300, (-c2 + sq) / (3 * c3), -c1 / (2 * c2))
            tb = np.where(np.abs(c3) > 1e-300, (-c2 - sq) / (3 * c3), -c1 / (2 * c2))
        for t in (ta, tb):
            inside = ok & np.isfinite(t) & (t > 0) & (t < 1)
            val = _cubic(np.where(inside, t, 0.5), f0, f1, m0, m1, h)
            hit = inside & (np.sign(val) == -np.sign(f0))
            if verify is not None and hit.any():
                q = np.nonzero(hit)[0]
                hit[q] &= np.sign(verify(rr[q], jj[q], t[q])) == -np.sign(f0[q])
            dbl[rr[hit], jj[hit]] = True
            t_ext[rr[hit], jj[hit]] = t[hit]
    # all roots in order along the nodes: a double cell gives two (its parts before and after the extremum)
    events = []
    for j in range(K - 1):
        c = np.nonzero(cross[:, j])[0]
        if c.size:
            events.append((c, j, np.zeros(c.size), np.ones(c.size)))
        d = np.nonzero(dbl[:, j])[0]
        if d.size:
            te = t_ext[d, j]
            events.append((d, j, np.zeros(d.size), te))
            events.append((d, j, te, np.ones(d.size)))
    count = np.zeros(n, int)
    out = []
    for rows, j, t0, t1 in events:
        keep = count[rows] < max_roots
        rows, t0, t1 = rows[keep], t0[keep], t1[keep]
        if rows.size:
            out.append((rows, count[rows].copy(), np.full(rows.size, j), t0, t1))
            count[rows] += 1
    return out


def _find_roots(case, S_, table, rows_all=None, chunk=20000, max_roots=2, progress=None):
    """(row, branch, log rho, predicted t, predicted ENU) of every root, nearest branch first. ``progress(fraction)``
    after each chunk (where a cancel is noticed)."""
    n = S_["P"].shape[0]
    rows_all = np.arange(n) if rows_all is None else rows_all
    res = {k: [] for k in ("row", "branch", "lr", "t", "enu")}
    for c0 in range(0, rows_all.size, chunk):
        if progress is not None:
            progress(c0 / max(rows_all.size, 1))
        rows = rows_all[c0:c0 + chunk]
        F, E, N, U, T = _root_function(case, S_, table, rows)
        verify = None
        if case.constraints.terrain is not None:
            def verify(r, j, t, E=E, N=N, U=U, rows=rows):
                """F at the point t of cell j from the interpolated position and the terrain itself."""
                hh = table.lr[1] - table.lr[0]
                at = [_cubic(t, *_hermite_slopes(A[r], j, hh), hh) for A in (E, N, U)]
                return at[2] - case.constraints.ground(at[0], at[1]) - S_["h"][rows[r]]
        for r, b, j, t0, t1 in _roots_on(F, table.lr, max_roots, verify):
            lr = _cubic_root(table.lr, F[r], j, t0, t1)
            fr = (lr - table.lr[j]) / (table.lr[1] - table.lr[0])
            pick = lambda A, r=r, j=j, fr=fr: A[r, j] + fr * (A[r, j + 1] - A[r, j])  # noqa: E731
            res["row"].append(rows[r])
            res["branch"].append(b)
            res["lr"].append(lr)
            res["t"].append(pick(T))
            res["enu"].append(np.stack([pick(E), pick(N), pick(U)], 1))
    if not res["row"]:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0), np.zeros(0), np.zeros((0, 3))
    return (np.concatenate(res["row"]), np.concatenate(res["branch"]), np.concatenate(res["lr"]),
            np.concatenate(res["t"]), np.concatenate(res["enu"]))


def _root_jacobian(case, S_, table, sub, lr_sub, chunk=20000):
    """_root_jacobian_block over blocks of ``chunk`` roots (each row's value is its own: the same numbers; the
    table's temporaries of a block, not of every root at once: 400 000 samples' solve peaked 270 MB higher here)."""
    if sub.size <= chunk:
        return _root_jacobian_block(case, S_, table, sub, lr_sub)
    parts = [_root_jacobian_block(case, S_, table, sub[c0:c0 + chunk], lr_sub[c0:c0 + chunk])
             for c0 in range(0, sub.size, chunk)]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _root_jacobian_block(case, S_, table, sub, lr_sub):
    """dR/dpsi along the curve of roots (muzzle at the sampled height) at each root: R the horizontal range back to the
    muzzle, psi the arrival path angle; implicitly, dR/dpsi = R_psi - R_lr F_psi / F_lr.

    The table holds the distance back along the initial line S and the drop off it Q; the muzzle is that (S, Q)
    rotated by psi, x = -S cos psi - Q sin psi (along the azimuth, negative: behind the impact), y = -S sin psi +
    Q cos psi (up). The rotation is differentiated exactly; only the weak dependence of S and Q on psi (gravity's
    angle to the line) comes from differences across the table's angle nodes."""
    th, az, P = S_["pa"][sub], S_["az"][sub], S_["P"][sub]
    mv = S_["mv"][sub]
    ds = None if S_.get("ds") is None else S_["ds"][sub]
    h = table.lr[1] - table.lr[0]
    K = table.lr.size
    u = np.clip((lr_sub - table.lr[0]) / h, 0, K - 1 - 1e-9)
    j = u.astype(int)
    fr = u - j
    # nodes j-1 .. j+2 (clipped): the cubic Hermite through them gives the slopes at the root; near the fold the
    # secant over the cell is not enough (F is tangent to zero there and dR/dpsi ~ 1 / F_lr)
    cols = np.clip(np.stack([j - 1, j, j + 1, j + 2], 1), 0, K - 1)
    at = lambda A: A[:, 1] + fr * (A[:, 2] - A[:, 1])    # noqa: E731
    Sx, Qx, _ = table.at(th, mv, ds, cols=cols)
    S0, Q0 = at(Sx), at(Qx)

    def d_lr(A):
        """d/dlr at the root of the Catmull-Rom cubic through the four nodes of each row."""
        jm, jp = cols[:, 0], cols[:, 3]
        m0 = (A[:, 2] - A[:, 0]) / np.maximum(j + 1 - jm, 1) / h
        m1 = (A[:, 3] - A[:, 1]) / np.maximum(jp - j, 1) / h
        return _cubic_slope(fr, A[:, 1], A[:, 2], m0, m1, h)

    S_lr, Q_lr = d_lr(Sx), d_lr(Qx)
    eps = 0.5 * float(table.th[1] - table.th[0]) if table.th.size > 1 else 1e-4
    lo_, hi_ = float(table.th[0]), float(table.th[-1])
    pp, pm = np.minimum(th + eps, hi_), np.maximum(th - eps, lo_)
    Sp, Qp, _ = table.at(pp, mv, ds, cols=cols)
    Sm, Qm, _ = table.at(pm, mv, ds, cols=cols)
    dpsi = np.maximum(pp - pm, 1e-12)
    S_psi, Q_psi = (at(Sp) - at(Sm)) / dpsi, (at(Qp) - at(Qm)) / dpsi
    c, s = np.cos(th), np.sin(th)
    x = -S0 * c - Q0 * s
    x_psi = -S_psi * c + S0 * s - Q_psi * s - Q0 * c
    y_psi = -S_psi * s - S0 * c + Q_psi * c - Q0 * s
    x_lr = -S_lr * c - Q_lr * s
    y_lr = -S_lr * s + Q_lr * c
    # slope of the ground along the line of fire at the muzzle (central difference over 0.5 m)
    g = case.constraints
    E, N = P[:, 0] + x * np.sin(az), P[:, 1] + x * np.cos(az)
    dE, dN = 0.25 * np.sin(az), 0.25 * np.cos(az)
    G_x = (g.ground(E + dE, N + dN) - g.ground(E - dE, N - dN)) / 0.5
    G_x = np.nan_to_num(G_x)
    F_psi = y_psi - G_x * x_psi
    F_lr = y_lr - G_x * x_lr
    # R = -x (the muzzle is behind the impact)
    with np.errstate(divide="ignore", invalid="ignore"):
        return -x_psi + x_lr * F_psi / F_lr, F_lr


FINE_NODES = 48              # v_imp nodes of the fine predictor table


def _refine_roots(case, S_, atm, rows, lr, dt, max_range, max_roots, progress=None):
    """A fine table over the span of the coarse roots (of the samples ``rows`` that have any); every root of those
    samples found again on it (not matched to the coarse ones: near the flat-fire fold the coarse table can place
    both roots of a sample in one place), and the Jacobian dR/dpsi of each. Returns (paths integrated, rows,
    branch, log rho, predicted t, predicted ENU, dR/dpsi) per root."""
    a, c = float(lr.max()), float(lr.min())
    pad = 0.05 * (a - c) + 0.002 + 0.02 * abs(c)
    lo_, hi_ = (0.0 if a + pad >= 0 else a + pad), c - pad
    sub = np.unique(rows)
    # quadratic in path angle, muzzle velocity and drag scale: 1 deg and 5 x 5 nodes hold the predicted muzzle height
    # to ~0.1 mm for rifles (numerics.predictor_height_miss_m) at a third of the paths of 0.5 deg and 7 x 7
    table = _Table(case.projectile, atm, S_["pa"][sub], S_["mv"][sub], (lo_, hi_), dt, max_range,
                   progress=progress, k=FINE_NODES, dtheta=math.radians(1.0), n_mv=5,
                   ds=None if S_.get("ds") is None else S_["ds"][sub], n_ds=5)
    r2, b2, lr2, t2, enu2 = _find_roots(case, S_, table, rows_all=sub, max_roots=max_roots)
    jac = np.full(r2.size, np.nan)
    f_lr = np.full(r2.size, np.nan)
    if r2.size:
        jac, f_lr = _root_jacobian(case, S_, table, r2, lr2)
    # each root's cell of the table, half a cell wider on each side: the Newton steps on the exact paths stay in it
    # (a root next to a terrain kink would otherwise be carried onto its neighbour and counted twice)
    h = table.lr[1] - table.lr[0]
    j = np.clip(np.floor((lr2 - table.lr[0]) / h), 0, table.lr.size - 2).astype(int)
    a, b = table.lr[j] - 0.5 * h, table.lr[j + 1] + 0.5 * h
    bracket = np.stack([np.minimum(a, b), np.maximum(a, b)], 1)
    return table.n_paths, r2, b2, lr2, t2, enu2, jac, f_lr, bracket


NEWTON_ITERATIONS = 3        # at most, on the exact paths, towards the sampled muzzle height
ROOT_TOLERANCE = 1e-3        # m: a root's muzzle within this of the sampled height needs no Newton step
NOT_A_ROOT = 0.01            # m: on a terrain grid, a root still this far from it after the steps is none
SAME_ROOT = 0.01             # m: two converged roots of one sample this close are one


def _same_roots(rows, pos, converged):
    """Boolean (n,): the second and later of converged roots of one sample whose muzzles lie within SAME_ROOT."""
    dup = np.zeros(rows.size, bool)
    k = np.nonzero(converged)[0]
    if k.size < 2:
        return dup
    o = k[np.lexsort((pos[k, 0], rows[k]))]
    same = (rows[o[1:]] == rows[o[:-1]]) & (np.linalg.norm(pos[o[1:]] - pos[o[:-1]], axis=1) < SAME_ROOT)
    dup[o[1:][same]] = True
    return dup


def _integrate_roots(case, S_, model_args, rows, lr, tpred, dt, progress=None, record=False):
    """Exact backward paths of the roots: ONE batched call. Returns muzzle states and times, impact speeds, the model,
    the steps, and (``record``) the positions (n, PATH_POINTS, 3) (shot frame) at equal fractions of the predicted
    time of flight ``tpred`` (NaN past the muzzle) for the line-of-sight test (inverse/obstacles.py)."""
    th, az, mv = S_["pa"][rows], S_["az"][rows], S_["mv"][rows]
    v = np.exp(lr) * mv
    y0 = np.zeros((rows.size, 6))
    y0[:, 3] = v * np.cos(th)
    y0[:, 4] = v * np.sin(th)
    wind_off = None
    if S_["wind"] is not None:
        W = S_["wind"][rows]
        wind_off = _wind_in_shot_frame(W, az)
    ds = S_.get("ds")
    model = PointMass(*model_args["pos"], wind_offset=wind_off, **model_args["kw"],
                      **({} if ds is None else {"drag_scale": ds[rows]}))
    t_end = 1.1 * tpred - 8 * dt - 0.002
    times = None
    if record:
        times = tpred[:, None] * (np.arange(1, PATH_POINTS + 1) / (PATH_POINTS + 1))[None, :]
    sol = _back_to_muzzle(model, y0, mv, t_end, dt, record_times=times, progress=progress)
    return sol.y, sol.t, v, model, sol.n_steps, sol.recorded


def _to_enu_points(P, az, pts):
    """Shot-frame positions ``pts`` (n, m, 3) of paths with impacts ``P`` (n, 3) and azimuths ``az`` (n,) in ENU."""
    fwd, right = _frames(az)
    return (P[:, None, :] + pts[..., 0:1] * fwd[:, None, :] + pts[..., 2:3] * right[:, None, :]
            + pts[..., 1:2] * np.array([0.0, 0.0, 1.0]))


def _to_enu(P, az, ys):
    fwd, right = _frames(az)
    up = np.array([0.0, 0.0, 1.0])
    pos = P + ys[:, 0:1] * fwd + ys[:, 1:2] * up + ys[:, 2:3] * right
    vel = ys[:, 3:4] * fwd + ys[:, 4:5] * up + ys[:, 5:6] * right
    return pos, vel


def _auto_dt(case: Case) -> float:
    if case.solver.dt:
        return case.solver.dt
    return float(np.clip(3.2 / case.muzzle_velocity, 2.5e-4, 0.008))


def _tolerance(case: Case, range_scale: float) -> float:
    scales = []
    for e in case.path_items():
        ps = e.position_sigma[e.position_sigma > 0]
        if ps.size:
            scales.append(float(ps.min()))
        s = e.direction_sigma()
        if s:
            scales.append(s * max(range_scale, 1.0))
    scale = min(scales) if scales else 0.01
    return float(np.clip(0.05 * scale, 1e-4, 0.01))


def solve(case: Case, samples: int | None = None, seed: int | None = None, *, dt: float | None = None,
          progress=None, keep_paths: bool = False, model: str = "point-mass", refine_candidates: int | None = None,
          refine_iterations: int | None = None) -> SolveResult:
    """The inverse solve. ``progress(stage, fraction)`` is called as it goes.

    ``model`` "mpm" or "6dof": after the point-mass solve, refine the final candidates with that model
    (:func:`refine`; the result's ``summary["refinement"]``). The point-mass result stays the main result.
    """
    if len(case.paths) > 1:
        raise InputError(case.source, "evidence", "the items of one bullet path here (this case has "
                         f"{len(case.paths)} paths: `reconstruct solve CASE.toml` solves them together and compares "
                         "their origins; in Python reconstruct.inverse.origins.solve_scene)", ", ".join(case.paths))
    targets.check_path(case)
    if model != "point-mass":
        refinement_inputs(case, model)      # a clear error before any work when the projectile cannot do it
    res = _solve(case, samples, seed, dt=dt, progress=progress, keep_paths=keep_paths)
    if model != "point-mass" and res.status == "ok":
        refine(res, model, candidates=refine_candidates, iterations=refine_iterations, progress=progress)
    return res


def _bullet_paths(case, S_, rng, dt, atm, reach, rho_lo, prog):
    """Steps 1-3 of the solve for one projectile (case.projectile) and the samples S_: the solutions (dict of
    arrays over roots, ``sample`` indexing S_; ``weight`` normalised within this call, ``logw`` -inf where
    rejected), the numerics, and the PointMass of the exact paths."""
    n = S_["P"].shape[0]
    cons = case.constraints
    items = case.path_items()
    S_ = dict(S_, ds=_drag_scale(case.projectile, S_))
    # 1. predictor table (coarse, over every impact speed considered)
    table = _Table(case.projectile, atm, S_["pa"], S_["mv"], (0.0, math.log(rho_lo)), min(2 * dt, 0.008),
                   reach, progress=lambda f: prog("predictor table", f), k=40,
                   dtheta=math.radians(1.0), n_mv=3, ds=S_["ds"], n_ds=3)
    # 2. roots, dropped early where the predicted muzzle is clearly outside the region limits, then refined
    prog("finding impact speeds", 0.0)
    max_roots = 6 if case.constraints.terrain is not None else 2
    rows, branch, lr, tpred, enu = _find_roots(case, S_, table, max_roots=max_roots,
                                               progress=lambda f: prog("finding impact speeds", f))
    n_coarse = rows.size
    keep = _plausible(cons, enu, S_["P"][rows])
    rows, branch, lr, tpred, enu = rows[keep], branch[keep], lr[keep], tpred[keep], enu[keep]
    fine_paths = 0
    jac = f_lr = np.full(rows.size, np.nan)
    bracket = np.full((rows.size, 2), np.nan)
    if rows.size:
        fine_paths, rows, branch, lr, tpred, enu, jac, f_lr, bracket = _refine_roots(
            case, S_, atm, rows, lr, dt, reach, max_roots, progress=lambda f: prog("predictor table (fine)", f))
        keep = _plausible(cons, enu, S_["P"][rows])
        rows, branch, lr, tpred, enu = rows[keep], branch[keep], lr[keep], tpred[keep], enu[keep]
        jac, f_lr, bracket = jac[keep], f_lr[keep], bracket[keep]
    model_args = {"pos": (case.projectile, atm, None), "kw": {"latitude": case.latitude,
                                                             "azimuth": float(np.median(S_["az"]))}}
    numerics = {"method": "rk4", "samples": n, "table_paths": table.n_paths + fine_paths, "roots_found": n_coarse,
                "roots_integrated": int(rows.size)}
    sol = {}
    if rows.size:
        # step check: step-halving on the longest and some random roots
        tol = _tolerance(case, float(np.median(np.abs(table.S[:, 1:, 0][np.isfinite(table.S[:, 1:, 0])]))
                                     if np.isfinite(table.S).any() else 10.0))
        longest = np.argsort(tpred)[:8]
        pick = np.unique(np.concatenate([longest, rng.choice(rows.size, min(8, rows.size), replace=False)]))
        tof_nom = float(np.median(-tpred))
        dt = min(dt, max(tof_nom / 12.0, 1e-5)) if case.solver.dt is None else dt
        err = math.inf
        for _ in range(6):
            ya = _integrate_roots(case, S_, model_args, rows[pick], lr[pick], tpred[pick], dt)[0]
            yb = _integrate_roots(case, S_, model_args, rows[pick], lr[pick], tpred[pick], dt / 2)[0]
            diff = np.linalg.norm(ya[:, :3] - yb[:, :3], axis=1)
            err = float(np.nanmax(diff) * 16 / 15) if np.isfinite(diff).any() else 0.0
            if err <= tol or case.solver.dt is not None:
                break
            dt /= 2
        numerics.update({"dt_s": dt, "step_error_m": err, "step_tolerance_m": tol})
        # 3. exact paths, one call
        check_los = bool(case.obstacles) or cons.terrain is not None
        ym, tm, v_imp, model, nsteps, rec = _integrate_roots(case, S_, model_args, rows, lr, tpred, dt,
                                                             progress=lambda f: prog("backward paths", f),
                                                             record=check_los)
        numerics["steps"] = nsteps
        P = S_["P"][rows]
        lo, hi = cons.muzzle_height

        def muzzle(ym, tm):
            found = np.isfinite(tm)
            pos, vel = _to_enu(P, S_["az"][rows], np.nan_to_num(ym))
            pos[~found] = np.nan
            return found, pos, vel, pos[:, 2] - cons.ground(pos[:, 0], pos[:, 1])

        found, pos, vel, h_exact = muzzle(ym, tm)
        miss = h_exact - S_["h"][rows]
        numerics["predictor_height_miss_m"] = {
            "median_abs": float(np.nanmedian(np.abs(miss))) if found.any() else None,
            "p99_abs": float(np.nanpercentile(np.abs(miss), 99)) if found.any() else None}
        # Newton steps on the exact paths where the predictor missed the sampled muzzle height by more than
        # ROOT_TOLERANCE (steep subsonic shots with a wide BC spread, terrain): the muzzle height is then the sampled
        # one, so its prior stays uniform in the band and the Jacobian belongs to the solution
        corrected = np.zeros(rows.size, bool)
        for _ in range(NEWTON_ITERATIONS):
            fix = found & (np.abs(miss) > ROOT_TOLERANCE) & np.isfinite(f_lr) & (np.abs(f_lr) > 0)
            if not fix.any():
                break
            corrected |= fix
            k = np.nonzero(fix)[0]
            lr[k] = np.clip(lr[k] - miss[k] / f_lr[k], bracket[k, 0], bracket[k, 1])
            y2, t2, v2, _, _, r2 = _integrate_roots(case, S_, model_args, rows[k], lr[k], 1.15 * tpred[k] - 0.01, dt,
                                                    record=check_los)
            ym, tm, v_imp = ym.copy(), tm.copy(), v_imp.copy()
            ym[k], tm[k], v_imp[k] = y2, t2, v2
            if check_los:
                rec[k] = r2
            found, pos, vel, h_exact = muzzle(ym, tm)
            miss = h_exact - S_["h"][rows]
        numerics["newton_corrected"] = int(corrected.sum())
        # one root found twice: on a terrain grid the predictor's cubic through the ground's kinks can show extra
        # roots next to a true one, which the Newton steps then bring onto it; keep one of each (same sample, same
        # converged muzzle within SAME_ROOT), else that solution would count twice
        dup = _same_roots(rows, pos, found & (np.abs(miss) <= ROOT_TOLERANCE))
        if cons.terrain is not None:
            # and roots that do not converge onto the sampled muzzle height there are not roots of that sample
            dup |= found & ~(np.abs(miss) <= NOT_A_ROOT)
        numerics["duplicate_roots_dropped"] = int(dup.sum())
        found &= ~dup
        numerics["height_miss_m"] = {
            "median_abs": float(np.nanmedian(np.abs(miss))) if found.any() else None,
            "p99_abs": float(np.nanpercentile(np.abs(miss), 99)) if found.any() else None}
        in_band = found & (h_exact >= lo - 1e-9) & (h_exact <= hi + 1e-9)
        in_reg = cons.region_ok(np.nan_to_num(pos, nan=np.inf), P)
        logw = S_["logw"][rows].copy()
        ev0 = items[0]
        if ev0.impact_speed is not None:
            logw += -0.5 * ((v_imp - ev0.impact_speed) / ev0.impact_speed_sigma) ** 2
        # the stated prior per plan area and the Jacobian from the sampled directions to positions (weights.py)
        rng_h = np.hypot(pos[:, 0] - P[:, 0], pos[:, 1] - P[:, 1])
        log_prior = case.prior.log_density(pos[:, 0], pos[:, 1], rng_h)
        log_jac = log_jacobian(rng_h, jac, S_["pa"][rows])
        logw += log_prior + log_jac
        ok = in_band & in_reg & np.isfinite(logw)
        # line of sight: candidates whose path passes through an obstacle or under the terrain get no weight; their
        # weight without that test is kept to say how much posterior mass the obstacles removed (obstacles.py)
        blocked = np.full(rows.size, -1)
        if check_los and ok.any():
            k = np.nonzero(ok)[0]
            line = np.concatenate([np.zeros((k.size, 1, 3)), rec[k], np.nan_to_num(ym[k, None, :3])], axis=1)
            line = np.where(np.isfinite(line), line, ym[k, None, :3])     # points past the muzzle: the muzzle
            enu = _to_enu_points(P[k], S_["az"][rows[k]], line)
            blocked[k] = obstacles.blocked_by(case.obstacles, cons.terrain, enu, items)
        logw_unblocked = np.where(ok, logw, -np.inf)
        ok &= blocked < 0
        logw = np.where(ok, logw, -np.inf)
        speed0 = np.linalg.norm(vel, axis=1)
        sol = {"sample": rows, "branch": branch, "e_m": pos[:, 0], "n_m": pos[:, 1], "u_m": pos[:, 2],
               "range_m": np.hypot(pos[:, 0] - P[:, 0], pos[:, 1] - P[:, 1]),
               "muzzle_height_m": h_exact,
               "quadrant_elevation_deg": np.degrees(np.arcsin(np.clip(vel[:, 2] / np.maximum(speed0, 1e-9), -1, 1))),
               "azimuth_deg": np.degrees(np.mod(np.arctan2(vel[:, 0], vel[:, 1]), 2 * math.pi)),
               "time_of_flight_s": -tm, "impact_speed_mps": v_imp, "muzzle_velocity_mps": S_["mv"][rows],
               "impact_e_m": P[:, 0], "impact_n_m": P[:, 1], "impact_u_m": P[:, 2],
               "impact_azimuth_deg": np.degrees(S_["az"][rows]), "impact_path_angle_deg": np.degrees(S_["pa"][rows]),
               "in_band": in_band, "in_region": in_reg, "logw": logw, "log_prior": log_prior,
               "blocked_by": blocked, "logw_unblocked": logw_unblocked,
               "log_jacobian": log_jac}
        sol["drag_scale"] = np.ones(rows.size) if S_["ds"] is None else S_["ds"][rows]
        if S_["wind"] is not None:
            for k, c in enumerate(("wind_e_mps", "wind_n_mps", "wind_u_mps")):
                sol[c] = S_["wind"][rows, k]
        numerics["fraction_with_root"] = float(np.unique(rows).size / n)
    else:
        numerics.update({"dt_s": dt, "step_error_m": None, "fraction_with_root": 0.0})
        model = None

    return sol, numerics, model


def _several_bullets(case, S_, rng, dt, atm, reach, rho_lo, prog):
    """Several possible bullets: each sample draws its bullet from the prior weights; one batched solve per bullet
    over its samples; the weights are normalised over all bullets together (an impact speed likelihood, say, then
    favours the bullet whose paths match it)."""
    n = S_["P"].shape[0]
    bl = case.bullets
    prior = np.array([b[2] for b in bl], float)
    bidx = rng.choice(len(bl), n, p=prior / prior.sum())
    S_["bullet"] = bidx
    parts, nums, models = [], [], []
    for b, (bid, proj, _) in enumerate(bl):
        sub = np.nonzero(bidx == b)[0]
        if sub.size == 0:
            nums.append({"bullet": bid, "samples": 0})
            models.append(None)
            continue
        S_b = {k: (v[sub] if isinstance(v, np.ndarray) and v.shape[:1] == (n,) else v) for k, v in S_.items()}
        case_b = replace(case, projectile=proj)
        sol_b, num_b, model_b = _bullet_paths(case_b, S_b, rng, dt, atm, reach, rho_lo,
                                              lambda st, f, bid=bid: prog(f"{st} ({bid})", f))
        if sol_b:
            sol_b["sample"] = sub[sol_b["sample"]]
            sol_b["bullet"] = np.full(sol_b["sample"].size, b)
            parts.append(sol_b)
        num_b["bullet"] = bid
        nums.append(num_b)
        models.append(model_b)
    sol = {}
    if parts:
        keys = [k for k in parts[0] if all(k in p_ for p_ in parts)]
        sol = {k: np.concatenate([p_[k] for p_ in parts]) for k in keys}
    got = [x for x in nums if x.get("samples")]
    numerics = {"method": "rk4", "samples": n, "bullets": nums,
                "table_paths": int(sum(x.get("table_paths", 0) for x in got)),
                "roots_found": int(sum(x.get("roots_found", 0) for x in got)),
                "roots_integrated": int(sum(x.get("roots_integrated", 0) for x in got)),
                "dt_s": min((x["dt_s"] for x in got if x.get("dt_s")), default=dt),
                "step_error_m": max((x["step_error_m"] for x in got if x.get("step_error_m") is not None),
                                    default=None),
                "step_tolerance_m": min((x["step_tolerance_m"] for x in got if x.get("step_tolerance_m")),
                                        default=None),
                "steps": max((x.get("steps", 0) for x in got), default=0),
                "fraction_with_root": float(np.unique(sol["sample"]).size / n) if sol else 0.0}
    return sol, numerics, models


def bullet_posterior(case, sol, w) -> list[dict] | None:
    """Per possible bullet: prior and posterior weight, samples, accepted and effective solutions, median range."""
    bl = getattr(case, "bullets", None) or []
    if len(bl) <= 1:
        return None
    tot = float(w.sum())
    out = []
    for b, (bid, proj, prior) in enumerate(bl):
        m = (sol["bullet"] == b) if sol else np.zeros(0, bool)
        wb = w[m] if sol else np.zeros(0)
        e = {"id": bid, "name": proj.name, "drag": proj.drag.label, "prior": float(prior),
             "posterior": float(wb.sum() / tot) if tot > 0 else None,
             "accepted": int((wb > 0).sum()), "effective": effective_size(wb) if wb.size else 0.0}
        if (wb > 0).any():
            e["range_m"] = _intervals(sol["range_m"][m], wb)
            e["impact_speed_mps"] = _intervals(sol["impact_speed_mps"][m], wb)
        out.append(e)
    return out


def _solve(case: Case, samples: int | None = None, seed: int | None = None, *, dt: float | None = None,
           progress=None, keep_paths: bool = False) -> SolveResult:
    n = int(samples or case.solver.samples or DEFAULT_SAMPLES)
    seed = case.solver.seed if seed is None else seed
    seed = 0 if seed is None else int(seed)
    rng = np.random.default_rng(seed)

    def prog(stage, frac):
        if progress is not None:
            progress(stage, frac)

    prog("sampling the evidence", 0.0)
    S_ = sample_evidence(case, n, rng)
    cons = case.constraints
    items = case.path_items()
    P0 = items[0].position
    atm = _Shifted(case.atmosphere, float(P0[2]))
    max_range = cons.max_range or DEFAULT_MAX_RANGE
    reach = _reach(cons, P0, max_range)
    v_min = case.solver.min_impact_speed or 0.3 * case.muzzle_velocity
    rho_lo = min(0.95, v_min / float(S_["mv"].max()))
    dt = float(dt or _auto_dt(case))
    reasons = []
    consistency = path_consistency(case)
    for c in consistency:
        if not c["consistent"]:
            reasons.append(f"the line through the items of the path and the direction measured at {c['item']} differ "
                           f"by {c['angle_deg']:.2f} deg, against a combined uncertainty of "
                           f"{c['combined_sigma_deg']:.2f} deg (p = {c['p_value']:.1e})")

    bl = getattr(case, "bullets", None) or []
    if len(bl) <= 1:
        sol, numerics, model = _bullet_paths(case, S_, rng, dt, atm, reach, rho_lo, prog)
    else:
        sol, numerics, model = _several_bullets(case, S_, rng, dt, atm, reach, rho_lo, prog)
    rows = sol.get("sample", np.zeros(0, int))

    # Pareto-smoothed importance weights over every solution (all bullets together)
    k_hat = math.nan
    if sol:
        lw = sol["logw"]
        fin = np.isfinite(lw)
        sol["weight"] = np.where(fin, np.exp(lw - (lw[fin].max() if fin.any() else 0.0)), 0.0)
    if sol and fin.any():
        numerics["effective_samples_raw"] = effective_size(sol["weight"])
        lw, k_hat = psis(sol["logw"])
        sol["weight"] = np.where(np.isfinite(lw), np.exp(lw), 0.0)
    numerics["pareto_k"] = None if not math.isfinite(k_hat) else float(k_hat)
    if sol:
        # branches = the separate modes of the posterior in range (near / far), not the backward solve's root order
        sol["root"] = sol["branch"]
        sol["branch"] = range_modes(sol["range_m"], sol["weight"])

    # 4. straight line from the same samples
    prog("straight-line estimate", 0.0)
    straight = _straight_line(case, S_)

    # 5. summary
    w = sol.get("weight", np.zeros(0))
    ess = effective_size(w) if w.size else 0.0
    numerics["effective_samples"] = ess
    if rows.size == 0 or not (w > 0).any():
        why = _why_empty(case, S_, sol, n)
        reasons.append(why)
    elif (w > 0).sum() < max(MIN_ACCEPTED, 1e-3 * n) or ess < MIN_EFFECTIVE_HARD:
        reasons.append(f"the constraints hold for only {int((w > 0).sum())} of {n} samples ({ess:.1f} effective): "
                       "the evidence and the constraints hold together only in the far tails of the stated "
                       "uncertainties")
    diagnostics = []
    if not reasons and ess < MIN_EFFECTIVE:
        diagnostics.append(f"few effective samples ({ess:.0f} of {n} drawn): the regions and intervals are coarse; "
                           f"run again with more samples (e.g. --samples {int(n * min(50, math.ceil(4 * MIN_EFFECTIVE / max(ess, 1.0))))})")
    if not reasons and numerics.get("pareto_k") is not None and numerics["pareto_k"] > K_HAT_GOOD:
        diagnostics.append(f"the importance weights have a heavy tail (Pareto k-hat {numerics['pareto_k']:.2f} > "
                           f"{K_HAT_GOOD}): a few solutions carry much of the weight (usually near the flat-fire "
                           "fold); the answer is less reliable than its effective sample size suggests: run again "
                           "with more samples")
    numerics["diagnostics"] = diagnostics
    status = "contradiction" if reasons else "ok"
    summary = {"status": status, "case": {"id": case.id, "title": case.title, "file": case.source},
               "projectile": {"name": case.projectile.name, "id": case.projectile.id, "drag": case.projectile.drag.label,
                              "mass_kg": case.projectile.mass, "diameter_m": case.projectile.diameter,
                              "bc_sigma": _bc_sigma(case.projectile)},
               "path_consistency": consistency, "contradiction": {"reasons": reasons} if reasons else None,
               "evidence_uncertainty": direction_methods.evidence_uncertainty_table(case)}
    best = None
    if status == "ok":
        shooter, best = _summarize(case, sol, w)
        summary["shooter"] = shooter
    else:
        summary["shooter"] = None
    summary["straight_line"] = _summarize_straight(straight, summary.get("shooter"), n)
    summary["samples"] = {"drawn": n, "solutions": int(rows.size), "accepted": int((w > 0).sum()),
                          "effective": ess, "seed": seed,
                          "branches": int(sol["branch"][w > 0].max() + 1) if (w > 0).any() else 0}
    post = bullet_posterior(case, sol, w)
    if post is not None:
        summary["bullets"] = post
    los = line_of_sight_summary(case, sol)
    if los is not None:
        summary["line_of_sight"] = los
    summary["numerics"] = numerics
    summary["assumptions"] = assumptions(case)
    return SolveResult(case, status, summary, sol, straight, numerics, best, reasons, model, atm)


def trace(res: SolveResult, sel, n_points: int | None = None) -> list[dict]:
    """Re-trace solutions ``sel`` (indices into res.solutions) with their step history, in ENU, forward in time.

    Each path: t (flight time from the muzzle, s), pos (k, 3) ENU, speed (m/s), mach, height above the ground (m).
    With ``n_points`` the path is resampled on its dense output at that many equal times. With several possible
    bullets each path is flown with its own bullet.
    """
    sol = res.solutions
    sel = np.atleast_1d(np.asarray(sel, int))
    bl = getattr(res.case, "bullets", None) or []
    if len(bl) > 1 and "bullet" in sol:
        out = [None] * sel.size
        bs = sol["bullet"][sel]
        for b in np.unique(bs):
            k = np.nonzero(bs == b)[0]
            for j, path in zip(k, _trace(res, sel[k], bl[int(b)][1], n_points), strict=True):
                out[j] = path
        return out
    return _trace(res, sel, res.case.projectile, n_points)


def _trace(res: SolveResult, sel, projectile, n_points=None) -> list[dict]:
    sol = res.solutions
    th = np.radians(sol["impact_path_angle_deg"][sel])
    az = np.radians(sol["impact_azimuth_deg"][sel])
    v = sol["impact_speed_mps"][sel]
    mv = sol["muzzle_velocity_mps"][sel]
    P = np.stack([sol["impact_e_m"][sel], sol["impact_n_m"][sel], sol["impact_u_m"][sel]], 1)
    y0 = np.zeros((sel.size, 6))
    y0[:, 3] = v * np.cos(th)
    y0[:, 4] = v * np.sin(th)
    wind_off = None
    if "wind_e_mps" in sol:
        W = np.stack([sol["wind_e_mps"][sel], sol["wind_n_mps"][sel], sol["wind_u_mps"][sel]], 1)
        wind_off = _wind_in_shot_frame(W, az)
    case = res.case
    model = PointMass(projectile, res.atmosphere, None, latitude=case.latitude,
                      azimuth=float(np.median(az)), wind_offset=wind_off,
                      **({"drag_scale": sol["drag_scale"][sel]} if "drag_scale" in sol else {}))
    tof = sol["time_of_flight_s"][sel]
    dt = res.numerics.get("dt_s", 0.002)
    out_sol = integrate(model, 0.0, y0, -(1.1 * tof + 5 * dt), method="rk4", dt=dt, events=[_muzzle_event(mv)],
                        record=True)
    paths = []
    for k in range(sel.size):
        if n_points:
            T = out_sol.t[k]
            times = np.linspace(0.0, T, n_points)
            ys = out_sol.sample(k, times)
            ts = times
        else:
            ts, ys = out_sol.trajectory(k)
        pos, vel = _to_enu(np.broadcast_to(P[k], (ts.size, 3)), np.full(ts.size, az[k]), ys)
        idx = np.full(ts.size, k)
        mach = model.mach(ys, idx)
        flight = ts - out_sol.t[k]          # 0 at the muzzle, tof at the impact
        o = np.argsort(flight)
        paths.append({"t": flight[o], "pos": pos[o], "speed": np.linalg.norm(vel, axis=1)[o], "mach": mach[o],
                      "height": (pos[:, 2] - case.constraints.ground(pos[:, 0], pos[:, 1]))[o]})
    return paths


def line_of_sight_summary(case, sol) -> dict | None:
    """What the obstacles and the terrain removed (inverse/obstacles.py): the share of the posterior (weights before
    the test) on paths each one blocks, and where those shooters stood (range interval, plan centroid)."""
    obs, terrain = case.obstacles, case.constraints.terrain
    if not obs and terrain is None:
        return None
    entries = [{"id": o.id, "kind": o.kind, "description": o.describe()} for o in obs]
    if terrain is not None:
        entries.append({"id": "terrain", "kind": "terrain", "description": terrain.describe()})
    out = {"meaning": "posterior mass on candidate paths that pass through a solid obstacle or under the terrain "
                      "(weights before the line-of-sight test), removed from the answer",
           "path_points": PATH_POINTS + 2,
           "resolution": "each path is a polyline through its points: off the true path by at most the sagitta "
                         "g t^2 / 8 of a piece of flight time t",
           "mass_removed": 0.0, "obstacles": entries}
    for e in entries:
        e["mass_removed"] = 0.0
    if not sol or "blocked_by" not in sol:
        return out
    lu = sol["logw_unblocked"]
    fin = np.isfinite(lu)
    if not fin.any():
        return out
    wu = np.where(fin, np.exp(lu - lu[fin].max()), 0.0)
    wu /= wu.sum()
    b = sol["blocked_by"]
    out["mass_removed"] = float(wu[b >= 0].sum())
    for j, e in enumerate(entries):
        m = (b == j) & (wu > 0)
        e["mass_removed"] = float(wu[m].sum())
        e["solutions_blocked"] = int(m.sum())
        if m.any():
            wm = wu[m]
            e["range_m"] = [float(weighted_quantile(sol["range_m"][m], wm, q)) for q in (0.025, 0.5, 0.975)]
            e["position_m"] = [float(np.average(sol["e_m"][m], weights=wm)),
                               float(np.average(sol["n_m"][m], weights=wm))]
    return out


def _why_empty(case, S_, sol, n):
    lo, hi = case.constraints.muzzle_height
    if not sol:
        return (f"no sample's backward path reaches a muzzle height between {lo:.2f} m and {hi:.2f} m above the ground "
                f"with the muzzle velocity before its impact speed falls below the minimum considered (or within "
                f"{case.constraints.max_range or DEFAULT_MAX_RANGE:.0f} m): the direction, the ground and the muzzle "
                "height band cannot all hold")
    inb = int(sol["in_band"].sum())
    inr = int((sol["in_band"] & sol["in_region"]).sum())
    blocked = sol.get("blocked_by", np.zeros(0, int))
    if (blocked >= 0).any() and inr > 0:
        names = [o.id for o in case.obstacles] + ["the terrain"]
        counts = ", ".join(f"{names[j]} {int((blocked == j).sum())}" for j in np.unique(blocked[blocked >= 0]))
        return (f"of {n} samples, {inr} solutions fit the evidence, the height band and the region limits, and every "
                f"one of them passes through an obstacle ({counts}): no shooter position has a clear line of fire")
    return (f"of {n} samples, {inb} solutions put the muzzle in the height band and {inr} of those lie inside the "
            "region limits with non-zero weight: the constraints cannot all hold")


def _line_distance(g, P, d, h):
    """Distance s > 0 back along the straight line P - s d to the muzzle height h above the ground (NaN if none)."""
    if g.terrain is not None:
        return _line_meets_terrain(g, P, d, h)
    gE, gN = g.ground_slope
    denom = d[:, 2] - gE * d[:, 0] - gN * d[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        return (P[:, 2] - g.ground(P[:, 0], P[:, 1]) - h) / denom


def _straight_line(case, S_, use_region=True):
    """The straight-line (trajectory rod) answer from the same samples, under the same prior: its weights carry the
    prior and the Jacobian of its own map from direction to position (R = s * horizontal part of d)."""
    g = case.constraints
    P, d, h = S_["P"], S_["d"], S_["h"]
    s = _line_distance(g, P, d, h)
    ok = np.isfinite(s) & (s > 0)
    pos = P - np.where(ok, s, np.nan)[:, None] * d
    if use_region:
        ok &= g.region_ok(np.nan_to_num(pos, nan=np.inf), P)
        if (case.obstacles or g.terrain is not None) and ok.any():
            # the same line of sight as the curved answer's (a straight line is one piece)
            k = np.nonzero(ok)[0]
            line = np.stack([P[k], pos[k]], axis=1)
            ok[k] &= obstacles.blocked_by(case.obstacles, g.terrain, line, case.path_items()) < 0
    rng_h = np.hypot(pos[:, 0] - P[:, 0], pos[:, 1] - P[:, 1])
    eps = 1e-5
    R_at = lambda da: _line_distance(g, P, direction_from_angles(S_["az"], S_["pa"] + da), h) * np.cos(S_["pa"] + da)  # noqa: E731
    with np.errstate(invalid="ignore"):
        dR = (R_at(eps) - R_at(-eps)) / (2 * eps)
        lw = S_["logw"] + case.prior.log_density(pos[:, 0], pos[:, 1], rng_h) + log_jacobian(rng_h, dR, S_["pa"])
    ok &= np.isfinite(lw)
    w = np.zeros(lw.size)
    if ok.any():
        sm, _ = psis(np.where(ok, lw, -np.inf))
        w = np.where(ok, np.exp(sm), 0.0)
    out = {"e_m": pos[:, 0], "n_m": pos[:, 1], "u_m": pos[:, 2], "weight": w,
           "range_m": rng_h,
           "elevation_deg": -np.degrees(S_["pa"]), "azimuth_deg": np.degrees(S_["az"])}
    if use_region:
        out["unconstrained"] = _straight_line(case, S_, use_region=False)
    return out


def _line_meets_terrain(g, P, d, h, max_steps=2000):
    """Distance s > 0 back along the straight line P - s d to the first point at height h above the terrain (NaN if
    none inside the grid and max_range): a march in steps of at most half the grid spacing, then bisection."""
    n = P.shape[0]
    horiz = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-6)
    R = g.max_range or DEFAULT_MAX_RANGE
    s_max = np.minimum(R / horiz, 1e5)
    t = g.terrain
    ext = float(np.hypot(t.e[-1] - t.e[0], t.n[-1] - t.n[0]))
    k = int(np.clip(math.ceil(min(float(s_max.max()), ext / float(horiz.min()) + 1.0) / (0.5 * t.spacing)), 64,
                    max_steps))

    def F(s):
        Q = P - s[:, None] * d
        return Q[:, 2] - g.ground(Q[:, 0], Q[:, 1]) - h

    lo = np.zeros(n)
    f_lo = F(lo)
    found = np.zeros(n, bool)
    a = np.full(n, np.nan)
    b = np.full(n, np.nan)
    for j in range(1, k + 1):
        s = s_max * (j / k)
        f = F(s)
        cross = ~found & np.isfinite(f) & np.isfinite(f_lo) & (np.sign(f) != np.sign(f_lo))
        a = np.where(cross, lo, a)
        b = np.where(cross, s, b)
        found |= cross
        lo, f_lo = s, f
        if found.all():
            break
    fa = F(np.nan_to_num(a))
    for _ in range(50):
        m = 0.5 * (a + b)
        fm = F(np.nan_to_num(m))
        left = np.sign(fm) == np.sign(fa)
        a = np.where(left, m, a)
        fa = np.where(left, fm, fa)
        b = np.where(left, b, m)
    return np.where(found, 0.5 * (a + b), np.nan)


def _intervals(x, w):
    q = weighted_quantile(x, w, [0.025, 0.25, 0.5, 0.75, 0.975])
    return {"median": float(q[2]), "50": [float(q[1]), float(q[3])], "95": [float(q[0]), float(q[4])]}


INTERVAL_KEYS = ("range_m", "muzzle_height_m", "u_m", "quadrant_elevation_deg", "azimuth_deg", "time_of_flight_s",
                 "impact_speed_mps", "muzzle_velocity_mps")
ONE_ANSWER = 0.9        # a branch holding at least this much is "the" answer; below, the headline gives the possibilities
HEADLINE_METHOD = ("the posterior median of the horizontal range on the most probable branch; every other headline "
                   "quantity (position, QE, azimuth, time of flight, impact speed, muzzle height) is the posterior "
                   "mean among that branch's solutions within a narrow window of range about that median (Gaussian, "
                   "a tenth of the branch's interquartile range), so that they all describe one point; the range is "
                   "that point's distance from the first impact")


def _circular_mean_deg(x, w):
    a = np.radians(x)
    return float(np.degrees(math.atan2(float(np.sum(w * np.sin(a))), float(np.sum(w * np.cos(a))))) % 360.0)


def _headline_point(sol, w, mb) -> dict:
    """One point of the solution set of a branch: at the branch's median range (see HEADLINE_METHOD)."""
    r = sol["range_m"][mb]
    wb = w[mb]
    q25, r_med, q75 = weighted_quantile(r, wb, [0.25, 0.5, 0.75])
    h = max(0.1 * float(q75 - q25), 1e-3 * max(float(r_med), 1.0), 1e-4)
    k = wb * np.exp(-0.5 * ((r - r_med) / h) ** 2)
    if not k.sum() > 0:
        k = wb
    avg = lambda key: float(np.sum(k * sol[key][mb]) / k.sum())  # noqa: E731
    pos = [avg("e_m"), avg("n_m"), avg("u_m")]
    imp = [avg("impact_e_m"), avg("impact_n_m"), avg("impact_u_m")]
    return {"position_m": pos, "impact_m": imp,
            "range_m": float(math.hypot(pos[0] - imp[0], pos[1] - imp[1])),
            "bearing_from_impact_deg": math.degrees(math.atan2(pos[0] - imp[0], pos[1] - imp[1])) % 360.0,
            "quadrant_elevation_deg": avg("quadrant_elevation_deg"),
            "azimuth_deg": _circular_mean_deg(sol["azimuth_deg"][mb], k),
            "time_of_flight_s": avg("time_of_flight_s"), "impact_speed_mps": avg("impact_speed_mps"),
            "muzzle_height_m": avg("muzzle_height_m"), "median_range_m": float(r_med), "window_m": float(h)}


def _admissible(case):
    """Plan positions (E, N) the region limits allow (for the regions; muzzle height is not a plan limit)."""
    P0 = case.path_items()[0].position
    return lambda E, N: case.constraints.plan_ok(E, N, P0)


def _clip_plan(case):
    """Move plan points onto the region limits: radially into the range annulus about the first impact, then into the
    east/north box (for polygon vertices a contour put up to half a grid cell outside)."""
    cons = case.constraints
    P0 = case.path_items()[0].position[:2]

    def clip(xy):
        d = xy - P0
        r = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)
        rc = np.clip(r, cons.min_range or 0.0, cons.max_range or np.inf)
        out = P0 + d * (rc / r)[:, None]
        for k, lim in enumerate((cons.east, cons.north)):
            if lim is not None:
                out[:, k] = np.clip(out[:, k], lim[0], lim[1])
        return out
    return clip


def _branch_masses(sol, w):
    m = w > 0
    wt = w.sum()
    return {int(b): float(w[m & (sol["branch"] == b)].sum() / wt) for b in np.unique(sol["branch"][m])}


def _prior_sensitivity(case, sol, w, origin) -> list[dict]:
    """The same solutions re-weighted to each alternative prior: the region and range interval under each."""
    out = []
    lp = sol["log_prior"]
    for alt in case.prior.alternatives():
        la = alt.log_density(sol["e_m"], sol["n_m"], sol["range_m"])
        with np.errstate(invalid="ignore"):
            d = np.where(w > 0, la - lp, -np.inf)
        fin = np.isfinite(d)
        if not fin.any():
            out.append({"prior": alt.kind, "status": "no solution has prior mass"})
            continue
        wa = np.where(fin, w * np.exp(d - d[fin].max()), 0.0)
        reg = hpd_regions(sol["e_m"], sol["n_m"], wa, sol["branch"], (0.95,), origin, _admissible(case),
                          _clip_plan(case))[0.95]
        out.append({"prior": alt.kind, "meaning": alt.describe(), "region_95_area_m2": reg["area_m2"],
                    "range_m": _intervals(sol["range_m"], wa), "branch_masses": _branch_masses(sol, wa),
                    "effective_samples": effective_size(wa)})
    return out


def _summarize(case, sol, w):
    m = w > 0
    wt = w.sum()
    xy = np.stack([sol["e_m"], sol["n_m"]], 1)
    origin = [float(np.average(sol[k][m], weights=w[m])) for k in ("impact_e_m", "impact_n_m")]
    ell = {lvl: [] for lvl in LEVELS}
    branches = []
    for b in np.unique(sol["branch"][m]):
        mb = m & (sol["branch"] == b)
        mass = float(w[mb].sum() / wt)
        if mass < 0.005 or mb.sum() < 5:
            continue
        for lvl in LEVELS:
            reg = ellipse_region(xy[mb], w[mb], lvl)
            reg["branch"], reg["mass"] = int(b), mass
            ell[lvl].append(reg)
        pt = _headline_point(sol, w, mb)
        iv = {k: _intervals(sol[k][mb], w[mb]) for k in INTERVAL_KEYS}
        branches.append({"branch": int(b), "mass": mass, "position_m": pt["position_m"], "range_m": iv["range_m"],
                         "headline": pt, "intervals": iv, "effective_samples": effective_size(w[mb])})
    branches.sort(key=lambda x: x["branch"])
    main = max(branches, key=lambda x: x["mass"])
    mb = m & (sol["branch"] == main["branch"])
    pt = main["headline"]
    pos = np.array(pt["position_m"])
    cand = np.nonzero(mb)[0]
    dist = np.linalg.norm(np.stack([sol["e_m"][cand], sol["n_m"][cand], sol["u_m"][cand]], 1) - pos, axis=1)
    best = int(cand[np.argmin(dist)])
    regions = hpd_regions(sol["e_m"], sol["n_m"], w, sol["branch"], LEVELS, origin, _admissible(case),
                          _clip_plan(case))
    kind = ("highest-posterior-density region in plan view (east, north): the smallest area holding this fraction "
            "of the whole posterior (every branch), as polygons in metres, scene frame")
    for lvl in LEVELS:
        regions[lvl]["kind"] = kind
    possible = [b for b in branches if b["mass"] >= 0.05]
    if main["mass"] >= ONE_ANSWER or len(possible) < 2:
        headline = {"kind": "one answer", "branch": main["branch"], "probability": main["mass"],
                    "method": HEADLINE_METHOD}
    else:
        headline = {"kind": f"{len(possible)} possibilities", "method": HEADLINE_METHOD,
                    "note": f"no branch holds {ONE_ANSWER:.0%} of the posterior: the shooter was at one of these "
                            "places (near or far solution of the same evidence); the headline numbers describe the "
                            "more probable one",
                    "possibilities": [{"branch": b["branch"], "probability": b["mass"], **{
                        k: b["headline"][k] for k in ("position_m", "range_m", "quadrant_elevation_deg", "azimuth_deg",
                                                      "time_of_flight_s", "impact_speed_mps")}}
                                      for b in sorted(possible, key=lambda x: -x["mass"])]}
    shooter = {
        "position_m": pt["position_m"],
        "bearing_from_impact_deg": pt["bearing_from_impact_deg"],
        "position_frame": "ENU (east, north, up), metres, scene origin",
        "headline": headline,
        "range_m": pt["range_m"],
        "quadrant_elevation_deg": pt["quadrant_elevation_deg"],
        "azimuth_deg": pt["azimuth_deg"],
        "time_of_flight_s": pt["time_of_flight_s"],
        "impact_speed_mps": pt["impact_speed_mps"],
        "muzzle_height_m": pt["muzzle_height_m"],
        "region": regions[0.95],
        "region_50": regions[0.5],
        "region_kernel": regions["kernel"],
        "ellipses": {"meaning": "summary only: per branch, the plan-view ellipse (weighted mean and covariance) "
                                "holding this fraction of that branch's solutions; semi_major_m and semi_minor_m are "
                                "semi-axes",
                     "95": {"level": 0.95, "parts": ell[0.95]}, "50": {"level": 0.5, "parts": ell[0.5]}},
        "intervals": {k: _intervals(sol[k][m], w[m]) for k in INTERVAL_KEYS},
        "intervals_meaning": "equal-tailed intervals over the whole posterior (every branch); per branch in "
                             "branches[k].intervals",
        "branches": branches,
        "main_branch": main["branch"],
        "prior": case.prior.to_json(),
        "prior_sensitivity": _prior_sensitivity(case, sol, w, origin),
    }
    return shooter, best


def _summarize_straight(st, shooter, n_drawn=None, nested=False):
    w = st["weight"]
    n_drawn = n_drawn or w.size
    m = w > 0
    frac = float(m.sum() / max(n_drawn, 1))
    out = {"meaning": "the shooter under the assumption that the bullet flew in a straight line (trajectory rod / "
                      "laser) from the same evidence samples, meeting the same muzzle height band"
                      + ("" if nested else " and region limits"),
           "accepted_fraction": frac}
    if not nested and "unconstrained" in st:
        out["without_region_limits"] = _summarize_straight(st["unconstrained"], shooter, n_drawn, nested=True)
        out["without_region_limits"]["meaning"] = "the straight line meeting the muzzle height band, region limits ignored"
    if not m.any():
        out.update({"status": "no solution", "note": "the straight line from the impact never meets the muzzle height "
                                                     "band" + ("" if nested else " inside the region limits")})
        return out
    ess = effective_size(w)
    pos = [float(np.average(st[k][m], weights=w[m])) for k in ("e_m", "n_m", "u_m")]
    xy = np.stack([st["e_m"], st["n_m"]], 1)[m]
    status = "ok"
    if frac < 0.01 or ess < MIN_EFFECTIVE_HARD:
        status = "implausible"
        out["note"] = (f"only {100 * frac:.2f} % of the evidence samples let a straight line meet the constraints: it "
                       "needs the measurements to be wrong by far more than their stated uncertainty")
    out.update({"status": status, "position_m": pos, "region": ellipse_region(xy, w[m], 0.95) if m.sum() >= 3 else None,
                "range_m": _intervals(st["range_m"], w)["median"], "effective_samples": ess,
                "intervals": {"range_m": _intervals(st["range_m"], w), "elevation_deg": _intervals(st["elevation_deg"], w)}})
    if shooter is not None:
        dp = np.array(pos) - np.array(shooter["position_m"])
        out["offset_from_curved_m"] = float(np.linalg.norm(dp))
        out["horizontal_offset_from_curved_m"] = float(np.hypot(dp[0], dp[1]))
        out["range_difference_m"] = out["range_m"] - shooter["range_m"]
        if out["region"] is not None:
            out["curved_estimate_inside_straight_region"] = in_ellipse(out["region"], shooter["position_m"])
    return out


def assumptions(case: Case) -> list[str]:
    a = ["point-mass (3-DOF) flight between the shooter and the first impact: drag along the air-relative velocity "
         f"({case.projectile.drag.label}), gravity"
         + (", Coriolis" if case.latitude is not None else "") + (", wind as stated" if not case.wind.calm else
                                                                  ", no wind"),
         f"atmosphere: {case.atmosphere.describe() if hasattr(case.atmosphere, 'describe') else case.atmosphere}; "
         "its altitude is that of the scene origin (u = 0)",
         "where the shooter stood has the stated prior (" + case.prior.describe() + "); the muzzle height above the "
         "ground is equally likely anywhere in the stated band; near and far solutions get the mass the posterior "
         "gives them",
         "measurement errors are independent and normal with the stated standard uncertainties",
         ("the shooter stood on the ground of [constraints] ("
          + case.constraints.describe_ground() + "); the muzzle height band is above that ground at the muzzle's "
          "east and north; "
          + ("paths through the stated obstacles" + (" and under the terrain grid" if case.constraints.terrain
                                                     is not None else "") + " are excluded (line of sight)"
             if case.obstacles or case.constraints.terrain is not None else
             "no obstacles between shooter and impact are stated (none are checked)")),
         "the muzzle velocity is normal with the stated mean and uncertainty; the bullet is the one named"]
    bl = getattr(case, "bullets", None) or []
    if len(bl) > 1:
        a[-1] = ("the muzzle velocity is normal with the stated mean and uncertainty, the same for every bullet; the "
                 "bullet is one of " + ", ".join(f"{b[0]} (prior {b[2]:.2f})" for b in bl) + ", drawn per sample "
                 "with those prior weights; no other bullet is considered")
        a[0] = a[0].replace(f"({case.projectile.drag.label})", "(" + "; ".join(b[1].drag.label for b in bl) + ")")
    for _, pr, _w in (bl or [(None, case.projectile, None)]):
        sig = bc_sigma_of(pr)
        a.append(f"the drag of {pr.id or pr.name} is scaled per sample by a factor normal about 1 with standard deviation "
                 f"{100 * sig:.1f} % (bc_sigma, the BC's relative uncertainty; drag scales as 1/BC)" if sig > 0 else
                 f"the BC of {pr.id or pr.name} is taken as exact (no bc_sigma stated)")
    items = case.path_items()
    if len(items) > 1:
        a.append("the items of one path are listed in the order the bullet struck them and lie on straight lines "
                 "between its perforations (the curvature of the path between them is neglected); the shooter is "
                 "found from the first item")
    bclass = targets.bullet_class(case.projectile, case.muzzle_velocity)
    for k, e in enumerate(items):
        if e.role == "perforation":
            pr = materials.material_prior(e.material, bclass)
            a.append(f"{e.id} is a perforation of {pr.label}: the directions before and after it differ by a circular "
                     f"normal deflection of {math.degrees(pr.deflection_sigma):.1f} deg per axis ("
                     + ("published: " + ", ".join(pr.sources) if pr.published else
                        "a stated, deliberately wide default: no published value found") + ")"
                     + ("; the direction arriving at it is drawn from that" if k == 0 else ""))
        elif e.role == "ricochet":
            pr = materials.ricochet_prior(e.ricochet_surface, bclass)
            a.append(f"{e.id} is a ricochet off {pr.label} ({bclass}): incidence = departure angle / r, r uniform in "
                     f"[{pr.ratio_low:g}, {pr.ratio_high:g}] ({'published' if pr.published['departure'] else 'default'}"
                     f"), below a critical angle uniform in [{math.degrees(pr.critical_low):.0f}, "
                     f"{math.degrees(pr.critical_high):.0f}] deg ({'published' if pr.published['critical'] else 'default'}"
                     f"); the direction within the surface turns by a normal of {math.degrees(targets.RICOCHET_LATERAL_SIGMA):.0f} "
                     "deg (a stated default)" + (f"; sources: {', '.join(pr.sources)}"
                                                                    if pr.sources else ""))
    for row in direction_methods.evidence_uncertainty_table(case):
        if row.get("method") and row.get("source") != "stated" and row.get("angle_sigma_deg") is not None:
            a.append(f"{row['id']}: the direction's uncertainty is the {row['method']} method's default "
                     f"({row['angle_sigma_deg']:.2f} deg; {row.get('citation_key') or 'no published value'})")
    return a


# ----------------------------------------------------------------------------------------------------------------
# refinement of the final candidates with a higher-fidelity flight model (MPM or 6-DOF)
# ----------------------------------------------------------------------------------------------------------------
REFINE_MODELS = ("mpm", "6dof")
DEFAULT_REFINE_CANDIDATES = 128
DEFAULT_REFINE_ITERATIONS = 3


def _bullet_field(case: Case, k: int = 0) -> str:
    bl = getattr(case, "bullets", None) or []
    if len(bl) > 1:
        return f"bullet[{k}]"
    return "bullet" if case.bullet_id else "projectile"


def refinement_inputs(case: Case, model: str) -> list:
    """(projectile, aero set, twist) per possible bullet for ``model``; InputError naming the field when the
    projectile lacks what the model needs (a twist for the spin, 6-DOF coefficients for the yaw of repose)."""
    if model not in REFINE_MODELS:
        raise InputError("command line", "--model", "one of point-mass, " + ", ".join(REFINE_MODELS), model)
    out = []
    projs = [b[1] for b in getattr(case, "bullets", None) or []] or [case.projectile]
    for k, proj in enumerate(projs):
        f = _bullet_field(case, k)
        name = getattr(proj, "id", None) or getattr(proj, "name", "the projectile")
        if not getattr(proj, "twist", None):
            raise InputError(case.source, f"{f}.twist",
                             f"a projectile with a rifling twist (the {model} model needs the spin): give "
                             "[projectile] twist = '10 in' (length per turn) or choose a bullet whose entry has one",
                             f"{name}: no twist")
        try:
            a = aero_for_projectile(proj)
        except InputError:
            raise InputError(case.source, f"{f}.aero",
                             f"a projectile with 6-DOF aerodynamic coefficients (an [aero] table, docs/six_dof.md: "
                             f"the {model} model needs CM_alpha, CL_alpha, ... for the yaw of repose)",
                             f"{name}: no aero set") from None
        if model == "6dof" and abs(a.diameter - proj.diameter) > 0.02 * proj.diameter:
            raise InputError(case.source, f"{f}.diameter",
                             f"the aero set's reference diameter {a.diameter * 1e3:.2f} mm (within 2 %)",
                             f"{proj.diameter * 1e3:.2f} mm")
        out.append((proj, a, proj.twist))
    return out


def _shoot(kind, proj, aero_set, twist, atm, latitude, S, mv, qe, az, P, d, wind, dt, max_time):
    """Fire candidates forward from muzzles S (n, 3) ENU with (qe, az) and stop on the plane through the impact
    P normal to the direction d. ``kind``: "pm" (point mass), "mpm", "6dof". Returns (pos, vel, t) ENU."""
    n = S.shape[0]
    fwd, right = _frames(az)
    a_x = np.einsum("ij,ij->i", fwd, d)
    a_y = d[:, 2]
    a_z = np.einsum("ij,ij->i", right, d)
    c0 = np.einsum("ij,ij->i", S - P, d)       # < 0: the muzzle is behind the plane

    def g(t, y, idx):
        return -(c0[idx] + a_x[idx] * y[:, 0] + a_y[idx] * y[:, 1] + a_z[idx] * y[:, 2])

    woff = None
    if wind is not None:
        woff = _wind_in_shot_frame(wind, az)
    atm_m = _Shifted(atm, float(np.median(S[:, 2])))
    az_ref = float(np.median(az))
    spin = 2.0 * math.pi * mv / twist if twist else np.zeros(n)
    if kind == "pm":
        model = PointMass(proj, atm_m, None, latitude=latitude, azimuth=az_ref, wind_offset=woff)
        y0 = np.zeros((n, 6))
    elif kind == "mpm":
        model = ModifiedPointMass(aero_set, proj.mass, atm_m, None, latitude=latitude, azimuth=az_ref,
                                  drag_curve=proj.drag, wind_offset=woff)
        y0 = np.zeros((n, 7))
        y0[:, 6] = spin
    else:
        env = six_dof.Environment.from_shot_parts(atm_m, None, latitude=latitude, azimuth=az_ref)
        model = SixDof(aero_set, proj.mass, env, wind_offset=woff)
        y0 = six_dof.initial_state(mv, qe, spin)
    y0[:, 3] = mv * np.cos(qe)
    y0[:, 4] = mv * np.sin(qe)
    sol = integrate(model, 0.0, y0, max_time, method="rk4", dt=dt,
                    events=[Event("plane", g, terminal=True, direction=-1)])
    hit = sol.events["plane"]
    pos, vel = _to_enu(S, az, hit.y)
    return pos, vel, hit.t


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def _pick_candidates(w, n, rng):
    """Systematic resampling of n draws by weight: (distinct rows, draw counts)."""
    c = np.cumsum(w)
    c /= c[-1]
    u = (rng.random() + np.arange(n)) / n
    idx = np.minimum(np.searchsorted(c, u), w.size - 1)
    rows, counts = np.unique(idx, return_counts=True)
    return rows, counts.astype(float)


def refine(res: SolveResult, model: str = "mpm", *, candidates: int | None = None, iterations: int | None = None,
           seed: int | None = None, dt: float | None = None, progress=None) -> dict:
    """Re-fly a weighted subset of the main branch's solutions with ``model`` ("mpm" or "6dof").

    For each candidate the muzzle of the point-mass solution is kept and the launch angles are corrected by a batched
    Newton/secant iteration (QE and azimuth, ``iterations`` corrections) until the path passes through the first impact
    point. The correction is differential: the target is where a point-mass path fired forward from the same muzzle
    with the same integrator strikes the plane through the impact normal to the direction there, so the integrators'
    own errors cancel and only the model difference remains. The refined path then arrives with a slightly
    different azimuth than the point-mass one (spin drift bends the path): since in calm air a path rotated about the
    vertical through the impact is again a solution, the muzzle and the azimuth of fire are rotated about that
    vertical by minus that difference, so the refined path arrives along the sampled direction. The change per
    candidate is applied to the point-mass estimate. Stores and returns ``res.summary["refinement"]``.
    """
    if res.status != "ok":
        raise ValueError("no solution to refine (the solve is a contradiction)")
    case = res.case
    specs = refinement_inputs(case, model)
    n_draw = int(candidates or DEFAULT_REFINE_CANDIDATES)
    iters = int(DEFAULT_REFINE_ITERATIONS if iterations is None else iterations)
    sol = res.solutions
    sh = res.summary["shooter"]
    w = sol["weight"] * (sol["branch"] == sh["main_branch"])
    rng = np.random.default_rng(res.summary["samples"]["seed"] + 7919 if seed is None else seed)
    rows, cw = _pick_candidates(w, n_draw, rng)
    k = rows.size
    S = np.stack([sol["e_m"][rows], sol["n_m"][rows], sol["u_m"][rows]], 1)
    P = np.stack([sol["impact_e_m"][rows], sol["impact_n_m"][rows], sol["impact_u_m"][rows]], 1)
    d = direction_from_angles(np.radians(sol["impact_azimuth_deg"][rows]), np.radians(sol["impact_path_angle_deg"][rows]))
    mv = sol["muzzle_velocity_mps"][rows]
    qe0 = np.radians(sol["quadrant_elevation_deg"][rows])
    az0 = np.radians(sol["azimuth_deg"][rows])
    wind = (np.stack([sol["wind_e_mps"][rows], sol["wind_n_mps"][rows], sol["wind_u_mps"][rows]], 1)
            if "wind_e_mps" in sol else None)
    bidx = sol["bullet"][rows] if "bullet" in sol else np.zeros(k, int)
    tof0 = sol["time_of_flight_s"][rows]
    max_time = float(1.5 * tof0.max() + 0.5)
    e1, e2 = tangent_basis(d)
    D = np.linalg.norm(P - S, axis=1)
    Dh = np.maximum(np.hypot(P[:, 0] - S[:, 0], P[:, 1] - S[:, 1]), 1e-3)
    out = {k_: np.full(k, np.nan) for k_ in ("qe", "az", "t", "v", "miss", "miss0_h", "miss0_v", "arr_az", "arr_pa",
                                             "t_pm", "v_pm")}
    out_pos = np.full((k, 3), np.nan)
    dts = []
    for b in np.unique(bidx):
        m = np.nonzero(bidx == b)[0]
        proj, aset, twist = specs[int(b)]
        if dt is not None:
            dtb = float(dt)
        else:
            dtb = float(min(res.numerics.get("dt_s") or 0.002, max(float(np.median(tof0[m])) / 200.0, 1e-5)))
            if model == "6dof":
                dtb = min(dtb, auto_dt(aset, proj.mass, float(mv[m].max()), 2 * math.pi * float(mv[m].max()) / twist))
        dts.append(dtb)
        args = (proj, aset, twist, case.atmosphere, case.latitude)
        Sm, Pm, dm, mvm = S[m], P[m], d[m], mv[m]
        wm = wind[m] if wind is not None else None
        # the point-mass reference, same integrator and step
        pos_pm, vel_pm, t_pm = _shoot("pm", *args, Sm, mvm, qe0[m], az0[m], Pm, dm, wm, dtb, max_time)
        target = pos_pm
        qe, az = qe0[m].copy(), az0[m].copy()
        sv, sh_ = D[m].copy(), Dh[m].copy()          # d miss / d angle (vertical, horizontal)
        prev = None
        for it in range(iters + 1):
            if progress is not None:
                progress(f"refining with {model}", (it + 1) / (iters + 1))
            pos, vel, t = _shoot(model, *args, Sm, mvm, qe, az, Pm, dm, wm, dtb, max_time)
            miss = pos - target
            mh = np.einsum("ij,ij->i", miss, e1[m])
            mvv = np.einsum("ij,ij->i", miss, e2[m])
            if it == 0:
                out["miss0_h"][m], out["miss0_v"][m] = mh, mvv
            if it == iters:
                break
            if prev is not None:
                pq, pa_, pmh, pmv = prev
                dq, da = qe - pq, az - pa_
                with np.errstate(divide="ignore", invalid="ignore"):
                    s_v = (mvv - pmv) / dq
                    s_h = (mh - pmh) / da
                ok_v = (np.abs(dq) > 1e-12) & (s_v > 0.5 * D[m]) & (s_v < 2 * D[m])
                ok_h = (np.abs(da) > 1e-12) & (s_h > 0.5 * Dh[m]) & (s_h < 2 * Dh[m])
                sv = np.where(ok_v, s_v, sv)
                sh_ = np.where(ok_h, s_h, sh_)
            prev = (qe.copy(), az.copy(), mh, mvv)
            qe = qe - np.nan_to_num(mvv) / sv
            az = az - np.nan_to_num(mh) / sh_
        out["qe"][m], out["az"][m], out["t"][m] = qe, az, t
        out["v"][m] = np.linalg.norm(vel, axis=1)
        out["miss"][m] = np.linalg.norm(miss, axis=1)
        a_hi, p_hi = angles_from_direction(vel / np.linalg.norm(vel, axis=1, keepdims=True))
        a_pm, p_pm = angles_from_direction(vel_pm / np.linalg.norm(vel_pm, axis=1, keepdims=True))
        out["arr_az"][m] = _wrap(a_hi - a_pm)
        out["arr_pa"][m] = p_hi - p_pm
        out["t_pm"][m], out["v_pm"][m] = t_pm, np.linalg.norm(vel_pm, axis=1)
    # rotate about the vertical through the impact by minus the arrival-azimuth change
    phi = -np.nan_to_num(out["arr_az"])
    r = S - P
    out_pos[:, 0] = P[:, 0] + r[:, 0] * np.cos(phi) + r[:, 1] * np.sin(phi)
    out_pos[:, 1] = P[:, 1] - r[:, 0] * np.sin(phi) + r[:, 1] * np.cos(phi)
    out_pos[:, 2] = S[:, 2]
    az_fire = out["az"] + phi
    tol = max(0.002, float(res.numerics.get("step_tolerance_m") or 0.0) * 4)
    good = np.isfinite(out["miss"]) & (out["miss"] <= max(tol, 0.01))
    if not good.any():
        summary = {"model": model, "status": "failed", "candidates": int(k),
                   "note": "no candidate's refined path could be made to pass through the impact point"}
        res.summary["refinement"] = summary
        return summary
    wg = cw[good]
    dpos = out_pos[good] - S[good]
    daz = np.degrees(_wrap(az_fire[good] - az0[good]))
    dqe = np.degrees(out["qe"][good] - qe0[good])
    dtof = out["t"][good] - out["t_pm"][good]
    dv = out["v"][good] - out["v_pm"][good]

    def stats(x, spec=None):
        q = weighted_quantile(x, wg, [0.025, 0.5, 0.975])
        return {"median": float(q[1]), "95": [float(q[0]), float(q[2])]}

    mean_dpos = np.average(dpos, axis=0, weights=wg)
    pos_ref = (np.array(sh["position_m"]) + mean_dpos).tolist()
    region = {"level": 0.95, "area_m2": sh["region"]["area_m2"],
              "parts": [{**p, "polygon_m": (np.asarray(p["polygon_m"]) + mean_dpos[:2]).round(3).tolist(),
                         **({"holes_m": [(np.asarray(h) + mean_dpos[:2]).round(3).tolist() for h in p["holes_m"]]}
                            if "holes_m" in p else {})} for p in sh["region"]["parts"]],
              "note": "the point-mass 95 % region moved by the mean change of the refined candidates"}
    med = lambda key: float(weighted_quantile(key, wg, 0.5))  # noqa: E731
    shooter = {"position_m": pos_ref,
               "range_m": sh["range_m"] + med(np.hypot(out_pos[good, 0] - P[good, 0], out_pos[good, 1] - P[good, 1])
                                              - np.hypot(S[good, 0] - P[good, 0], S[good, 1] - P[good, 1])),
               "quadrant_elevation_deg": sh["quadrant_elevation_deg"] + med(dqe),
               "azimuth_deg": (sh["azimuth_deg"] + med(daz)) % 360.0,
               "time_of_flight_s": sh["time_of_flight_s"] + med(dtof),
               "impact_speed_mps": sh["impact_speed_mps"] + med(dv),
               "region": region}
    summary = {
        "model": model, "status": "ok",
        "meaning": (f"{model} refinement of {int(k)} distinct point-mass candidates ({n_draw} weighted draws, main "
                    "branch): launch angles corrected so that each path passes through the first impact point, "
                    "then the path rotated about the vertical through the impact so that it arrives along the "
                    "sampled direction; the changes are applied to the point-mass estimate"),
        "candidates": int(k), "draws": n_draw, "iterations": iters, "branch": int(sh["main_branch"]),
        "dt_s": float(min(dts)), "converged": int(good.sum()),
        "final_miss_m": {"median": float(np.median(out["miss"][good])), "max": float(np.max(out["miss"][good]))},
        "shooter": shooter,
        "change_from_point_mass": {
            "position_m": mean_dpos.tolist(), "horizontal_m": float(np.hypot(mean_dpos[0], mean_dpos[1])),
            "azimuth_deg": stats(daz), "quadrant_elevation_deg": stats(dqe), "time_of_flight_s": stats(dtof),
            "impact_speed_mps": stats(dv)},
        "point_mass_angles_miss_m": {"lateral": stats(out["miss0_h"][good]), "vertical": stats(out["miss0_v"][good]),
                                     "meaning": "where the refined model's path from the point-mass muzzle and launch "
                                                "angles strikes, relative to the point-mass path (lateral positive "
                                                "to the right of the path: spin drift)"},
        "launch_angles_from_point_mass_muzzle": {
            "quadrant_elevation_deg": float(np.degrees(weighted_quantile(out["qe"][good], wg, 0.5))),
            "azimuth_deg": float(np.degrees(weighted_quantile(out["az"][good], wg, 0.5)) % 360.0)},
        "arrival_direction_change_deg": {"azimuth": stats(np.degrees(out["arr_az"][good])),
                                         "path_angle": stats(np.degrees(out["arr_pa"][good]))},
    }
    res.summary["refinement"] = summary
    res.refined = {"rows": rows[good], "draws": wg, "position": out_pos[good], "azimuth_deg": np.degrees(az_fire[good]),
                   "quadrant_elevation_deg": np.degrees(out["qe"][good]), "time_of_flight_s": out["t"][good],
                   "bullet": bidx[good]}
    return summary
