"""Flat fire: the analytic constant-Cd solution against the numerical flat-fire ODE, and limits."""

import numpy as np
import pytest

from reconstruct.physics import drag
from reconstruct.physics.atmosphere import ConstantAtmosphere
from reconstruct.flight.integrate import Event, integrate
from reconstruct.projectiles.projectile import Projectile
from reconstruct.inputs.shot import Launch, ModelSettings, Shot
from reconstruct.flight.simulate import flat_fire_departure, simulate
from reconstruct.flight.solvers.flat_fire import FlatFire, FlatFireAnalytic
from reconstruct.units import FT, GRAIN, INCH
from reconstruct.physics.wind import ConstantWind

RHO = 1.2034
CD = 0.16


def bullet():
    m, d = 150 * GRAIN, 0.308 * INCH
    return Projectile("150 gr", m, d, drag.constant(CD))


def numeric_at(X, qe, wind=None):
    p = bullet()
    model = FlatFire(p, ConstantAtmosphere(RHO, 340.0), wind)
    v0 = 2800 * FT
    y0 = np.zeros((len(X), 6))
    y0[:, 3], y0[:, 4] = v0 * np.cos(qe), v0 * np.sin(qe)
    targets = np.asarray(X)
    ev = [Event("x", lambda t, y, i: y[:, 0] - targets[i], terminal=True, direction=1)]
    sol = integrate(model, 0.0, y0, 30.0, method="dopri5", rtol=1e-11, atol=1e-11, events=ev)
    return sol


@pytest.mark.parametrize("qe_deg", [0.05, 0.2, 1.0])
def test_analytic_matches_numerical_flat_fire(qe_deg):
    qe = np.radians(qe_deg)
    X = np.array([100.0, 400.0, 800.0, 1500.0])
    sol = numeric_at(X, qe)
    ff = FlatFireAnalytic.for_shot(bullet(), RHO, CD, 2800 * FT, qe)
    t, y, z, vx, tan_phi = ff.at(X)
    np.testing.assert_allclose(sol.t, t, rtol=1e-8)
    np.testing.assert_allclose(sol.y[:, 1], y, atol=1e-6)
    np.testing.assert_allclose(sol.y[:, 3], vx, rtol=1e-8)
    np.testing.assert_allclose(sol.y[:, 4] / sol.y[:, 3], tan_phi, atol=1e-9)


def test_crosswind_lag_formula_is_exact_for_flat_fire():
    X = np.array([300.0, 900.0])
    wz = 10 * FT
    sol = numeric_at(X, np.radians(0.2), ConstantWind(cross=wz))
    ff = FlatFireAnalytic.for_shot(bullet(), RHO, CD, 2800 * FT, np.radians(0.2), crosswind=wz)
    t, y, z, *_ = ff.at(X)
    np.testing.assert_allclose(sol.y[:, 2], z, rtol=1e-7)
    assert np.all(z > 0)  # blows toward +z, bullet drifts toward +z


def test_vacuum_limit():
    ff = FlatFireAnalytic(k=1e-12, vx0=800.0, tan_phi0=0.01)
    X = np.array([10.0, 500.0])
    t, y, *_ = ff.at(X)
    np.testing.assert_allclose(t, X / 800.0, rtol=1e-8)
    np.testing.assert_allclose(y, X * 0.01 - 9.80665 * X**2 / (2 * 800.0**2), rtol=1e-7)


def test_flat_fire_departs_from_point_mass_at_long_range():
    p = bullet()
    shot = Shot(p, ConstantAtmosphere(RHO, 340.0), Launch(2800 * FT, np.radians(0.2)), model=ModelSettings(max_range=3000.0))
    dep = flat_fire_departure(shot, tolerance_m=0.01, step_m=25.0)
    assert dep is not None and 100.0 < dep < 3000.0
    tight = flat_fire_departure(shot, tolerance_m=0.001, step_m=25.0)
    assert tight <= dep


def test_simulate_analytic_solver_range():
    p = bullet()
    shot = Shot(p, ConstantAtmosphere(RHO, 340.0), Launch(2800 * FT, np.radians(0.2)),
                model=ModelSettings(solver="flat-fire-analytic"))
    tr = simulate(shot)
    num = simulate(Shot(p, ConstantAtmosphere(RHO, 340.0), Launch(2800 * FT, np.radians(0.2)),
                        model=ModelSettings(solver="flat-fire")))
    assert tr.summary["range_m"] == pytest.approx(num.summary["range_m"], rel=1e-6)
    assert tr.summary["apex_m"] == pytest.approx(num.summary["apex_m"], rel=1e-5)
