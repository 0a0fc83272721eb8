"""The compiled RK4 point-mass engine against the numpy integrator at tight tolerance."""

import numpy as np
import pytest

from reconstruct.projectiles import bullets
from reconstruct.physics.atmosphere import StandardAtmosphere, StationAtmosphere
from reconstruct.flight.integrate import Event, integrate
from reconstruct.flight.shot_path import muzzle_state
from reconstruct.flight.solvers import point_mass_fast as fast
from reconstruct.flight.solvers.point_mass import PointMass
from reconstruct.physics.wind import ConstantWind

pytestmark = pytest.mark.skipif(not fast.available(), reason="numba not installed")


def reference(p, atm, y0, X, wind=(0.0, 0.0, 0.0)):
    model = PointMass(p, atm, ConstantWind(tail=wind[0], vertical=wind[1], cross=wind[2]))
    ev = [Event(f"x{x}", lambda t, y, i, x=x: y[:, 0] - x, direction=1) for x in X]
    sol = integrate(model, 0.0, y0, 10.0, method="dopri5", rtol=1e-11, atol=1e-11, max_step=0.005,
                    events=ev + [Event("end", lambda t, y, i: y[:, 0] - X[-1] - 1, terminal=True, direction=1)])
    return np.stack([sol.events[f"x{x}"].y for x in X], 1), np.stack([sol.events[f"x{x}"].t for x in X], 1)


@pytest.mark.parametrize("qe_deg", [0.0, 1.5])
def test_fast_engine_matches_tight_reference(qe_deg):
    p = bullets.load("litz-308-175-smk-g7")
    atm = StandardAtmosphere()
    y0 = muzzle_state(792.48, np.radians(qe_deg), 3)
    y0[1, 3:] *= 0.97
    y0[2, 5] = 2.0
    X = [500.0, 1000.0]
    ref_y, ref_t = reference(p, atm, y0, X)
    t, y = fast.crossings(p, atm, y0, X, dt=0.015)
    # targets of issue 2: drop at 1000 m within 0.1 mm; velocity within 1 mm/s
    np.testing.assert_allclose(y[:, :, 1], ref_y[:, :, 1], atol=1e-4)
    np.testing.assert_allclose(y[:, :, 2], ref_y[:, :, 2], atol=1e-4)
    np.testing.assert_allclose(y[:, :, 3:], ref_y[:, :, 3:], atol=1e-3)
    np.testing.assert_allclose(t, ref_t, atol=1e-6)


def test_fast_engine_wind_and_station_atmosphere():
    # a single-BC bullet: a banded BC has steps in Cd that no fixed-step method crosses at 4th order
    p = bullets.load("litz-308-175-smk-g7")
    atm = StationAtmosphere(1500.0, 84000.0, 278.15, 60.0)
    y0 = muzzle_state(853.0, np.radians(3.0), 2)
    wind = (2.0, 0.0, -3.0)
    ref_y, _ = reference(p, atm, y0, [300.0, 900.0], wind)
    t, y = fast.crossings(p, atm, y0, [300.0, 900.0], dt=0.01, wind=wind)
    np.testing.assert_allclose(y[..., :3], ref_y[..., :3], atol=2e-4)


def test_parallel_kernel_agrees_with_serial():
    """Batches above 128 run on the parallel (fastmath) kernel: the same answers to far below a micrometre."""
    p = bullets.load("litz-308-175-smk-g7")
    atm = StandardAtmosphere()
    y0 = muzzle_state(np.linspace(760.0, 820.0, 300), np.radians(0.8), 300)
    t_par, y_par = fast.crossings(p, atm, y0, [500.0, 1000.0], dt=0.015)
    t_ser, y_ser = fast.crossings(p, atm, y0[:100], [500.0, 1000.0], dt=0.015)
    np.testing.assert_allclose(y_par[:100], y_ser, atol=1e-7)
    np.testing.assert_allclose(t_par[:100], t_ser, atol=1e-10)
