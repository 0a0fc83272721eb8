"""Seed 003 (6-DOF of the 7.62 mm M852 bullet) against this project: Table 1, eq. (15) and the quoted results.

``compare()`` returns `Comparison` rows (quantity, paper, ours, diff, unit, model, note) for `reconstruct validate`.
The paper's quoted "variable coefficient" results (sec. 6): at QE 1 deg range ~1 km, height 6 m, impact
velocity ~300 m/s; 7 deg: 2600 m, 125 m, 169 m/s; 15 deg: 3545 m, 388 m, 132 m/s; final roll rates
14 620 / 11 626 / 10 583 rad/s; times of flight 2.3 / 9.5 / 17 s. V0 = 793 m/s, 12 in twist, sea level,
no wind. Its Table 1 does not describe the bullet (see TABLE1 notes); we use McCoy's values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from reconstruct.physics.atmosphere import StandardAtmosphere
from reconstruct.physics import aero as aeromod
from reconstruct.physics.stability import spin_rate
from reconstruct.physics import drag
from reconstruct.projectiles.projectile import Projectile
from reconstruct.inputs.shot import Launch, ModelSettings, Shot
from reconstruct.flight.simulate import simulate
from reconstruct.flight.solvers.mpm import simulate_mpm
from reconstruct.flight.solvers.six_dof import simulate_6dof


V0 = 793.0
TWIST = 0.3048

# (quantity, paper value, ours, unit, note)
TABLE1 = [
    ("reference diameter", 7.62, 7.82, "mm", "paper gives the calibre 7.62 mm; McCoy's reference diameter is 0.308 in = 7.82 mm"),
    ("total length", 71.88, 31.14, "mm", "71.88 mm is the loaded cartridge length; the bullet is 31.14 mm = 1.226 in (3.98 cal)"),
    ("total mass", 0.385, 0.010886, "kg", "0.385 kg is wrong by 35x; 168 gr = 10.886 g (the text's '10.9 gr' means grams)"),
    ("axial moment of inertia", 7.2282e-8, 7.22e-8, "kg m^2", "agrees (BRL-MR-3733: 0.722 g cm^2)"),
    ("transverse moment of inertia", 5.3787e-7, 5.38e-7, "kg m^2", "agrees (BRL-MR-3733: 5.38 g cm^2)"),
    ("CG from base", 12.03, 12.04, "mm", "agrees (1.54 cal)"),
]

# QE deg -> quoted values, variable-coefficient case
QUOTED = {
    1: {"range_m": 1000.0, "apex_m": 6.0, "impact_velocity_mps": 300.0, "roll_rate_end": 14620.0, "tof_s": 2.3},
    7: {"range_m": 2600.0, "apex_m": 125.0, "impact_velocity_mps": 169.0, "roll_rate_end": 11626.0, "tof_s": 9.5},
    15: {"range_m": 3545.0, "apex_m": 388.0, "impact_velocity_mps": 132.0, "roll_rate_end": 10583.0, "tof_s": 17.0},
}
# constant-coefficient case (its Table 2 of mean coefficients is not in the text: not reproducible)
QUOTED_CONSTANT = {1: (1190.0, 6.7, 350.0), 7: (2778.0, 150.0, 124.0), 15: (3410.0, 440.0, 101.0)}
UNITS = {"range_m": "m", "apex_m": "m", "impact_velocity_mps": "m/s", "roll_rate_end": "rad/s", "tof_s": "s"}


@dataclass
class CaseResult:
    """Our values for one elevation under one model (roll rate NaN for the point mass, which has no spin;
    the largest total yaw only from the 6-DOF)."""
    range_m: float
    apex_m: float
    impact_velocity_mps: float
    roll_rate_end: float
    tof_s: float
    max_alpha_total_deg: float | None = None
    notes: list[str] = field(default_factory=list)


@dataclass
class Comparison:
    """One of the paper's values beside ours. ``model`` is the model that gave ``ours``: "data" for Table 1 and
    eq. (15), "-" where nothing could be computed; ``paper`` is text where the paper quotes several numbers."""
    quantity: str
    paper: float | str | None
    ours: float | None
    diff: float | None
    unit: str
    model: str
    note: str


def _shot(qe_deg, aero):
    proj = Projectile("7.62 mm M852 168 gr (McCoy)", aero.mass or 0.010886, aero.diameter,
                      drag.from_table(*aero.tables["CD0"], label="McCoy CD0", interpolation="linear"),
                      length=aero.length, twist=TWIST, id="mccoy-308-168-sierra-m852")
    return Shot(proj, StandardAtmosphere(), Launch(V0, math.radians(qe_deg)), model=ModelSettings())


def run_case(qe_deg, model="6dof", aero=None, engine="auto") -> CaseResult:
    """Our values for one elevation: range, apex, impact velocity, final spin (rad/s), TOF, max yaw."""
    a = aero or aeromod.mccoy_308_168()
    shot = _shot(qe_deg, a)
    if model == "6dof":
        tr = simulate_6dof(shot, a, engine=engine)
        roll = tr.summary["spin_end_rps"] * 2 * math.pi
        max_alpha = tr.summary["max_alpha_total_deg"]
    elif model == "mpm":
        tr = simulate_mpm(shot, a)
        roll = tr.summary["spin_end_rps"] * 2 * math.pi
        max_alpha = None
    elif model == "point-mass":
        tr = simulate(shot)
        roll = math.nan
        max_alpha = None
    else:
        raise ValueError(model)
    s = tr.summary
    return CaseResult(s["range_m"], s["apex_m"], s["impact_velocity_mps"], roll, s["tof_s"], max_alpha, tr.notes)


def compare(elevations=(1, 7, 15), models=("6dof", "point-mass"), engine="auto") -> list[Comparison]:
    rows = []
    for q, paper, ours, unit, note in TABLE1:
        rows.append(Comparison(f"Table 1: {q}", paper, ours, ours - paper, unit, "data", note))
    p0 = spin_rate(V0, TWIST)
    rows.append(Comparison("eq. (15) muzzle spin, 793 m/s, 12 in", None, p0, None, "rad/s", "data",
                           "p0 = 2 pi V0 / (eta D), eta in calibres/turn (the text's '1/18 calibres per turn' means 18)"))
    for model in models:
        for qe in elevations:
            ours = run_case(qe, model, engine=engine)
            for k, paper in QUOTED[qe].items():
                v = getattr(ours, k)
                if v is None or (isinstance(v, float) and math.isnan(v)):
                    continue
                note = ""
                if model == "6dof" and (ours.max_alpha_total_deg or 0) > 20:
                    note = (f"our 6-DOF yaw grows to {ours.max_alpha_total_deg:.0f} deg subsonic (McCoy's CMq+CMa_dot > 0 "
                            "and CMp_alpha < 0 below Mach 1): the bullet does not fly point-first")
                rows.append(Comparison(f"QE {qe} deg: {k}", paper, float(v), float(v) - paper, UNITS[k], model, note))
    for qe in elevations:
        r, h, v = QUOTED_CONSTANT[qe]
        rows.append(Comparison(f"QE {qe} deg: constant-coefficient range / height / velocity", f"{r:g} / {h:g} / {v:g}",
                               None, None, "m / m / m/s", "-",
                               "not reproducible: the paper's Table 2 (mean coefficients) is not in the text"))
    return rows


def format_rows(rows) -> str:
    out = [f"{'quantity':58s} {'model':10s} {'paper':>12s} {'ours':>12s} {'diff':>10s}  unit"]
    for r in rows:
        def f(v):
            if v is None:
                return "-"
            if isinstance(v, str):
                return v
            return f"{v:.5g}"
        out.append(f"{r.quantity:58s} {r.model:10s} {f(r.paper):>12s} {f(r.ours):>12s} {f(r.diff):>10s}  {r.unit}"
                   + (f"  ({r.note})" if r.note else ""))
    return "\n".join(out)


if __name__ == "__main__":  # pragma: no cover
    print(format_rows(compare(models=("6dof", "mpm", "point-mass"))))
