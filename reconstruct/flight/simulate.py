"""Run one shot (or a batch) through a solver: the library call behind `reconstruct simulate`."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from reconstruct.flight.integrate import Event, integrate
from reconstruct.inputs.shot import Shot
from reconstruct.flight.solvers.flat_fire import FlatFire, FlatFireAnalytic
from reconstruct.flight.solvers.point_mass import PointMass, PointMass2D
from reconstruct.flight.trajectory import Trajectory, summarize


def initial_state(mv, qe, n=1) -> np.ndarray:
    mv = np.broadcast_to(np.asarray(mv, float), (n,))
    qe = np.broadcast_to(np.asarray(qe, float), (n,))
    y0 = np.zeros((n, 6))
    y0[:, 3] = mv * np.cos(qe)
    y0[:, 4] = mv * np.sin(qe)
    return y0


def build_model(shot: Shot, **kw):
    s = shot.model.solver
    if s == "point-mass":
        return PointMass(shot.projectile, shot.atmosphere, shot.wind, shot.model.gravity,
                         shot.launch.latitude, shot.launch.azimuth, **kw)
    if s == "flat-fire":
        return FlatFire(shot.projectile, shot.atmosphere, shot.wind, shot.model.gravity)
    if s == "point-mass-2d":
        return PointMass2D(shot.projectile, shot.atmosphere, shot.model.gravity)
    raise ValueError(f"solver {s!r} has no derivative function")


def plane_event(name: str, point, normal, terminal: bool = True) -> Event:
    """Crossing of any plane (a wall, a sloping ground) given by a point and a normal in the shot frame.

    Fires when the path goes from the side the normal points to, to the other side.
    """
    p0 = np.asarray(point, float)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    return Event(name, lambda t, y, i: (y[:, 0:3] - p0) @ n, terminal=terminal, direction=-1)


# ---- how far the path goes: the ground, or below the muzzle's height to the requested range ----------------------

#: a path with no stated ground is followed at most this far below the muzzle (a drop of 1 km is far beyond any
#: sighting question), and not below 1 km below sea level, where the air tables of the compiled point-mass
#: engine (solvers/point_mass_fast.atmosphere_tables) and of the 6-DOF (1 km below the muzzle) end
NO_GROUND_DEPTH_M = 1000.0
AIR_TABLE_BOTTOM_M = -1000.0


def requested_extent(shot: Shot) -> float | None:
    """The farthest downrange distance the [model] asks for: max_range, else the largest of ranges; None if neither."""
    m = shot.model
    if m.max_range is not None:
        return m.max_range
    return max(m.ranges) if m.ranges else None


def ground_stated(shot: Shot) -> bool:
    """A ground below the muzzle is stated by a positive ``launch.muzzle_height``.

    The default, 0, means no ground: a ballistic calculator's path that goes on below the line of departure
    when the user asks for ranges beyond the return to muzzle height.
    """
    return shot.launch.muzzle_height > 0


def continues_below(shot: Shot) -> bool:
    """No ground is stated, and the [model] asks for a range or the shot is level or depressed (it never returns to
    the muzzle's height): the path goes on below the muzzle's height, at most NO_GROUND_DEPTH_M.

    Not for the rocket 6-DOF, whose engine always ends at the launcher's ground.
    """
    return (not ground_stated(shot) and shot.model.solver != "rocket-6dof"
            and (requested_extent(shot) is not None or shot.launch.quadrant_elevation <= 0))


def end_depth(shot: Shot) -> float:
    """How far below the muzzle the path ends (m): the ground; with no ground and a requested range,
    NO_GROUND_DEPTH_M (less for a muzzle within 1 km of the air tables' bottom)."""
    if not continues_below(shot):
        return shot.launch.muzzle_height
    return max(min(NO_GROUND_DEPTH_M, getattr(shot.atmosphere, "altitude_m", 0.0) - AIR_TABLE_BOTTOM_M), 0.0)


def standard_events(shot: Shot, *, ground: bool = True):
    """Level (return to muzzle height), apex, ground plane (see end_depth) and end-of-range events."""
    ev = [Event("level", lambda t, y, i: y[:, 1], direction=-1),
          Event("apex", lambda t, y, i: y[:, 4], direction=-1)]
    if ground:
        h = end_depth(shot)
        ev.append(Event("ground", lambda t, y, i: y[:, 1] + h, terminal=True, direction=-1))
    max_range = requested_extent(shot)
    if max_range is not None:
        ev.append(Event("max_range", lambda t, y, i: y[:, 0] - max_range, terminal=True, direction=1))
    return ev


def account_for_requests(shot: Shot, tr: Trajectory) -> Trajectory:
    """Say how the path relates to what the [model] asked, in ``summary["end"]`` and the notes: continued below the
    muzzle's height (no ground stated), where it ended below that height, and the requested ranges it did not
    reach and why (``summary["unreached_ranges_m"]``, a list, empty if every one was reached)."""
    s = tr.summary
    if "unreached_ranges_m" in s:  # already accounted (a solver that calls back into this module)
        return tr
    m = shot.model
    wanted = sorted(set(m.ranges or ()) | ({m.max_range} if m.max_range is not None else set()))
    end_x = s.get("end_x_m")
    tol = 1e-6 * max(1.0, abs(end_x or 0.0))
    unreached = [float(r) for r in wanted if end_x is None or r > end_x + tol]
    level_x = s.get("range_m")
    went_below = level_x is not None and end_x is not None and end_x > level_x + tol
    reason = _end_reason(shot, tr) if went_below or unreached else None
    if went_below and continues_below(shot):
        extent = requested_extent(shot)
        if end_x >= extent - tol:
            s["end"] = f"continued below muzzle height to the requested {extent:g} m (no ground stated)"
            tr.notes.append(s["end"])
        else:  # the note on the unreached ranges says it
            s["end"] = f"continued below muzzle height (no ground stated), ended at x = {end_x:.1f} m: {reason}"
    elif went_below:  # past the return to muzzle height, down to a stated ground (or max_range, max_time)
        s["end"] = reason if "max_range" in reason else f"{reason} at x = {end_x:.1f} m"
    elif level_x is None and end_x is not None:
        s["end"] = f"never returned to muzzle height; {_end_reason(shot, tr)} at x = {end_x:.1f} m"
    if unreached:
        listed = ", ".join(f"{r:g} m" for r in unreached)
        tr.notes.append(f"requested range{'s' if len(unreached) > 1 else ''} {listed} not reached: the path ended at "
                        f"x = {end_x:.1f} m ({reason})")
    s["unreached_ranges_m"] = unreached
    return tr


def _end_reason(shot: Shot, tr: Trajectory) -> str:
    """Why the computed path ended, naming the input that decided it."""
    for n in tr.notes:
        if n.startswith("stopped at") or "non-finite" in n:
            return n
    s = tr.summary
    m = shot.model
    end_x, end_y = s.get("end_x_m"), s.get("end_y_m")
    tol = 1e-6 * max(1.0, abs(end_x or 0.0))
    if m.max_range is not None and end_x is not None and abs(end_x - m.max_range) <= tol:
        return f"stopped at model.max_range {m.max_range:g} m"
    depth = end_depth(shot)
    if end_y is not None and abs(end_y + depth) <= 1e-6 * max(1.0, depth) + 1e-6:
        if ground_stated(shot):
            return f"reached the ground {depth:g} m below the muzzle (launch.muzzle_height)"
        if continues_below(shot):
            return f"fell {depth:g} m below the muzzle, the farthest a path with no stated ground is followed"
        return "returned to muzzle height (no ground stated)"
    if s.get("end_t_s") is not None and s["end_t_s"] >= m.max_time * (1 - 1e-9):
        return f"stopped at model.max_time {m.max_time:g} s"
    return "the end of the computed path"


def simulate(shot: Shot) -> Trajectory:
    """One trajectory with output points as the shot's [model] asks."""
    solver = shot.model.solver
    if solver == "mpm":
        from reconstruct.flight.solvers.mpm import simulate_mpm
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
    y0 = initial_state(shot.launch.muzzle_velocity, shot.launch.quadrant_elevation)
    events = standard_events(shot)
    m = shot.model
    method = "dopri5" if m.method == "auto" else m.method
    sol = integrate(model, 0.0, y0, m.max_time, method=method, dt=m.dt, rtol=m.rtol, atol=m.atol,
                    max_step=m.max_step, events=events, record=True)
    return _to_trajectory(shot, model, sol)  # accounts for the requested ranges


# ---- the compiled fast path: same RK4, same tables, no Python per step ------------------------------------------

def _compiled_eligible(shot: Shot) -> bool:
    from reconstruct.flight.solvers import point_mass_fast as fast
    from reconstruct.physics.wind import ConstantWind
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
    from reconstruct.flight.solvers import point_mass_fast as fast
    m = shot.model
    w = shot.wind
    extent = requested_extent(shot)
    max_range = np.inf if extent is None else extent
    y0 = initial_state(shot.launch.muzzle_velocity, shot.launch.quadrant_elevation)[0]
    h = end_depth(shot)
    T, Y = fast.path(shot.projectile, shot.atmosphere, y0, dt=m.dt, t_max=m.max_time, x_max=max_range,
                     y_floor=-h, wind=(w.tail, w.vertical, w.cross), gravity=m.gravity)
    model = PointMass(shot.projectile, shot.atmosphere, w, m.gravity)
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

    # output points, as _output_times does for the integrator's dense output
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
    from dataclasses import replace
    return replace(shot, model=replace(shot.model, **kw))


def _output_times(shot: Shot, sol, vx=lambda st: st[:, 3]) -> np.ndarray:
    """Output times as the [model] asks: at ranges, every step of range or time, or the integrator's steps.
    ``vx`` gives the downrange speed from the states (state 3 for the shot-frame solvers)."""
    ts, ys = sol.trajectory(0)
    m = shot.model
    t_end = float(sol.t[0])
    if m.ranges:
        return _times_at_x(sol, np.array([r for r in m.ranges if r <= ys[-1, 0] + 1e-9]), vx)
    if m.step_range:
        xs = np.arange(0.0, ys[-1, 0] + 1e-9, m.step_range)
        out = _times_at_x(sol, xs, vx)
        return np.unique(np.append(out, t_end))
    if m.step_time:
        return np.unique(np.append(np.arange(0.0, t_end, m.step_time), t_end))
    return ts  # the integrator's own steps


def _times_at_x(sol, X, vx=lambda st: st[:, 3]) -> np.ndarray:
    """Times at which trajectory 0 passes downrange distances X (Newton on the dense output)."""
    ts, ys = sol.trajectory(0)
    if X.size == 0:
        return X
    t = np.interp(X, ys[:, 0], ts)
    for _ in range(6):
        st = sol.sample(0, t)
        t = t - (st[:, 0] - X) / vx(st)
        t = np.clip(t, ts[0], ts[-1])
    return t


def _to_trajectory(shot: Shot, model, sol) -> Trajectory:
    times = _output_times(shot, sol)
    states = sol.sample(0, times)
    idx = np.zeros(times.size, dtype=int)
    mach = model.mach(states, idx) if hasattr(model, "mach") else _mach_plain(shot, states)
    lvl = sol.events["level"]
    apex = sol.events["apex"]
    level = (lvl.t[0], lvl.y[0]) if lvl.found[0] else None
    summary = summarize(level, (apex.t[0], apex.y[0]) if apex.found[0] else None, sol.t[0], sol.y[0])
    notes = []
    if sol.status[0] == -1:
        notes.append("stopped at the step limit before the end of the path")
    if sol.status[0] == 0:
        notes.append(f"stopped at max_time {shot.model.max_time:g} s")
    tr = Trajectory(times, states[:, 0:3], states[:, 3:6], mach, summary, shot.model.solver, notes=notes)
    return account_for_requests(shot, tr)


def _mach_plain(shot, states):
    _, a = shot.atmosphere.density_and_sound_speed(shot.atmosphere.altitude_m + states[:, 1])
    return np.linalg.norm(states[:, 3:6], axis=1) / a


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
    times = _output_times(shot, sol, vx=lambda st: st[:, 2] * np.cos(st[:, 3]))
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
    tr = Trajectory(times, st[:, 0:3], st[:, 3:6], _mach_plain(shot, st), summary, "point-mass-2d", notes=notes)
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
            from scipy.optimize import brentq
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
        from scipy.optimize import brentq
        xa = brentq(lambda x: float(ff.at(x)[4]), 0.0, L)
        ta, ya, *_ = ff.at(xa)
        summary.update(apex_m=float(ya), apex_x_m=float(xa), apex_t_s=float(ta))
    tr = Trajectory(t, pos, vel, np.abs(vel[:, 0]) / float(a[0]), summary, "flat-fire-analytic")
    return account_for_requests(shot, tr)


def flat_fire_departure(shot: Shot, tolerance_m: float = 0.01, step_m: float = 10.0) -> float | None:
    """First range (m) where numerical flat-fire drop differs from point-mass by more than tolerance_m."""
    from dataclasses import replace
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
