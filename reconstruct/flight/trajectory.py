"""The result of a simulation: arrays over time, values at given ranges, and a summary."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Trajectory:
    """One trajectory in the shot frame, SI units.

    ``t`` (n,), ``pos`` (n, 3), ``vel`` (n, 3), ``mach`` (n,) at the output points;
    ``summary`` holds range (return to the muzzle's height), apex, time of flight, impact
    velocity and angle, drift, where and why the computed path ended (``end``, ``end_x_m`` ...) and the
    requested ranges it did not reach (``unreached_ranges_m``, shot_path.account_for_requests);
    ``extra`` holds per-point extras (spin, yaw) when a solver has them.
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    mach: np.ndarray
    summary: dict
    model: str
    extra: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    @property
    def speed(self) -> np.ndarray:
        """|vel| at the output points, computed once per ``vel`` array (writers that read ``speed[i]`` row by row
        stay linear); read-only, so the kept copy cannot be changed behind the trajectory's back."""
        kept = self.__dict__.get("_speed")
        if kept is None or kept[0] is not self.vel or kept[1].shape[0] != len(self.vel):
            sp = np.linalg.norm(self.vel, axis=1)
            sp.flags.writeable = False
            kept = (self.vel, sp)
            self.__dict__["_speed"] = kept
        return kept[1]

    def points(self) -> list[dict]:
        """One dict per output point; linear in the points (each column converted once)."""
        cols = {"t_s": self.t, "x_m": self.pos[:, 0], "y_m": self.pos[:, 1], "z_m": self.pos[:, 2],
                "v_mps": self.speed, "mach": self.mach, **self.extra}
        keys = list(cols)
        return [dict(zip(keys, row, strict=True))
                for row in zip(*(np.asarray(v, float).tolist() for v in cols.values()), strict=True)]

    def to_json(self) -> dict:
        return {"model": self.model, "summary": self.summary, "points": self.points(), "notes": self.notes}


def path_angle_deg(vel: np.ndarray) -> np.ndarray:
    """Angle of the velocity above the horizontal (negative = descending)."""
    vel = np.atleast_2d(vel)
    return np.degrees(np.arctan2(vel[:, 1], np.hypot(vel[:, 0], vel[:, 2])))


def summarize(level_hit, apex_hit, end_t, end_state, mach_end: float | None = None) -> dict:
    """Summary from the 'level' (return to muzzle height) and 'apex' event states.

    If the path never returns to the muzzle's height (a level or depressed shot), range, time of
    flight and impact values refer to the end of the computed path and ``range_m`` is None.
    A path that goes on below the muzzle's height (to a stated ground, or with no ground to a requested
    range) keeps range, time of flight and impact values at the return to muzzle height; ``end_*`` give
    where it ended, and shot_path.account_for_requests rewrites ``end`` to say why.
    """
    def f(v):
        return None if v is None or not math.isfinite(v) else float(v)

    returned = level_hit is not None
    t_i, y_i = level_hit if returned else (end_t, end_state)   # where the impact values are read
    v = y_i[3:6]
    s: dict = {"range_m": f(y_i[0]) if returned else None, "tof_s": f(t_i),
               "impact_velocity_mps": f(np.linalg.norm(v)), "impact_angle_deg": f(path_angle_deg(v)[0]),
               "drift_m": f(y_i[2]),
               "end": "returned to muzzle height" if returned else "end of computed path (never returned to muzzle height)"}
    s["end_x_m"] = f(end_state[0])
    s["end_y_m"] = f(end_state[1])
    s["end_t_s"] = f(end_t)
    if apex_hit is not None and math.isfinite(apex_hit[0]):
        s["apex_m"] = f(apex_hit[1][1])
        s["apex_x_m"] = f(apex_hit[1][0])
        s["apex_t_s"] = f(apex_hit[0])
    else:
        s["apex_m"] = 0.0
        s["apex_x_m"] = 0.0
        s["apex_t_s"] = 0.0
    return s
