"""6-DOF rigid body: point-mass limit, torque-free conservation, McCoy linear theory, Example 9.1, spin drift, seed 003."""

import math
from dataclasses import replace

import numpy as np
import pytest

from reconstruct.physics import aero as aeromod
from reconstruct.projectiles import bullets
from reconstruct.physics import drag
from reconstruct.physics import stability as st
from reconstruct.physics.atmosphere import StandardAtmosphere
from reconstruct.inputs.shot import Launch, ModelSettings, Shot
from reconstruct.flight.simulate import simulate
from reconstruct.flight.solvers import six_dof as S
from reconstruct.flight.solvers.mpm import litz_spin_drift, simulate_mpm

AERO = aeromod.mccoy_308_168()
V0 = 2600 * 0.3048


def _shot(qe_deg=0.6, ranges=None, max_range=None, twist=0.3048, **model):
    proj = bullets.load("mccoy-308-168-sierra-m852")
    proj = replace(proj.with_drag(drag.from_table(*AERO.tables["CD0"], interpolation="linear")),
                   diameter=AERO.diameter, twist=twist)
    return Shot(proj, StandardAtmosphere(), Launch(V0, math.radians(qe_deg), muzzle_height=50.0),
                model=ModelSettings(ranges=ranges, max_range=max_range, **model))


def test_zero_yaw_drag_only_reduces_to_point_mass():
    """No lift, Magnus or moments, zero yaw: the 6-DOF CG motion is the point-mass one (same CD0).
    Stated tolerance: 1 mm in position at 300-900 m (RK4 at the 6-DOF step vs DOPRI5 at rtol 1e-9)."""
    shot = _shot(ranges=(300.0, 600.0, 900.0))
    tr = S.simulate_6dof(shot, AERO.with_only(("CD0",)))
    pm = simulate(shot)
    np.testing.assert_allclose(tr.pos, pm.pos, atol=1e-3)
    np.testing.assert_allclose(tr.t, pm.t, atol=1e-6)   # 1 us in time of flight
    # with the full set the 6-DOF differs by the lift on the yaw of repose (spin drift), not by noise
    full = S.simulate_6dof(shot, AERO)
    assert full.pos[-1, 2] - pm.pos[-1, 2] > 0.1


def _angular_momentum(aero, ys):
    rhs = S.SixDof(aero, 0.01, S.Environment.from_shot_parts(StandardAtmosphere(), gravity=0.0))
    xb, jb, kb = rhs.kinematics(ys)
    return aero.ix * ys[:, 9:10] * xb + aero.iy * (ys[:, 10:11] * jb + ys[:, 11:12] * kb)


@pytest.mark.parametrize("engine", ["numpy", "numba"])
def test_torque_free_conserves_spin_and_angular_momentum(engine):
    """Vacuum, no aerodynamics: H = Ix p x_b + Iy w_t is constant in inertial axes, p is constant.
    The axis starts 30 deg up with large transverse rates, so the tan(theta) frame terms matter."""
    bare = aeromod.AeroSet("vacuum", AERO.diameter, AERO.ix, AERO.iy, tables={})
    env = S.Environment.from_shot_parts(StandardAtmosphere(), gravity=9.80665)
    y0 = S.initial_state(800.0, math.radians(30.0), 3000.0, (0.02, -0.01), (40.0, -30.0))
    r = S.SixDofRun(bare, 0.01, env, y0, 2e-5, 0.05, 0.0, 1e9)
    st_, ev, dense, t_end, y_end, rhs, ts, ys = S.run(r, engine)
    H = _angular_momentum(bare, ys)
    assert np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]) < 1e-9
    np.testing.assert_allclose(ys[:, 9], 3000.0, rtol=1e-12)
    # the axis really moved (a frozen attitude would pass the checks above trivially)
    assert np.ptp(ys[:, 7]) > 0.01 and np.ptp(ys[:, 8]) > 0.01


