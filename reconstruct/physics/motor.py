"""Rocket motor: thrust against time, propellant mass flow, and the mass properties that follow it.

Seed 000 (122 mm cargo rocket), Table 1: propellant 20.5 kg, burning time 2.3 s, mean thrust 17 600 N; mass,
CG and inertias go from initial to final values. Its thrust-time curve (Figure 2, from a static test) is not in
the text, so without a tabulated curve the motor is a constant ``mean_thrust`` over ``burn_time``.

Conventions
* t = 0 is the launcher exit (the paper's V0 = 26.7 m/s, p0 = 36 rad/s); the whole burn and the whole
  propellant mass lie after it unless ``time_in_tube`` says part of the burn happened inside the launcher.
* Mass flow is proportional to thrust: mdot(t) = m_p T(t) / I_total (one effective exhaust velocity
  c = I_total / m_p over the burn). The burnt fraction f(t) = I(t) / I_total drives mass, CG and inertias,
  each linear in f from its initial to its final value (Table 1 gives only the two ends).
* The thrust factor F_b (seed 000) scales the thrust, not the mass flow: a motor that delivers less impulse
  (a cold grain, a lower specific impulse) still burns all of its propellant in the same time.

One class and one ``[motor]`` schema (docs/formats.md "[motor]") serve both users: a bullets_db rocket entry
(the rocket 6-DOF flies the whole curve) and a session of ``diagnose`` (its point-mass rocket proxy needs a
constant thrust, and may add a mean ``boost_lift_coefficient``). Sessions written before issue 10 named the mean
thrust ``thrust``: still read, with a deprecation warning (DEPRECATED_MOTOR_KEYS).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reconstruct import limits
from reconstruct.errors import InputError
from reconstruct.units import to_si


#: diagnose's rocket proxy can push along a body axis that relaxes toward its path over a lag length L (the
#: boost_attitude_lag effect). The axis turns at speed / L per second, which a 10 ms RK4 step cannot follow for L
#: under about v dt / 2.8 (2.5 m at 700 m/s): below this length the axis is flown with this one and its departure
#: from the path scaled by L / BODY_LAG_MIN_M, so the effect goes smoothly to none at L = 0.
BODY_LAG_MIN_M = 5.0


@dataclass(frozen=True)
class Motor:
    """A thrust-time curve, piecewise linear through (times, thrust); zero outside [0, burn_time].

    ``boost_lift_coefficient`` is used only by diagnose's point-mass rocket proxy (which has no angle of attack of
    its own): the mean lift coefficient over the boost, applied normal to the path. The rocket 6-DOF takes its lift
    from the rocket's [aero] tables, so a bullets_db [motor] refuses the key."""

    times: np.ndarray          # s, increasing, times[0] = 0 (launcher exit)
    thrust: np.ndarray         # N at those times
    propellant_mass: float     # kg burnt between t = 0 and burn_time
    label: str = ""
    boost_lift_coefficient: float = 0.0

    def __post_init__(self):
        t = np.asarray(self.times, float)
        f = np.asarray(self.thrust, float)
        if t.ndim != 1 or t.size < 2 or f.shape != t.shape:
            raise ValueError("a thrust curve needs two or more (time, thrust) points")
        if np.any(np.diff(t) <= 0) or t[0] < 0:
            raise ValueError("thrust-curve times must start at >= 0 s and increase")
        if np.any(f < 0):
            raise ValueError("thrust must be non-negative")
        if not self.propellant_mass > 0:
            raise ValueError("propellant mass must be positive")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "thrust", f)
        seg = 0.5 * (f[1:] + f[:-1]) * np.diff(t)
        object.__setattr__(self, "_cum", np.concatenate([[0.0], np.cumsum(seg)]))
        object.__setattr__(self, "_constant", float(f[0]) if np.all(f == f[0]) else None)

    # ---- constructors -----------------------------------------------------------------------------------
    @classmethod
    def from_mean(cls, mean_thrust: float, burn_time: float, propellant_mass: float,
                  boost_lift_coefficient: float = 0.0) -> "Motor":
        """Constant thrust ``mean_thrust`` from 0 to ``burn_time`` (seed 000 when only Table 1 is known)."""
        return cls(np.array([0.0, burn_time]), np.array([mean_thrust, mean_thrust]), propellant_mass,
                   f"constant {mean_thrust:g} N for {burn_time:g} s", boost_lift_coefficient)

    # ---- the curve ------------------------------------------------------------------------------------
    @property
    def burn_time(self) -> float:
        return float(self.times[-1])

    @property
    def constant_thrust(self) -> float | None:
        """The thrust (N) of a flat curve (``from_mean``, or equal values throughout), else None."""
        return self._constant

    @property
    def total_impulse(self) -> float:
        return float(self._cum[-1])

    @property
    def mean_thrust(self) -> float:
        return self.total_impulse / (self.burn_time - self.times[0])

    @property
    def exhaust_velocity(self) -> float:
        """Effective exhaust velocity c = I_total / m_p (m/s); specific impulse = c / g0."""
        return self.total_impulse / self.propellant_mass

    def thrust_at(self, t) -> np.ndarray:
        t = np.asarray(t, float)
        inside = (t >= self.times[0]) & (t <= self.times[-1])
        return np.where(inside, np.interp(t, self.times, self.thrust), 0.0)

    def impulse(self, t) -> np.ndarray:
        """Delivered impulse from 0 to t (exact for the piecewise-linear curve)."""
        t = np.clip(np.asarray(t, float), self.times[0], self.times[-1])
        j = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2)
        dt = t - self.times[j]
        span = self.times[j + 1] - self.times[j]
        slope = (self.thrust[j + 1] - self.thrust[j]) / span
        return self._cum[j] + self.thrust[j] * dt + 0.5 * slope * dt * dt

    def burnt_fraction(self, t) -> np.ndarray:
        return self.impulse(t) / self.total_impulse

    def mass_flow(self, t) -> np.ndarray:
        """Propellant mass flow (kg/s, positive) at t."""
        return self.thrust_at(t) / self.exhaust_velocity


