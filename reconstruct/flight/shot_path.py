"""What a shot asks of its computed path, shared by every solver's driver (simulate, the MPM, the extended models
of model files): the start state, the level/apex/ground/end-of-range events, the output times, the Trajectory built
from an integration, and the account of the requested ranges (``summary["end"]``, ``unreached_ranges_m``)."""

from __future__ import annotations

import numpy as np

from reconstruct.flight.integrate import Event
from reconstruct.flight.trajectory import Trajectory, summarize
from reconstruct.inputs.shot import Shot

def muzzle_state(mv, qe, n=1) -> np.ndarray:
    """(n, 6) point-mass states (x, y, z, vx, vy, vz) at the muzzle: at the origin, speed ``mv`` at the elevation
    ``qe`` (the 6-DOF's rigid-body start is reconstruct.flight.solvers.six_dof.initial_state)."""
    mv = np.broadcast_to(np.asarray(mv, float), (n,))
    qe = np.broadcast_to(np.asarray(qe, float), (n,))
    y0 = np.zeros((n, 6))
    y0[:, 3] = mv * np.cos(qe)
    y0[:, 4] = mv * np.sin(qe)
    return y0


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


def output_times(shot: Shot, sol, vx=lambda st: st[:, 3]) -> np.ndarray:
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


def to_trajectory(shot: Shot, model, sol) -> Trajectory:
    times = output_times(shot, sol)
    states = sol.sample(0, times)
    idx = np.zeros(times.size, dtype=int)
    mach = model.mach(states, idx) if hasattr(model, "mach") else mach_plain(shot, states)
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


def mach_plain(shot, states):
    _, a = shot.atmosphere.density_and_sound_speed(shot.atmosphere.altitude_m + states[:, 1])
    return np.linalg.norm(states[:, 3:6], axis=1) / a
