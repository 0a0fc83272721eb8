"""Run one shot (or a batch) through a solver: the library call behind `reconstruct simulate`."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from reconstruct.flight.integrate import Event, integrate
from reconstruct.inputs.shot import Shot
from reconstruct.flight.solvers.flat_fire import FlatFire, FlatFireAnalytic
from reconstruct.flight.solvers.point_mass import PointMass, PointMass2D
from reconstruct.physics.environment import Environment
from reconstruct.flight.shot_path import (account_for_requests, end_depth, ground_stated, muzzle_state, mach_plain,
                                          output_times, requested_extent, standard_events, to_trajectory)
from reconstruct.flight.trajectory import Trajectory, summarize
from reconstruct.flight.solvers import point_mass_fast as fast
from reconstruct.physics.wind import ConstantWind
from reconstruct.flight.solvers.mpm import simulate_mpm
from reconstruct.flight.solvers.six_dof import simulate_6dof
from reconstruct.flight.solvers.six_dof import simulate_rocket


def build_model(shot: Shot, **kw):
    s = shot.model.solver
    if s == "point-mass":
        return PointMass.in_environment(shot.projectile, Environment.of_shot(shot), **kw)
    if s == "flat-fire":
        return FlatFire(shot.projectile, shot.atmosphere, shot.wind, shot.model.gravity)
    if s == "point-mass-2d":
        return PointMass2D(shot.projectile, shot.atmosphere, shot.model.gravity)
    raise ValueError(f"solver {s!r} has no derivative function")


def simulate(shot: Shot) -> Trajectory:
    """One trajectory with output points as the shot's [model] asks."""
    solver = shot.model.solver
    if solver == "mpm":
        return account_for_requests(shot, simulate_mpm(shot))
    if solver == "6dof":
        # the 6-DOF engine ends at its own ground plane: put it where end_depth says
        deep = replace(shot, launch=replace(shot.launch, muzzle_height=end_depth(shot)))
        return account_for_requests(shot, simulate_6dof(deep))
    if solver == "rocket-6dof":
        tr = simulate_rocket(shot)
        if shot.model.ranges or shot.model.step_range or shot.model.step_time or shot.model.max_range is not None:
            tr.notes.append("the rocket 6-DOF gives its integration steps to the ground: [model] ranges, step and "
                            "max_range are not applied")
        return account_for_requests(shot, tr)
    if solver == "flat-fire-analytic":
        return _simulate_flat_fire_analytic(shot)
    if solver == "point-mass-2d":
        return _simulate_2d(shot)
    if _compiled_eligible(shot):
        return _simulate_compiled(shot)
    model = build_model(shot)
    y0 = muzzle_state(shot.launch.muzzle_velocity, shot.launch.quadrant_elevation)
    events = standard_events(shot)
    m = shot.model
    method = "dopri5" if m.method == "auto" else m.method
    sol = integrate(model, 0.0, y0, m.max_time, method=method, dt=m.dt, rtol=m.rtol, atol=m.atol,
                    max_step=m.max_step, events=events, record=True)
    return to_trajectory(shot, model, sol)  # accounts for the requested ranges


# ---- the compiled fast path: same RK4, same tables, no Python per step ------------------------------------------

def _compiled_eligible(shot: Shot) -> bool:
    m = shot.model
    return (m.solver == "point-mass" and m.method in ("auto", "rk4") and fast.available()
            and isinstance(shot.wind, ConstantWind) and shot.launch.latitude is None
            and shot.projectile.drag.cd_alpha2 == 0.0)


def _hermite_eval(T, Y, F, seg, theta):
    """States at theta in [0, 1] of the recorded RK4 segments ``seg`` (cubic Hermite, as the integrator)."""
    h = (T[seg + 1] - T[seg])[:, None]
    th = theta[:, None]
    return ((2 * th**3 - 3 * th**2 + 1) * Y[seg] + (th**3 - 2 * th**2 + th) * h * F[seg]
            + (-2 * th**3 + 3 * th**2) * Y[seg + 1] + (th**3 - th**2) * h * F[seg + 1])


