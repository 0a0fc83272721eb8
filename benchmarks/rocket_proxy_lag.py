"""Why the point-mass rocket proxy needs a vertical wind on every 6-DOF rocket truth, and what would fix it (issue 13,
benchmarks/hidden_independent_results.md, "Left" item 1). Run by hand:

    .venv/bin/python benchmarks/rocket_proxy_lag.py

The proxy (diagnosis/effects.ExtendedPointMass with a [motor]) pushes its thrust along the air-relative path. The
6-DOF rocket (flight/solvers/six_dof.run_rocket_batch, bullets_db rocket-122mm-cargo) pushes along its body, which
leaves a 26.7 m/s rail pointing where the rail did and turns toward the path only as fast as its static stability
allows: in the first tenths of a second, while the path droops under gravity fastest, the thrust holds it up. This
script flies the boost three ways at 25, 35 and 45 deg in standard air, calm:
  - the rocket 6-DOF (the truth of the benchmark's rocket rows),
  - the proxy's law (thrust along the path; with and without the sessions' boost lift C_L 0.005),
  - thrust along a body axis that relaxes toward the path over a distance L (de_b/ds = (e_v - (e_v.e_b) e_b) / L,
    the linear-aeroballistics way: angular motion scales with distance flown, not time), L = 5 ... 80 m: the proxy
    itself with the boost_attitude_lag this study led to (diagnosis/effects.py),
and prints the burn-out position and path angle. Measured (2026-12-16): 6-DOF 20.64 / 31.02 / 41.54 deg; proxy
18.7 / 29.2 / 39.9 deg (2.1 / 1.9 / 1.7 deg low, about 2.35 deg x cos(QE), +25 m low at burn-out at 25 deg); the
relaxing body with L = 40 m: 20.77 / 31.14 / 41.64 deg and the burn-out height within 0.7 m at all three — one
length for every elevation. That is the model the proxy lacks (a lagging thrust axis, one parameter, a candidate
"boost_attitude_lag" effect or a stated [motor] length); it needs three more state components in the compiled
extended point mass (their stiffness bounds L below at about v dt / 2).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from reconstruct.constants import G0  # noqa: E402
from reconstruct.diagnosis.effects import ExtendedPointMass, Setup  # noqa: E402
from reconstruct.flight.integrate import integrate  # noqa: E402
from reconstruct.flight.solvers import six_dof  # noqa: E402
from reconstruct.physics.atmosphere import StandardAtmosphere  # noqa: E402
from reconstruct.physics.environment import Environment  # noqa: E402
from reconstruct.physics.motor import Motor  # noqa: E402
from reconstruct.physics.wind import ConstantWind  # noqa: E402
from reconstruct.projectiles.bullets import load_rocket, projectile_from_table, raw  # noqa: E402
from reconstruct.units import to_si  # noqa: E402

ROCKET = "rocket-122mm-cargo"
V0 = 26.7
ELEVATIONS_DEG = (25.0, 35.0, 45.0)


def proxy_boost(qe, lag_length, cl, entry, atm):
    """Burn-out (x, y, path angle deg) of the diagnosis's rocket proxy (diagnosis/effects.ExtendedPointMass: the
    bullets_db entry's mass, diameter, power-off Cd and mean thrust) with its boost_attitude_lag ``lag_length`` m
    (0: thrust along the path) and boost lift coefficient ``cl``; dopri5 at 1e-9."""
    m = entry["motor"]
    motor = Motor.from_mean(to_si(m["mean_thrust"], "force", field="mean_thrust"),
                            to_si(m["burn_time"], "time", field="burn_time"),
                            to_si(m["propellant_mass"], "mass", field="propellant_mass"), boost_lift_coefficient=cl)
    proj = projectile_from_table({k: entry[k] for k in ("name", "mass", "diameter", "cd_table", "length")},
                                 source=ROCKET)
    st = Setup.neutral(mv=np.array([V0]), qe=np.array([qe]), azimuth=np.zeros(1))
    st.lag_length[:] = lag_length
    model = ExtendedPointMass(proj, atm, ConstantWind(), G0, st, motor)
    y = integrate(model, 0.0, st.initial_state(body_axis=True), motor.burn_time, method="dopri5", rtol=1e-9,
                  atol=1e-9, max_step=0.01).y[0]
    return y[0], y[1], np.degrees(np.arctan2(y[4], y[3]))


def main():
    atm = StandardAtmosphere(0.0)
    env = Environment.from_shot_parts(atm, ConstantWind(), G0, None, 0.0, z_span=(-1000.0, 40000.0), dz=5.0)
    rk, entry = load_rocket(ROCKET), raw(ROCKET)
    qe = np.radians(ELEVATIONS_DEG)
    b = six_dof.run_rocket_batch(rk, env, qe, launch_velocity=V0, boost_only=True)["burnout"]
    print(f"burn-out of {ROCKET} off a {V0} m/s rail, standard air, calm: x m, y m, path angle deg")
    for k, q in enumerate(ELEVATIONS_DEG):
        ang = np.degrees(np.arctan2(b[k, 4], np.hypot(b[k, 3], b[k, 5])))
        print(f"QE {q:4.0f} deg   6-DOF              {b[k, 0]:7.1f} {b[k, 1]:6.1f} {ang:6.2f}")
        for lag, cl, label in ((0.0, 0.005, "proxy, C_L 0.005"), (0.0, 0.0, "proxy, no lift")) + tuple(
                (L, 0.0, f"body lag L = {L:g} m") for L in (5.0, 10.0, 20.0, 40.0, 80.0)):
            x, y, a = proxy_boost(qe[k], lag, cl, entry, atm)
            print(f"               {label:18s} {x:7.1f} {y:6.1f} {a:6.2f}")


if __name__ == "__main__":
    main()
