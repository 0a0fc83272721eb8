"""One environment and one point-mass derivative (issue 10, item 2): the compiled kernels' derivative held against the
reference PointMass, the per-trajectory parameters against what they stand for, and the one Environment."""

import math

import numpy as np
import pytest

from reconstruct.constants import G0
from reconstruct.flight.solvers import point_mass_fast as fast
from reconstruct.flight.solvers import six_dof
from reconstruct.flight.solvers.point_mass import PointMass
from reconstruct.inputs import scene
from reconstruct.physics.atmosphere import ConstantAtmosphere, StandardAtmosphere
from reconstruct.physics.environment import Environment, earth_rotation_shot_frame
from reconstruct.physics.wind import ConstantWind, LayeredWind, ProfileWind
from reconstruct.projectiles.bullets import load

RNG = np.random.default_rng(20261216)


def _states(n, heights):
    """n states with speeds 150-1100 m/s in varied directions at the given heights (m above the muzzle)."""
    y = np.zeros((n, 6))
    y[:, 0] = RNG.uniform(0.0, 2000.0, n)
    y[:, 1] = heights
    y[:, 2] = RNG.uniform(-30.0, 30.0, n)
    speed = RNG.uniform(150.0, 1100.0, n)
    el, az = RNG.uniform(-0.6, 0.6, n), RNG.uniform(-0.2, 0.2, n)
    y[:, 3] = speed * np.cos(el) * np.cos(az)
    y[:, 4] = speed * np.sin(el)
    y[:, 5] = speed * np.cos(el) * np.sin(az)
    return y


@pytest.mark.skipif(not fast.available(), reason="numba not installed")
@pytest.mark.parametrize("wind", [(0.0, 0.0, 0.0), (3.0, -0.5, 4.0), (-6.0, 0.0, -2.5)])
def test_compiled_derivative_equals_the_reference_one(wind):
    """Same state, same parameters: the kernels' derivative is PointMass's. A constant atmosphere makes the kernels'
    height table exact, so what is compared is the physics (drag on v - w, Cd(M), gravity), not the table."""
    p = load("litz-308-175-smk-g7")
    atm = ConstantAtmosphere(1.1, 331.0, altitude_m=850.0)
    y = _states(200, RNG.uniform(-50.0, 3000.0, 200))
    ref = PointMass(p, atm, ConstantWind(*wind), 9.79)(0.0, y, np.arange(200))
    got = fast.derivative(p, atm, y, wind=(wind[0], wind[1], wind[2]), gravity=9.79)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


@pytest.mark.skipif(not fast.available(), reason="numba not installed")
def test_compiled_derivative_on_the_height_table_nodes_of_a_standard_atmosphere():
    """On the nodes of the kernels' 5 m height table the standard atmosphere is read exactly too."""
    p = load("litz-308-175-smk-g7")
    atm = StandardAtmosphere(0.0)
    heights = fast.ALT_STEP * RNG.integers(0, 600, 300)
    y = _states(300, heights)
    ref = PointMass(p, atm, ConstantWind(1.5, 0.0, -2.0))(0.0, y, np.arange(300))
    got = fast.derivative(p, atm, y, wind=(1.5, 0.0, -2.0))
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)
    # and the comparison can fail: another gravity is seen
    assert not np.allclose(fast.derivative(p, atm, y, wind=(1.5, 0.0, -2.0), gravity=G0 + 1e-6)[:, 4], ref[:, 4],
                           rtol=1e-12, atol=1e-12)


def test_density_and_sound_scales_are_the_air_changed():
    """The firing table's perturbations as parameters: density_scale multiplies the density, sound_scale the speed of
    sound, at every height, per trajectory."""
    p = load("litz-308-175-smk-g7")
    y = _states(4, RNG.uniform(0.0, 500.0, 4))
    dens, snd = np.array([1.0, 1.01, 0.99, 1.0]), np.array([1.0, 1.0, 1.0, math.sqrt(289.15 / 288.15)])
    got = PointMass(p, ConstantAtmosphere(1.2, 340.0), density_scale=dens, sound_scale=snd)(0.0, y, np.arange(4))
    for j in range(4):
        one = PointMass(p, ConstantAtmosphere(1.2 * dens[j], 340.0 * snd[j]))(0.0, y[j:j + 1], np.zeros(1, int))
        np.testing.assert_allclose(got[j], one[0], rtol=1e-15, atol=0)


def test_mach_tilt_multiplies_the_drag_by_its_factor():
    """mach_tilt c1: Cd x max(1 + c1 (M - M_ref), 0.05), per trajectory; the floor holds for a steep negative slope."""
    p = load("litz-308-175-smk-g7")
    atm = ConstantAtmosphere(1.2, 340.0)
    y = _states(3, np.zeros(3))
    c1 = np.array([0.0, 0.2, -5.0])
    base = PointMass(p, atm, gravity=0.0)(0.0, y, np.arange(3))
    tilted = PointMass(p, atm, gravity=0.0, mach_tilt=c1, mach_ref=1.5)(0.0, y, np.arange(3))
    mach = np.linalg.norm(y[:, 3:6], axis=1) / 340.0
    factor = np.maximum(1.0 + c1 * (mach - 1.5), 0.05)
    np.testing.assert_allclose(tilted[:, 3:6], base[:, 3:6] * factor[:, None], rtol=1e-14)