def _hermite_root(T, Y, F, seg, comp, target):
    """theta where component ``comp`` of the Hermite segment equals ``target`` (vectorised Newton)."""
    h = T[seg + 1] - T[seg]
    y0, y1 = Y[seg, comp], Y[seg + 1, comp]
    f0, f1 = F[seg, comp] * h, F[seg + 1, comp] * h
    # the cubic a th^3 + b th^2 + c th + d in power form: fewer operations per Newton step
    a3 = 2 * y0 + f0 - 2 * y1 + f1
    b2 = -3 * y0 - 2 * f0 + 3 * y1 - f1
    c1 = f0
    d0 = y0 - target
    th = np.clip(np.where(y1 != y0, (target - y0) / np.where(y1 != y0, y1 - y0, 1.0), 0.5), 0.0, 1.0)
    for _ in range(12):
        step = (((a3 * th + b2) * th + c1) * th + d0) / np.where((der := (3 * a3 * th + 2 * b2) * th + c1) != 0, der, 1e-300)
        th = np.clip(th - step, 0.0, 1.0)
        if np.all(np.abs(step) < 1e-14):
            break
    return th


def _first_crossing(g_prev, g_next, falling=True):
    idx = np.nonzero((g_prev > 0) & (g_next <= 0) if falling else (g_prev < 0) & (g_next >= 0))[0]
    return int(idx[0]) if idx.size else None


def _simulate_compiled(shot: Shot) -> Trajectory:
    m = shot.model
    w = shot.wind
    extent = requested_extent(shot)
    max_range = np.inf if extent is None else extent
    y0 = muzzle_state(shot.launch.muzzle_velocity, shot.launch.quadrant_elevation)[0]
    h = end_depth(shot)
    T, Y = fast.path(shot.projectile, shot.atmosphere, y0, dt=m.dt, t_max=m.max_time, x_max=max_range,
                     y_floor=-h, wind=(w.tail, w.vertical, w.cross), gravity=m.gravity)
    model = PointMass.in_environment(shot.projectile, Environment.of_shot(shot))   # no latitude: see _compiled_eligible
    n = T.size
    zeros = np.zeros(n, dtype=int)
    F = model(T, Y, zeros)
    if np.any(np.diff(Y[:, 0]) <= 0):  # the path turned back (a headwind stronger than the bullet): no shortcut
        return simulate(replace_model(shot, method="dopri5"))

    def event(comp, target, falling=True):
        g = Y[:, comp] - target
        i = _first_crossing(g[:-1], g[1:], falling)
        if i is None:
            return None
        th = _hermite_root(T, Y, F, np.array([i]), comp, np.array([target]))
        return float(T[i] + th[0] * (T[i + 1] - T[i])), _hermite_eval(T, Y, F, np.array([i]), th)[0]

    level, apex = event(1, 0.0), event(4, 0.0)
    ground = event(1, -h)
    far = event(0, max_range, falling=False) if np.isfinite(max_range) else None
    ends = [e for e in (ground, far) if e is not None]
    status_note = None
    if ends:
        t_end, y_end = min(ends, key=lambda e: e[0])
    else:
        t_end, y_end = float(T[-1]), Y[-1]
        status_note = f"stopped at max_time {m.max_time:g} s"
    if level is not None and level[0] > t_end + 1e-12:
        level = None
    if apex is not None and apex[0] > t_end + 1e-12:
        apex = None

    # output points, as output_times does for the integrator's dense output
    keep = T < t_end
    if m.ranges or m.step_range:
        xs = np.array([r for r in m.ranges if r <= y_end[0] + 1e-9]) if m.ranges else np.arange(0.0, y_end[0] + 1e-9, m.step_range)
        seg = np.clip(np.searchsorted(Y[:, 0], xs, side="right") - 1, 0, n - 2)
        th = _hermite_root(T, Y, F, seg, 0, xs)
        times = T[seg] + th * (T[seg + 1] - T[seg])
        states = _hermite_eval(T, Y, F, seg, th)
        if m.step_range and (times.size == 0 or times[-1] < t_end - 1e-12):
            times, states = np.append(times, t_end), np.vstack([states, y_end])
    elif m.step_time:
        times = np.append(np.arange(0.0, t_end, m.step_time), t_end)
        seg = np.clip(np.searchsorted(T, times, side="right") - 1, 0, n - 2)
        th = np.clip((times - T[seg]) / (T[seg + 1] - T[seg]), 0.0, 1.0)
        states = _hermite_eval(T, Y, F, seg, th)
    else:
        times, states = np.append(T[keep], t_end), np.vstack([Y[keep], y_end])
    mach = model.mach(states, np.zeros(times.size, dtype=int))
    summary = summarize(level, apex, t_end, y_end)
    tr = Trajectory(times, states[:, 0:3], states[:, 3:6], mach, summary, "point-mass")
    if status_note:
        tr.notes.append(status_note)
    return account_for_requests(shot, tr)


