"""Fin-stabilised rocket model (seed 000's 122 mm cargo rocket): body, motor, aerodynamics, fitting-factor hooks.

A rocket is a bullets_db entry with ``kind = "rocket"`` and three extra tables (see docs/rocket.md):
``[physical]`` (final mass, CG and inertias, launch velocity and spin, nozzle position), ``[motor]`` (see
reconstruct/physics/motor.py) and ``[aero]`` (coefficients against Mach in the missile body-axis convention below).

Aerodynamic conventions (missile / DATCOM body axes; per radian; S = pi d^2 / 4, reference length d):
  axial force      F_A = -q S CA x_b                  CA = CA_power_on while the motor burns, CA_power_off after
  normal force     F_N = -q S CN_alpha (V_perp / V)   V_perp = V - (V . x_b) x_b, i.e. |F_N| = q S CN_alpha sin(alpha_t)
  centre of press. XCP calibres from the nose; the normal force acts there, so the static moment about the
                   current CG is M = -(x_cp - x_cg) x_b x F_N (restoring when the CP is behind the CG)
  pitch damping    M = q S d CMq (d / V) (q j_b + r k_b)   [CMq = CMq + CMalpha_dot; "qd/2V" data are doubled
                   on load: the same moment with a rate variable half as large needs twice the coefficient]
  roll             M_x = q S d (Clp p d / V + Cl_delta)   [Cl_delta: roll-driving moment of canted fins]
  jet damping      M = -mdot (x_nozzle - x_cg)^2 (q j_b + r k_b)   while the motor burns
  q = rho V^2 / 2 with V the air-relative speed.

Fitting factors of seed 000 (each may be a per-trajectory array):
  F_b (thrust)  multiplies the thrust during the burn (not the mass flow: see motor.py);
  F_l (lift)    multiplies CN_alpha in the normal FORCE during the boost phase (the static moment keeps the
                nominal CN_alpha and CP: the factor tunes how the path follows the axis, not the stability);
  K   (drag)    multiplies CA after burn-out (the passive phase B -> C, where the paper applies it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from reconstruct.errors import InputError
from reconstruct.physics.motor import MassProperties, Motor, motor_from_table
from reconstruct.units import to_si

COEFFS = ("CA_power_on", "CA_power_off", "CN_alpha", "XCP", "CMq", "Clp", "Cl_delta")
PHYSICAL_KEYS = {"final_mass", "cg_initial_from_nose", "cg_final_from_nose", "ix_initial", "ix_final",
                 "iy_initial", "iy_final", "launch_velocity", "launch_spin", "nozzle_from_nose", "notes"}
AERO_KEYS = {"reference_diameter", "source", "notes", "conventions", "tables"}


@dataclass(frozen=True)
class RocketAero:
    """Coefficient tables against Mach (linear interpolation, constant beyond the ends)."""

    diameter: float
    tables: dict                 # name -> (mach array, value array); XCP in metres from the nose
    source: str = ""

    def packed(self):
        grid = np.unique(np.concatenate([m for m, _ in self.tables.values()]))
        vals = np.stack([np.interp(grid, *self.tables[c]) if c in self.tables else np.zeros_like(grid)
                         for c in COEFFS], 1)
        return grid, vals

    def coeff(self, name, mach):
        if name not in self.tables:
            return np.zeros_like(np.asarray(mach, float))
        return np.interp(np.asarray(mach, float), *self.tables[name])


@dataclass(frozen=True)
class Rocket:
    name: str
    diameter: float
    length: float
    nozzle_from_nose: float
    mass_properties: MassProperties
    motor: Motor
    aero: RocketAero
    launch_velocity: float
    launch_spin: float
    id: str | None = None
    sources: tuple = field(default=(), compare=False)

    @property
    def area(self) -> float:
        return math.pi * self.diameter ** 2 / 4

    def state_at(self, t):
        """(mass, xcg, ix, iy, mdot) at times t (after the burn: the final values, mdot = 0)."""
        f = self.motor.burnt_fraction(t)
        m, x, ix, iy = self.mass_properties.at_fraction(f)
        return m, x, ix, iy, self.motor.mass_flow(t)

    def with_motor(self, motor: Motor) -> "Rocket":
        return replace(self, motor=motor)


@dataclass
class Factors:
    """Seed 000 fitting factors; scalars or (N,) arrays (one per trajectory of a batch)."""

    thrust: np.ndarray | float = 1.0   # F_b
    lift: np.ndarray | float = 1.0     # F_l
    drag: np.ndarray | float = 1.0     # K

    def arrays(self, n: int):
        return tuple(np.broadcast_to(np.asarray(v, float), (n,)).copy() for v in (self.thrust, self.lift, self.drag))


def _q(value, kind, field_, source):
    return to_si(value, kind, field=field_, source=source)


def _table(rows, field_, source):
    try:
        arr = np.array(rows, dtype=float)
        assert arr.ndim == 2 and arr.shape[1] == 2 and arr.shape[0] >= 1
    except Exception:
        raise InputError(source, field_, "a list of [mach, value] pairs", rows) from None
    if np.any(np.diff(arr[:, 0]) <= 0):
        raise InputError(source, field_, "Mach numbers in increasing order", rows)
    return arr[:, 0].copy(), arr[:, 1].copy()


def aero_from_table(t: dict, source, prefix="aero") -> RocketAero:
    for k in t:
        if k not in AERO_KEYS:
            raise InputError(source, f"{prefix}.{k}", "one of " + ", ".join(sorted(AERO_KEYS)), "unknown field")
    if "reference_diameter" not in t:
        raise InputError(source, f"{prefix}.reference_diameter", "the coefficients' reference diameter, e.g. '122 mm'", None)
    d = _q(t["reference_diameter"], "length", f"{prefix}.reference_diameter", source)
    conv = dict(t.get("conventions", {}))
    damping = conv.pop("damping", "qd/V")
    spin = conv.pop("spin", "pd/V")
    xcp_unit = conv.pop("xcp", "calibres_from_nose")
    if conv:
        raise InputError(source, f"{prefix}.conventions.{next(iter(conv))}", "damping, spin or xcp", "unknown field")
    if damping not in ("qd/V", "qd/2V"):
        raise InputError(source, f"{prefix}.conventions.damping", "'qd/V' or 'qd/2V'", damping)
    if spin not in ("pd/V", "pd/2V"):
        raise InputError(source, f"{prefix}.conventions.spin", "'pd/V' or 'pd/2V'", spin)
    if xcp_unit not in ("calibres_from_nose",):
        raise InputError(source, f"{prefix}.conventions.xcp", "'calibres_from_nose'", xcp_unit)
    tabs = t.get("tables", {})
    tables = {}
    for name, rows in tabs.items():
        if name not in COEFFS:
            raise InputError(source, f"{prefix}.tables.{name}", "one of " + ", ".join(COEFFS), "unknown coefficient")
        m, v = _table(rows, f"{prefix}.tables.{name}", source)
        if name == "XCP":
            v = v * d
        if name == "CMq" and damping == "qd/2V":
            v = v / 2.0
        if name == "Clp" and spin == "pd/2V":
            v = v / 2.0
        tables[name] = (m, v)
    for need in ("CA_power_off", "CN_alpha", "XCP"):
        if need not in tables:
            raise InputError(source, f"{prefix}.tables.{need}", "a [[mach, value], ...] table", None)
    if "CA_power_on" not in tables:
        tables["CA_power_on"] = tables["CA_power_off"]
    return RocketAero(d, tables, str(t.get("source", "")))


def rocket_from_entry(raw: dict, source: str | None = None) -> Rocket:
    """A Rocket from a bullets_db entry (a dict as read from its TOML file)."""
    if raw.get("kind") != "rocket":
        raise InputError(source, "kind", "'rocket' (a bullets_db entry with [physical], [motor] and [aero])", raw.get("kind"))
    for tab in ("physical", "motor", "aero"):
        if tab not in raw or not isinstance(raw[tab], dict):
            raise InputError(source, tab, f"a [{tab}] table", None)
    ph = raw["physical"]
    for k in ph:
        if k not in PHYSICAL_KEYS:
            raise InputError(source, f"physical.{k}", "one of " + ", ".join(sorted(PHYSICAL_KEYS)), "unknown field")
    for k in ("mass", "diameter", "length"):
        if k not in raw:
            raise InputError(source, k, f"the rocket's {k} with a unit", None)
    mass0 = _q(raw["mass"], "mass", "mass", source)
    d = _q(raw["diameter"], "length", "diameter", source)
    L = _q(raw["length"], "length", "length", source)
    motor = motor_from_table(raw["motor"], source)

    def need(key, kind):
        if key not in ph:
            raise InputError(source, f"physical.{key}", f"a {kind} with a unit", None)
        return _q(ph[key], kind, f"physical.{key}", source)

    mass1 = _q(ph["final_mass"], "mass", "physical.final_mass", source) if "final_mass" in ph else mass0 - motor.propellant_mass
    if abs((mass0 - mass1) - motor.propellant_mass) > 1e-6 * mass0:
        raise InputError(source, "physical.final_mass", f"launch mass minus propellant mass ({mass0 - motor.propellant_mass:g} kg)",
                         ph.get("final_mass"))
    mp = MassProperties(mass0, mass1, need("cg_initial_from_nose", "length"), need("cg_final_from_nose", "length"),
                        need("ix_initial", "inertia"), need("ix_final", "inertia"),
                        need("iy_initial", "inertia"), need("iy_final", "inertia"))
    aero = aero_from_table(raw["aero"], source)
    if abs(aero.diameter - d) > 0.02 * d:
        raise InputError(source, "aero.reference_diameter", f"the rocket's diameter {d * 1e3:.1f} mm (within 2 %)",
                         raw["aero"].get("reference_diameter"))
    return Rocket(str(raw.get("name", raw.get("id", "rocket"))), d, L,
                  _q(ph.get("nozzle_from_nose", raw["length"]), "length", "physical.nozzle_from_nose", source),
                  mp, motor, aero, need("launch_velocity", "velocity"), need("launch_spin", "angular_velocity"),
                  raw.get("id"), tuple(raw.get("sources", ())))