def test_earth_rotation_per_trajectory_is_each_rows_coriolis():
    """Rows with their own azimuths of fire and latitudes give each row the derivative of its own environment."""
    p = load("litz-308-175-smk-g7")
    atm = StandardAtmosphere(300.0)
    lat, az = np.radians([47.0, -33.0, 10.0]), np.radians([0.0, 90.0, 250.0])
    om = np.stack([earth_rotation_shot_frame(a, b) for a, b in zip(lat, az, strict=True)])
    y = _states(3, np.array([10.0, 200.0, 900.0]))
    rows = PointMass(p, atm, earth_rotation=om)(0.0, y, np.arange(3))
    for j in range(3):
        own = PointMass.in_environment(p, Environment(atm, latitude=lat[j], azimuth=az[j]))
        np.testing.assert_array_equal(rows[j], own(0.0, y[j:j + 1], np.zeros(1, int))[0])
    assert np.abs(rows - PointMass(p, atm)(0.0, y, np.arange(3))).max() > 1e-4   # Coriolis is there


def test_the_inverse_calls_build_the_same_model_as_an_environment():
    """PointMass(projectile, atmosphere, None, wind_offset=, drag_scale=, latitude=, azimuth=) (the inverse's call)
    and PointMass.in_environment give the same derivative."""
    p = load("litz-308-175-smk-g7")
    atm = StandardAtmosphere(120.0)
    y = _states(5, RNG.uniform(0.0, 100.0, 5))
    woff, ds = RNG.normal(0.0, 3.0, (5, 3)), RNG.uniform(0.9, 1.1, 5)
    a = PointMass(p, atm, None, wind_offset=woff, drag_scale=ds, latitude=0.7, azimuth=1.2)(0.0, y, np.arange(5))
    env = Environment(atm, None, G0, 0.7, 1.2)
    b = PointMass.in_environment(p, env, wind_offset=woff, drag_scale=ds)(0.0, y, np.arange(5))
    np.testing.assert_array_equal(a, b)


def test_environment_tables_for_the_compiled_engines():
    atm = StandardAtmosphere(500.0)
    env = Environment.from_shot_parts(atm, LayeredWind("height", (0.0, 100.0), ((1, 0, 0), (2, 0, 3))), 9.8,
                                      latitude=0.5, azimuth=0.3, z_span=(-100.0, 1000.0), dz=5.0)
    assert env.z0 == -100.0 and env.dz == 5.0 and env.rho.size == 221
    rho, a = atm.density_and_sound_speed(500.0 + env.z0 + 5.0 * np.arange(221))
    np.testing.assert_array_equal(env.rho, rho)
    np.testing.assert_array_equal(env.a, a)
    assert env.wind_kind == 2 and env.wind_vecs.tolist() == [[1, 0, 0], [2, 0, 3]]
    np.testing.assert_array_equal(env.omega, earth_rotation_shot_frame(0.5, 0.3))
    assert env.coriolis and env.gravity == 9.8
    assert six_dof.Environment is Environment   # the 6-DOF takes the same environment


def test_a_measured_wind_profile_flies_with_the_point_mass_but_the_6dof_refuses_it():
    prof = ProfileWind((0.0, 500.0), ((0.0, 0.0, 1.0), (0.0, 0.0, 5.0)))
    env = Environment(StandardAtmosphere(), prof)   # the point mass reads the field directly
    u = env.air_velocity(np.array([[0, 250.0, 0, 800.0, 0, 0]]))
    np.testing.assert_allclose(u, [[800.0, 0.0, -3.0]])
    with pytest.raises(ValueError, match="not supported"):
        Environment.from_shot_parts(StandardAtmosphere(), prof)


def test_the_case_wind_is_a_prior_not_a_field():
    """scene.WindPrior (speed and direction with their uncertainty, ENU, for the inverse's samples) is not a wind field
    (reconstruct.physics.wind: shot frame, a velocity at each position)."""
    w = scene.parse_wind_prior({"speed": "4 m/s", "from": "270 deg", "speed_sigma": "1 m/s"}, "case.toml")
    assert isinstance(w, scene.WindPrior) and not w.calm
    s = w.sample_enu(np.random.default_rng(0), 2000)
    assert s.shape == (2000, 3) and s[:, 0].mean() == pytest.approx(4.0, abs=0.1)   # from the west: toward east
    assert scene.parse_wind_prior(None, "case.toml").calm
