"""Point-mass physics held against exact identities and closed forms."""

import numpy as np
import pytest

from reconstruct.physics import drag
from reconstruct.physics.atmosphere import ConstantAtmosphere, StandardAtmosphere
from reconstruct.flight.integrate import integrate
from reconstruct.projectiles.projectile import Projectile
from reconstruct.inputs.shot import Launch, ModelSettings, Shot
from reconstruct.flight.simulate import simulate
from reconstruct.flight.solvers.point_mass import OMEGA_EARTH, PointMass, PointMass2D
from reconstruct.units import GRAIN, INCH
from reconstruct.physics.wind import ConstantWind, LayeredWind


def b308():
    m, d = 175 * GRAIN, 0.308 * INCH
    return Projectile("308", m, d, drag.from_bc(0.243, "G7", m, d))


def test_uniform_wind_is_a_galilean_shift():
    """In a uniform constant wind w, the path is the calm-air path of (v0 - w) plus w t (exact)."""
    p, atm = b308(), ConstantAtmosphere(1.2, 340.0)
    w = np.array([3.0, 0.5, -4.0])
    v0 = np.array([790.0, 15.0, 0.0])
    windy = PointMass(p, atm, ConstantWind(tail=w[0], vertical=w[1], cross=w[2]))
    calm = PointMass(p, atm)
    T = 1.7
    a = integrate(windy, 0.0, np.r_[0, 0, 0, v0][None], T, method="dopri5", rtol=1e-11, atol=1e-11)
    b = integrate(calm, 0.0, np.r_[0, 0, 0, v0 - w][None], T, method="dopri5", rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(a.y[0, :3], b.y[0, :3] + w * T, atol=1e-6)
    np.testing.assert_allclose(a.y[0, 3:], b.y[0, 3:] + w, atol=1e-8)


def test_model_a_equals_model_b_without_wind():
    """Seed 001's (V, theta) formulation and the Cartesian one are the same physics."""
    p, atm = b308(), StandardAtmosphere()
    qe = np.radians(20.0)
    a = integrate(PointMass2D(p, atm), 0.0, np.array([[0, 0, 792.0, qe]]), 5.0, method="dopri5", rtol=1e-11, atol=1e-11)
    b = integrate(PointMass(p, atm), 0.0, np.array([[0, 0, 0, 792 * np.cos(qe), 792 * np.sin(qe), 0]]), 5.0,
                  method="dopri5", rtol=1e-11, atol=1e-11)
    # agreement limited by the adaptive steps straddling the kinks of the tabulated Cd (~1e-8 relative)
    np.testing.assert_allclose(a.y[0, :2], b.y[0, :2], rtol=1e-8, atol=1e-5)
    assert a.y[0, 2] == pytest.approx(np.hypot(b.y[0, 3], b.y[0, 4]), rel=3e-8)


def test_coriolis_horizontal_deflection_closed_form():
    """Near-vacuum flat shot fired north at latitude 45 deg: drift to the right = Omega sin(lat) v t^2."""
    m, d = 175 * GRAIN, 0.308 * INCH
    p = Projectile("vac", m, d, drag.constant(1e-12))
    lat = np.radians(45.0)
    v = 800.0
    model = PointMass(p, ConstantAtmosphere(1.2, 340.0), latitude=lat, azimuth=0.0, gravity=0.0)
    T = 1.0
    s = integrate(model, 0.0, np.array([[0, 0, 0, v, 0, 0]]), T, method="dopri5", rtol=1e-12, atol=1e-12)
    assert s.y[0, 2] == pytest.approx(OMEGA_EARTH * np.sin(lat) * v * T**2, rel=1e-4)
    assert s.y[0, 2] > 0  # northern hemisphere: to the right


def test_coriolis_eotvos_east_is_up():
    m, d = 175 * GRAIN, 0.308 * INCH
    p = Projectile("vac", m, d, drag.constant(1e-12))
    v, T = 800.0, 1.0
    east = PointMass(p, ConstantAtmosphere(1.2, 340.0), latitude=0.0, azimuth=np.pi / 2, gravity=0.0)
    s = integrate(east, 0.0, np.array([[0, 0, 0, v, 0, 0]]), T, method="dopri5", rtol=1e-12, atol=1e-12)
    assert s.y[0, 1] == pytest.approx(OMEGA_EARTH * v * T**2, rel=1e-4)


def test_layered_wind_by_range():
    p, atm = b308(), StandardAtmosphere()
    lw = LayeredWind("range", (0.0, 500.0), ((0, 0, 0.0), (0, 0, 5.0)))
    cw = ConstantWind(cross=5.0)
    shot = lambda w: Shot(p, atm, Launch(792.0, np.radians(1.0)), w, ModelSettings(max_range=1000.0))
    half = simulate(shot(lw)).summary["drift_m"]
    full = simulate(shot(cw)).summary["drift_m"]
    calm = simulate(shot(ConstantWind())).summary["drift_m"]
    assert calm == pytest.approx(0.0, abs=1e-9)
    assert 0.0 < half < full


def test_density_scales_with_drag():
    p = b308()
    base = simulate(Shot(p, ConstantAtmosphere(1.0, 340.0), Launch(792.0, np.radians(1.0)), model=ModelSettings(max_range=800.0)))
    # doubling density is the same as doubling Cd
    dense = simulate(Shot(p, ConstantAtmosphere(2.0, 340.0), Launch(792.0, np.radians(1.0)), model=ModelSettings(max_range=800.0)))
    p2 = p.with_drag(p.drag.scaled(2.0))
    scaled = simulate(Shot(p2, ConstantAtmosphere(1.0, 340.0), Launch(792.0, np.radians(1.0)), model=ModelSettings(max_range=800.0)))
    assert dense.summary["end_y_m"] == pytest.approx(scaled.summary["end_y_m"], abs=1e-6)
    assert dense.summary["end_y_m"] < base.summary["end_y_m"]


def test_vacuum_range_with_simulate():
    m, d = 175 * GRAIN, 0.308 * INCH
    p = Projectile("vac", m, d, drag.constant(1e-15))
    tr = simulate(Shot(p, ConstantAtmosphere(1.2, 340.0), Launch(300.0, np.radians(30.0))))
    assert tr.summary["range_m"] == pytest.approx(300.0**2 * np.sin(np.radians(60)) / 9.80665, rel=1e-8)
    assert tr.summary["apex_m"] == pytest.approx((300 * 0.5) ** 2 / (2 * 9.80665), rel=1e-8)
    assert tr.summary["impact_angle_deg"] == pytest.approx(-30.0, abs=1e-6)


def test_plane_event_wall():
    from reconstruct.flight.shot_path import plane_event
    p, atm = b308(), StandardAtmosphere()
    model = PointMass(p, atm)
    # a wall at 300 m, tilted 30 deg from vertical, facing the shooter
    n = np.array([-np.cos(np.radians(30)), np.sin(np.radians(30)), 0.0])
    ev = plane_event("wall", [300.0, 0.0, 0.0], -n * -1)
    y0 = np.array([[0, 0, 0, 792.0, 5.0, 0]])
    s = integrate(model, 0.0, y0, 3.0, method="rk4", dt=0.002, events=[ev])
    hit = s.y[0, :3]
    assert s.status[0] == 1
    assert abs((hit - [300.0, 0, 0]) @ n) < 1e-9


def test_profile_wind_from_radiosonde(tmp_path):
    from pathlib import Path
    from reconstruct.inputs.shot import load_shot
    csv = Path(__file__).resolve().parent.parent / "cases" / "data" / "radiosonde_example.csv"
    f = tmp_path / "s.toml"
    f.write_text(f'bullet = "B2"\n[launch]\nmuzzle_velocity = "2800 ft/s"\nquadrant_elevation = "30 deg"\nazimuth = "55 deg"\n'
                 f'[atmosphere]\nmodel = "profile"\nprofile = "{csv}"\n')
    shot = load_shot(f)
    # wind from 235 deg blows toward 55 deg: a tailwind for a shot fired at azimuth 55 deg
    w = shot.wind.velocity(np.array([[0.0, 0.0, 0.0]]))[0]
    assert w[0] == pytest.approx(3.0, abs=1e-9) and abs(w[2]) < 1e-9