def replace_model(shot: Shot, **kw) -> Shot:
    return replace(shot, model=replace(shot.model, **kw))


def _simulate_2d(shot: Shot) -> Trajectory:
    model = PointMass2D(shot.projectile, shot.atmosphere, shot.model.gravity)
    y0 = np.array([[0.0, 0.0, shot.launch.muzzle_velocity, shot.launch.quadrant_elevation]])
    h = end_depth(shot)
    events = [Event("level", lambda t, y, i: y[:, 1], direction=-1),
              Event("apex", lambda t, y, i: y[:, 3], direction=-1),
              Event("ground", lambda t, y, i: y[:, 1] + h, terminal=True, direction=-1)]
    extent = requested_extent(shot)
    if extent is not None:
        events.append(Event("max_range", lambda t, y, i: y[:, 0] - extent, terminal=True, direction=1))
    m = shot.model
    sol = integrate(model, 0.0, y0, m.max_time, method=m.method, dt=m.dt, rtol=m.rtol, atol=m.atol,
                    max_step=m.max_step, events=events, record=True)

    def to6(s):
        out = np.zeros((s.shape[0], 6))
        out[:, 0], out[:, 1] = s[:, 0], s[:, 1]
        out[:, 3], out[:, 4] = s[:, 2] * np.cos(s[:, 3]), s[:, 2] * np.sin(s[:, 3])
        return out

    # output where the [model] asks, as for the other solvers (the state's downrange speed is V cos theta)
    times = output_times(shot, sol, vx=lambda st: st[:, 2] * np.cos(st[:, 3]))
    st = to6(sol.sample(0, times))
    lv, ap = sol.events["level"], sol.events["apex"]
    level = (lv.t[0], to6(lv.y[:1])[0]) if lv.found[0] else None
    apex = (ap.t[0], to6(ap.y[:1])[0]) if ap.found[0] else None
    summary = summarize(level, apex, sol.t[0], to6(sol.y[:1])[0])
    notes = []
    if sol.status[0] == -1:
        notes.append("stopped at the step limit before the end of the path")
    if sol.status[0] == 0:
        notes.append(f"stopped at max_time {m.max_time:g} s")
    tr = Trajectory(times, st[:, 0:3], st[:, 3:6], mach_plain(shot, st), summary, "point-mass-2d", notes=notes)
    return account_for_requests(shot, tr)