@dataclass(frozen=True)
class MassProperties:
    """Initial (launch) and final (burn-out) mass, CG from the nose, axial and transverse inertias."""

    mass0: float
    mass1: float
    xcg0: float
    xcg1: float
    ix0: float
    ix1: float
    iy0: float
    iy1: float

    def at_fraction(self, f):
        """(mass, xcg, ix, iy) at burnt fraction f (arrays), linear between the ends."""
        f = np.asarray(f, float)
        lin = lambda a, b: a + (b - a) * f  # noqa: E731
        return lin(self.mass0, self.mass1), lin(self.xcg0, self.xcg1), lin(self.ix0, self.ix1), lin(self.iy0, self.iy1)


#: The [motor] table of a bullets_db rocket entry and of a session (docs/formats.md "[motor]").
MOTOR_KEYS = {"propellant_mass", "burn_time", "mean_thrust", "thrust_curve", "time_in_tube", "boost_lift_coefficient",
              "source", "notes"}
#: Names of the session [motor] before issue 10 (old -> new): still read, with a deprecation warning.
DEPRECATED_MOTOR_KEYS = {"thrust": "mean_thrust"}


def _renamed(t: dict, source: str | None, prefix: str) -> tuple[dict, dict]:
    """``t`` with every deprecated key under its new name, and {new: old} of those renamed (errors name the key as
    written); a warning (reconstruct.limits.warn, so a command's "warnings") names the file and both keys."""
    t, written = dict(t), {}
    for old, new in DEPRECATED_MOTOR_KEYS.items():
        if old not in t:
            continue
        if new in t:
            raise InputError(source, f"{prefix}.{old}", f"only {prefix}.{new} (its old name {old} as well is ambiguous)",
                             t[old])
        limits.warn(f"{source or 'input'}: field '{prefix}.{old}' is a deprecated name: write {prefix}.{new} "
                    f"(same meaning and value; docs/formats.md \"[motor]\")")
        t[new] = t.pop(old)
        written[new] = old
    return t, written


