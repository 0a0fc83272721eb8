"""The batched integrator against closed forms and scipy's solve_ivp at tight tolerance."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from reconstruct.physics import drag
from reconstruct.physics.atmosphere import ConstantAtmosphere, StandardAtmosphere
from reconstruct.flight.integrate import Event, integrate
from reconstruct.projectiles.projectile import Projectile
from reconstruct.flight.solvers.point_mass import PointMass
from reconstruct.units import GRAIN, INCH

G = 9.80665


def bullet_308_175():
    m, d = 175 * GRAIN, 0.308 * INCH
    return Projectile("308 175 gr", m, d, drag.from_bc(0.243, "G7", m, d))


def vacuum(t, y, idx):
    d = np.empty_like(y)
    d[:, :3] = y[:, 3:]
    d[:, 3:] = 0.0
    d[:, 4] = -G
    return d


@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_vacuum_closed_form_batch(method):
    qe = np.radians([5.0, 30.0, 45.0, 60.0])
    v0 = 300.0
    y0 = np.zeros((4, 6))
    y0[:, 3], y0[:, 4] = v0 * np.cos(qe), v0 * np.sin(qe)
    ev = [Event("ground", lambda t, y, i: y[:, 1], terminal=True, direction=-1),
          Event("apex", lambda t, y, i: y[:, 4], direction=-1)]
    sol = integrate(vacuum, 0.0, y0, 200.0, method=method, dt=0.05, max_step=1.0, events=ev)
    np.testing.assert_allclose(sol.t, 2 * v0 * np.sin(qe) / G, rtol=1e-10)
    np.testing.assert_allclose(sol.y[:, 0], v0**2 * np.sin(2 * qe) / G, rtol=1e-10)
    np.testing.assert_allclose(sol.events["apex"].y[:, 1], (v0 * np.sin(qe)) ** 2 / (2 * G), rtol=1e-10)
    assert np.all(sol.status == 1)


def _scipy_reference(model, y0, t_end):
    """solve_ivp (DOP853, rtol = atol = 1e-12) of one path (y0 (6,)), or of n paths as one system (y0 (n, 6): one
    solve instead of n, the states side by side in ``r.y``, (6 n, steps))."""
    y0 = np.asarray(y0, float)
    n = 1 if y0.ndim == 1 else y0.shape[0]
    idx = np.arange(n)
    f = lambda t, y: model(np.full(n, t), y.reshape(n, 6), idx).reshape(-1)
    r = solve_ivp(f, (0.0, t_end), y0.reshape(-1), method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    return r


ATMOSPHERES = {"standard": StandardAtmosphere, "constant": lambda: ConstantAtmosphere(1.225, 340.294)}


@pytest.fixture(scope="session")
def reference():
    """solve_ivp paths of the .308 175 gr point mass, each computed once per session: the tight-tolerance reference
    is the slow part of these tests, and the parametrisations share theirs. ``reference(atmosphere, y0, t_end)``."""
    cache = {}

    def get(atmosphere: str, y0, t_end: float):
        y0 = np.asarray(y0, float)
        key = (atmosphere, tuple(y0.reshape(-1)), y0.shape, float(t_end))
        if key not in cache:
            model = PointMass(bullet_308_175(), ATMOSPHERES[atmosphere]())
            cache[key] = _scipy_reference(model, y0, t_end)
        return cache[key]
    return get


@pytest.mark.parametrize("method,kw,tol", [("rk4", {"dt": 0.002}, 2e-5), ("dopri5", {"rtol": 1e-10, "atol": 1e-10, "max_step": 0.02}, 2e-5)])
def test_point_mass_against_solve_ivp(method, kw, tol, reference):
    p = bullet_308_175()
    model = PointMass(p, StandardAtmosphere())
    qe = np.radians([0.5, 2.0, 10.0])
    y0 = np.zeros((3, 6))
    y0[:, 3], y0[:, 4] = 792.5 * np.cos(qe), 792.5 * np.sin(qe)
    sol = integrate(model, 0.0, y0, 3.0, method=method, **kw)
    ref = reference("standard", y0, 3.0).y[:, -1].reshape(3, 6)
    for i in range(3):
        np.testing.assert_allclose(sol.y[i, :3], ref[i, :3], atol=tol * 10, rtol=0)   # metres
        np.testing.assert_allclose(sol.y[i, 3:], ref[i, 3:], atol=tol * 10, rtol=0)   # m/s


def test_rk4_error_shrinks_fourth_order(reference):
    """Halving the step divides the RK4 error by about 16 (the method is what it claims)."""
    p = bullet_308_175()
    model = PointMass(p, ATMOSPHERES["constant"]())
    y0 = np.array([[0, 0, 0, 792.5, 10.0, 0]])
    ref = reference("constant", y0[0], 2.0).y[:, -1]
    errs = []
    for dt in (0.1, 0.05):
        s = integrate(model, 0.0, y0, 2.0, method="rk4", dt=dt)
        errs.append(np.abs(s.y[0, 1] - ref[1]))
    assert 8 < errs[0] / errs[1] < 32


def test_backward_retraces_forward_within_1mm_over_1000m():
    p = bullet_308_175()
    model = PointMass(p, StandardAtmosphere())
    y0 = np.array([[0, 0, 0, 792.5 * np.cos(0.01), 792.5 * np.sin(0.01), 0.0]])
    ev = [Event("x1000", lambda t, y, i: y[:, 0] - 1000.0, terminal=True, direction=1)]
    fwd = integrate(model, 0.0, y0, 10.0, method="rk4", dt=0.004, events=ev)
    assert fwd.status[0] == 1
    back = integrate(model, fwd.t, fwd.y, 0.0, method="rk4", dt=0.004)
    miss = np.linalg.norm(back.y[0, :3] - y0[0, :3])
    assert miss < 1e-3, miss
    assert abs(back.y[0, 3] - y0[0, 3]) < 1e-3


def test_dense_output_matches_solve_ivp_between_steps(reference):
    p = bullet_308_175()
    model = PointMass(p, StandardAtmosphere())
    y0 = np.array([[0, 0, 0, 792.5, 20.0, 0.0]])
    sol = integrate(model, 0.0, y0, 1.5, method="dopri5", rtol=1e-10, atol=1e-10, max_step=0.2, record=True)
    ref = reference("standard", y0[0], 1.5)
    times = np.linspace(0.013, 1.49, 37)
    got = sol.sample(0, times)
    np.testing.assert_allclose(got, ref.sol(times).T, atol=1e-6)


def test_events_range_and_mach_one(reference):
    p = bullet_308_175()
    atm = StandardAtmosphere()
    model = PointMass(p, atm)
    y0 = np.array([[0, 0, 0, 792.5 * np.cos(0.02), 792.5 * np.sin(0.02), 0]])
    ev = [Event("x500", lambda t, y, i: y[:, 0] - 500.0, direction=1),
          Event("mach1", lambda t, y, i: model.mach(y, i) - 1.0, direction=-1)]
    sol = integrate(model, 0.0, y0, 4.0, method="rk4", dt=0.01, events=ev)
    assert abs(sol.events["x500"].y[0, 0] - 500.0) < 1e-6
    assert abs(model.mach(sol.events["mach1"].y[:1], np.array([0]))[0] - 1.0) < 1e-6
    ref = reference("standard", y0[0], sol.events["x500"].t[0])
    np.testing.assert_allclose(sol.events["x500"].y[0], ref.y[:, -1], atol=1e-4)


def test_level_event_not_triggered_at_start():
    """A path that starts on the plane (muzzle at height 0) must not 'land' at t = 0."""
    y0 = np.array([[0, 0, 0, 100.0, 0.0, 0]])
    ev = [Event("level", lambda t, y, i: y[:, 1], terminal=True, direction=-1)]
    sol = integrate(vacuum, 0.0, y0, 1.0, method="rk4", dt=0.01, events=ev)
    assert sol.status[0] == 0 and np.isnan(sol.events["level"].t[0])
