"""Run one shot (or a batch) through a solver: the library call behind `reconstruct simulate`."""

from __future__ import annotations

import math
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
        from reconstruct.flight.solvers.mpm import simulate_mpm  # deferred: the point-mass path needs neither engine
        return account_for_requests(shot, simulate_mpm(shot))
    if solver == "6dof":
        from reconstruct.flight.solvers.six_dof import simulate_6dof
        # the 6-DOF engine ends at its own ground plane: put it where end_depth says
        deep = replace(shot, launch=replace(shot.launch, muzzle_height=end_depth(shot)))
        return account_for_requests(shot, simulate_6dof(deep))
    if solver == "rocket-6dof":
        from reconstruct.flight.solvers.six_dof import simulate_rocket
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


def _simulate_compiled(shot: Shot) -> Trajectory:
    """The RK4 path, its events (level, apex, ground, end of range), the output points and their Mach numbers in one
    compiled call (point_mass_fast.shot_path); here only the summary and the account of the requests."""
    m = shot.model
    w = shot.wind
    extent = requested_extent(shot)
    if m.ranges:
        mode, xs, step = fast.OUT_RANGES, m.ranges, 0.0
    elif m.step_range:
        mode, xs, step = fast.OUT_STEP_RANGE, (), m.step_range
    elif m.step_time:
        mode, xs, step = fast.OUT_STEP_TIME, (), m.step_time
    else:
        mode, xs, step = fast.OUT_STEPS, (), 0.0
    mv, qe = shot.launch.muzzle_velocity, shot.launch.quadrant_elevation
    y0 = np.array([0.0, 0.0, 0.0, mv * math.cos(qe), mv * math.sin(qe), 0.0])   # muzzle_state, without its 8 us
    r = fast.shot_path(shot.projectile, shot.atmosphere, y0, dt=m.dt, t_max=m.max_time,
                       x_max=np.inf if extent is None else extent, y_floor=-end_depth(shot), mode=mode, xs=xs,
                       step=step, wind=(w.tail, w.vertical, w.cross), gravity=m.gravity)
    if r.status == 2:  # the path turned back (a headwind stronger than the bullet): no shortcut
        return simulate(replace_model(shot, method="dopri5"))
    ev = r.events
    t_level, t_apex = float(ev[fast.EV_LEVEL, 0]), float(ev[fast.EV_APEX, 0])
    level = None if math.isnan(t_level) else (t_level, ev[fast.EV_LEVEL, 1:])
    apex = None if math.isnan(t_apex) else (t_apex, ev[fast.EV_APEX, 1:])
    summary = summarize(level, apex, float(r.end[0]), r.end[1:])
    p = r.points
    tr = Trajectory(p[:, 0], p[:, 1:4], p[:, 4:7], p[:, 7], summary, "point-mass")
    if r.status == 1:
        tr.notes.append(f"stopped at max_time {m.max_time:g} s")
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