def motor_from_table(t: dict, source: str | None, prefix: str = "motor", *, point_mass_proxy: bool = False) -> Motor:
    """``[motor]``: propellant_mass, and either mean_thrust + burn_time or thrust_curve = [["0 s", "0 N"], ...].

    ``time_in_tube`` (optional, default "0 s"): the part of the burn spent inside the launcher before the exit;
    the curve is shifted so t = 0 is the exit and the propellant burnt in the tube is removed.
    ``point_mass_proxy`` (a session's motor, flown by diagnose's point-mass rocket proxy): the thrust must be
    constant, and ``boost_lift_coefficient`` (a bare number, default 0) is allowed. The motor as stated (mean
    thrust, burn time, propellant mass) is held against reconstruct.limits (thrust, burn_time, mass).
    """
    if not isinstance(t, dict):
        raise InputError(source, prefix, "a [motor] table", t)
    t, written = _renamed(t, source, prefix)
    mean_field = f"{prefix}.{written.get('mean_thrust', 'mean_thrust')}"
    for k in t:
        if k not in MOTOR_KEYS:
            raise InputError(source, f"{prefix}.{k}", "one of " + ", ".join(sorted(MOTOR_KEYS)), "unknown field")
    cl = t.get("boost_lift_coefficient", 0.0)
    if "boost_lift_coefficient" in t and not point_mass_proxy:
        raise InputError(source, f"{prefix}.boost_lift_coefficient", "no boost_lift_coefficient in a rocket entry "
                         "(a session's point-mass proxy only; the rocket 6-DOF takes its lift from [aero])", cl)
    if isinstance(cl, bool) or not isinstance(cl, (int, float)):
        raise InputError(source, f"{prefix}.boost_lift_coefficient", "a bare number", cl)
    if "propellant_mass" not in t:
        raise InputError(source, f"{prefix}.propellant_mass", "the propellant mass with a unit, e.g. '20.5 kg'", None)
    mp = to_si(t["propellant_mass"], "mass", field=f"{prefix}.propellant_mass", source=source)
    if not mp > 0:
        raise InputError(source, f"{prefix}.propellant_mass", "a positive mass", t["propellant_mass"])
    if "thrust_curve" in t:
        if "mean_thrust" in t:
            raise InputError(source, mean_field, "either thrust_curve or mean_thrust + burn_time, not both",
                             t["mean_thrust"])
        rows = t["thrust_curve"]
        if not isinstance(rows, list) or len(rows) < 2:
            raise InputError(source, f"{prefix}.thrust_curve", "two or more [time, thrust] pairs such as ['0.1 s', '17 kN']", rows)
        ts, fs = [], []
        for j, row in enumerate(rows):
            if not isinstance(row, list) or len(row) != 2:
                raise InputError(source, f"{prefix}.thrust_curve[{j}]", "a pair [time, thrust]", row)
            ts.append(to_si(row[0], "time", field=f"{prefix}.thrust_curve[{j}][0]", source=source))
            fs.append(to_si(row[1], "force", field=f"{prefix}.thrust_curve[{j}][1]", source=source))
        if "burn_time" in t:
            tb = to_si(t["burn_time"], "time", field=f"{prefix}.burn_time", source=source)
            if abs(tb - ts[-1]) > 1e-9:
                raise InputError(source, f"{prefix}.burn_time", f"the last time of thrust_curve ({ts[-1]:g} s)", t["burn_time"])
        if point_mass_proxy and any(f != fs[0] for f in fs):
            raise InputError(source, f"{prefix}.thrust_curve", "a constant thrust (mean_thrust + burn_time): diagnose's "
                             "point-mass rocket proxy burns its propellant at a constant rate", rows)
        label = f"tabulated thrust curve ({len(ts)} points)"
        thrust_typed, time_typed = None, t.get("burn_time", rows[-1][0])
    else:
        for k, what in (("mean_thrust", "a force such as '17600 N'"), ("burn_time", "a time such as '2.3 s'")):
            if k not in t:
                raise InputError(source, f"{prefix}.{k}", what + " (or a thrust_curve)", None)
        ft = to_si(t["mean_thrust"], "force", field=mean_field, source=source)
        tb = to_si(t["burn_time"], "time", field=f"{prefix}.burn_time", source=source)
        if not ft > 0:
            raise InputError(source, mean_field, "a positive force", t["mean_thrust"])
        if not tb > 0:
            raise InputError(source, f"{prefix}.burn_time", "a positive time", t["burn_time"])
        ts, fs = [0.0, tb], [ft, ft]
        label = f"constant mean thrust {ft:g} N over {tb:g} s"
        thrust_typed, time_typed = t["mean_thrust"], t["burn_time"]
    tube = to_si(t.get("time_in_tube", "0 s"), "time", field=f"{prefix}.time_in_tube", source=source)
    try:
        m = Motor(np.array(ts), np.array(fs), mp, label, float(cl))
    except ValueError as exc:
        raise InputError(source, prefix, str(exc), None) from None
    thrust_field = mean_field if thrust_typed is not None else f"{prefix}.thrust_curve"
    limits.check("thrust", fs[0] if thrust_typed is not None else m.mean_thrust, source=source, field=thrust_field,
                 typed=thrust_typed if thrust_typed is not None else f"{m.mean_thrust:g} N (its mean)")
    limits.check("burn_time", m.burn_time, source=source, field=f"{prefix}.burn_time", typed=time_typed)
    limits.check("mass", mp, source=source, field=f"{prefix}.propellant_mass", typed=t["propellant_mass"])
    if tube > 0:
        if tube >= m.burn_time:
            raise InputError(source, f"{prefix}.time_in_tube", "less than the burn time", t["time_in_tube"])
        keep = m.times > tube
        ts2 = np.concatenate([[0.0], m.times[keep] - tube])
        fs2 = np.concatenate([[float(m.thrust_at(tube))], m.thrust[keep]])
        m = Motor(ts2, fs2, mp * (1.0 - float(m.burnt_fraction(tube))), label + f", {tube:g} s of it in the tube",
                  float(cl))
    return m