def test_numba_and_numpy_engines_agree():
    shot = _shot(ranges=(50.0, 150.0))
    a = S.simulate_6dof(shot, AERO, muzzle_yaw_rate=(25.0, 5.0), engine="numba")
    b = S.simulate_6dof(shot, AERO, muzzle_yaw_rate=(25.0, 5.0), engine="numpy")
    np.testing.assert_allclose(a.pos, b.pos, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(a.extra["alpha_total_deg"], b.extra["alpha_total_deg"], rtol=1e-8)


def test_epicyclic_motion_matches_mccoy_linear_theory():
    """Constant coefficients at Mach 2.3, no drag, no gravity: fit K_F e^{(l_F + i w_F) t} + K_S e^{(l_S + i w_S) t}
    to the 6-DOF yaw and compare with McCoy's linear theory (frequencies 1 %, damping rates 8 %).
    This fixes the signs of the overturning, damping, lift and Magnus-moment terms."""
    from scipy.optimize import least_squares
    mach = 2.3
    a = AERO.constant_at(mach).with_coeff("CD0", [0], [0.0]).with_coeff("CD_delta2", [0], [0.0]) \
        .with_coeff("CM_alpha2", [0], [0.0])
    env = S.Environment.from_shot_parts(StandardAtmosphere(), gravity=0.0)
    m, V, p = 0.010886, mach * 340.294, st.spin_rate(V0, 0.3048)
    lt = st.linear_theory(a, mach, 1.225, V, p, m)
    r = S.SixDofRun(a, m, env, S.initial_state(V, 0.0, p, (0.0, 0.0), (25.0, 0.0)), 2e-5, 0.08, 0.0, 1e9)
    _, _, _, _, _, rhs, ts, ys = S.run(r, "auto")
    ex = S.extras(rhs, ys)
    xi = np.radians(ex["alpha_deg"]) + 1j * np.radians(ex["beta_deg"])

    def res(q):
        mdl = (q[0] + 1j * q[1]) * np.exp((q[4] + 1j * q[5]) * ts) + (q[2] + 1j * q[3]) * np.exp((q[6] + 1j * q[7]) * ts)
        return np.concatenate([(mdl - xi).real, (mdl - xi).imag])

    fit = min((least_squares(res, [0.01, 0, -0.01, 0, 0, s * lt.omega_f, 0, s * lt.omega_s]) for s in (1, -1)),
              key=lambda f: f.cost)
    q = fit.x
    assert abs(q[5]) == pytest.approx(lt.omega_f, rel=0.01)
    assert abs(q[7]) == pytest.approx(lt.omega_s, rel=0.01)
    assert q[4] == pytest.approx(lt.damp_f, rel=0.08)
    assert q[6] == pytest.approx(lt.damp_s, rel=0.08)


def test_mccoy_example_9_1_first_maximum_yaw_and_sg():
    """Published (mccoy_published_checks.csv): muzzle Sg 1.70, first maximum yaw ~2.0 deg after a 25 rad/s muzzle
    yaw rate with zero muzzle yaw. Tolerance 0.1 deg. Also the 180-200 yd amplitude ~1.75 deg (Fig. 9.3, read
    from a figure: 0.15 deg)."""
    shot = _shot(max_range=190 * 0.9144)
    tr = S.simulate_6dof(shot, AERO, muzzle_yaw_rate=(25.0, 0.0))
    assert tr.summary["sg_muzzle"] == pytest.approx(1.70, abs=0.01)
    assert tr.summary["first_max_yaw_deg"] == pytest.approx(2.0, abs=0.1)
    x = tr.pos[:, 0]
    amp = tr.extra["alpha_total_deg"][(x > 180 * 0.9144) & (x < 190 * 0.9144)].max()
    assert amp == pytest.approx(1.75, abs=0.15)
    assert tr.summary["spin_end_rps"] < tr.summary["spin_muzzle_rps"]      # Clp spin decay


def test_step_study_fast_mode_resolved():
    shot = _shot(max_range=300.0)
    coarse = S.simulate_6dof(shot, AERO, muzzle_yaw_rate=(25.0, 0.0), steps_per_cycle=20)
    fine = S.simulate_6dof(shot, AERO, muzzle_yaw_rate=(25.0, 0.0), steps_per_cycle=80)
    assert coarse.summary["first_max_yaw_deg"] == pytest.approx(fine.summary["first_max_yaw_deg"], abs=0.01)
    assert abs(coarse.summary["end_y_m"] - fine.summary["end_y_m"]) < 1e-3
    assert abs(coarse.summary["drift_m"] - fine.summary["drift_m"]) < 1e-4


def test_spin_drift_6dof_mpm_litz():
    """Stated tolerances: 6-DOF vs MPM 5 % (300-1000 m), 6-DOF vs Litz 35 %; right-hand twist drifts right (+z)."""
    rg = (300.0, 600.0, 1000.0)
    six = S.simulate_6dof(_shot(ranges=rg), AERO)
    mpm = simulate_mpm(_shot(ranges=rg), AERO)
    assert np.all(six.pos[:, 2] > 0)
    np.testing.assert_allclose(six.pos[:, 2], mpm.pos[:, 2], rtol=0.05)
    sg = st.miller_sg_for(_shot().projectile, V0, StandardAtmosphere())
    np.testing.assert_allclose(six.pos[:, 2], litz_spin_drift(sg, six.t), rtol=0.35)
    left = S.simulate_6dof(_shot(ranges=rg, twist=-0.3048), AERO)
    np.testing.assert_allclose(left.pos[:, 2], -six.pos[:, 2], rtol=0.02)


def test_seed003_comparison_rows():
    from reconstruct.validation import validation_seed003 as v
    rows = v.compare(elevations=(1,), models=("6dof", "point-mass"))
    by = {(r.quantity, r.model): r for r in rows}
    mass = by[("Table 1: total mass", "data")]
    assert mass.paper / mass.ours > 30                   # the paper's 0.385 kg is not the bullet
    rng = by[("QE 1 deg: range_m", "6dof")]
    assert rng.ours == pytest.approx(rng.paper, rel=0.03)   # "almost 1 km"
    assert rng.diff == pytest.approx(rng.ours - rng.paper)
    assert by[("QE 1 deg: apex_m", "6dof")].ours == pytest.approx(6.0, abs=0.5)
    assert by[("QE 1 deg: impact_velocity_mps", "6dof")].ours == pytest.approx(300.0, rel=0.02)
    assert ("QE 1 deg: roll_rate_end", "point-mass") not in by   # the point mass has no spin to compare


@pytest.mark.slow
def test_seed003_all_elevations_point_mass_like():
    from reconstruct.validation import validation_seed003 as v
    rows = v.compare(models=("mpm",))
    for r in rows:
        if r.model == "mpm" and ("range_m" in r.quantity or "apex_m" in r.quantity):
            assert r.ours == pytest.approx(r.paper, rel=0.04), r