def _simulate_flat_fire_analytic(shot: Shot) -> Trajectory:
    """Seed 002's closed form: needs a constant Cd and a constant density."""
    atm = shot.atmosphere
    rho, a = atm.density_and_sound_speed(np.array([atm.altitude_m]))
    cd_curve = shot.projectile.drag.grid_cd
    if np.ptp(cd_curve) > 1e-12:
        raise ValueError("the analytic flat-fire solution needs a constant Cd ([projectile] cd = ...)")
    ff = FlatFireAnalytic.for_shot(shot.projectile, float(rho[0]), float(cd_curve[0]), shot.launch.muzzle_velocity,
                                   shot.launch.quadrant_elevation, shot.model.gravity, shot.wind.velocity(np.zeros((1, 3)))[0, 2])
    qe = shot.launch.quadrant_elevation
    L = ff.level_range() if qe > 0 else None
    extent = requested_extent(shot)
    x_end = extent if extent is not None else (L if L is not None else 1000.0)
    if ground_stated(shot):  # the closed form goes on below any ground: stop where it meets the stated one
        h = shot.launch.muzzle_height
        below = lambda x: not float(ff.at(x)[1]) + h > 0  # an overflow beyond reach counts as below
        lo = L or 0.0
        hi = max(2.0 * lo, 100.0)
        while not below(hi) and hi < 1e9:
            lo, hi = hi, 2.0 * hi
        if below(hi):
            from scipy.optimize import brentq  # deferred: heavy (scipy)
            x_end = min(x_end, brentq(lambda x: float(ff.at(x)[1]) + h, lo, hi, xtol=1e-9))
    m = shot.model
    if m.ranges:
        X = np.array([r for r in m.ranges if r <= x_end + 1e-9])
    else:
        X = np.arange(0.0, x_end + 1e-9, m.step_range or max(x_end / 200, 1e-3))
        X = np.unique(np.append(X, x_end))

    def states(x):
        t, y, z, vx, tanphi = ff.at(np.atleast_1d(np.asarray(x, float)))
        return t, np.stack([x * np.ones_like(t), y, z], 1), np.stack([vx, vx * tanphi, np.zeros_like(vx)], 1)

    t, pos, vel = states(X)
    te, pe, ve = states(x_end)
    end = np.concatenate([pe[0], ve[0]])
    level = None
    if L is not None and L <= x_end + 1e-9:
        tl, pl, vl = states(L)
        level = (float(tl[0]), np.concatenate([pl[0], vl[0]]))
    summary = summarize(level, None, float(te[0]), end)
    if qe > 0:  # apex where tan(phi) = 0
        from scipy.optimize import brentq  # deferred: heavy (scipy)
        xa = brentq(lambda x: float(ff.at(x)[4]), 0.0, L)
        ta, ya, *_ = ff.at(xa)
        summary.update(apex_m=float(ya), apex_x_m=float(xa), apex_t_s=float(ta))
    tr = Trajectory(t, pos, vel, np.abs(vel[:, 0]) / float(a[0]), summary, "flat-fire-analytic")
    return account_for_requests(shot, tr)


def flat_fire_departure(shot: Shot, tolerance_m: float = 0.01, step_m: float = 10.0) -> float | None:
    """First range (m) where numerical flat-fire drop differs from point-mass by more than tolerance_m."""
    end = shot.model.max_range or 2000.0
    ranges = tuple(np.arange(step_m, end + 1e-9, step_m))
    # compare along the whole path to `end`, below the muzzle's height too (no ground plane)
    free = replace(shot, launch=replace(shot.launch, muzzle_height=1e5))
    pm = simulate(replace(free, model=replace(shot.model, solver="point-mass", ranges=ranges)))
    ff = simulate(replace(free, model=replace(shot.model, solver="flat-fire", ranges=ranges)))
    n = min(pm.t.size, ff.t.size)
    d = np.abs(np.hypot(pm.pos[:n, 1] - ff.pos[:n, 1], pm.pos[:n, 2] - ff.pos[:n, 2]))
    over = np.nonzero(d > tolerance_m)[0]
    return float(pm.pos[over[0], 0]) if over.size else None
