"""Seed 000's 122 mm rocket: motor, mass properties, rocket 6-DOF with a thrust phase."""

import math

import numpy as np
import pytest

from reconstruct.physics.atmosphere import ConstantAtmosphere, StandardAtmosphere
from reconstruct.errors import InputError
from reconstruct.physics.motor import Motor, motor_from_table
from reconstruct.projectiles.bullets import seed000_rocket
from reconstruct.projectiles.rocket import Factors
from reconstruct.flight.solvers.six_dof import Environment, run_rocket_batch

TABLE4_SIM_VBO = {45.6: 662.67, 25.3: 669.6, 28.7: 668.0}


@pytest.fixture(scope="module")
def rk():
    return seed000_rocket()


def env_for(atm, gravity=9.80665):
    return Environment.from_shot_parts(atm, None, gravity, z_span=(-1000.0, 40000.0), dz=5.0)


def test_motor_mean_thrust_and_tabulated_impulse():
    m = Motor.from_mean(17600.0, 2.3, 20.5)
    assert m.total_impulse == pytest.approx(17600 * 2.3)
    assert float(m.burnt_fraction(1.15)) == pytest.approx(0.5)
    assert float(m.mass_flow(1.0)) == pytest.approx(20.5 / 2.3)
    assert float(m.thrust_at(2.31)) == 0.0
    # a triangular curve: exact impulse against a fine numerical integral
    tri = Motor(np.array([0.0, 0.5, 2.0]), np.array([0.0, 30000.0, 0.0]), 20.0)
    tt = np.linspace(0, 2.0, 200001)
    num = np.cumsum(tri.thrust_at(tt)) * (tt[1] - tt[0])
    assert tri.total_impulse == pytest.approx(30000.0, rel=1e-12)
    assert float(tri.impulse(1.3)) == pytest.approx(np.interp(1.3, tt, num), rel=1e-4)


def test_mass_properties_follow_burnt_fraction(rk):
    m0, x0, ix0, iy0, _ = rk.state_at(np.array([0.0]))
    m1, x1, ix1, iy1, md = rk.state_at(np.array([2.3]))
    assert (m0[0], x0[0], ix0[0], iy0[0]) == pytest.approx((70.0, 1.77, 0.1499, 41.58))
    assert (m1[0], x1[0], ix1[0], iy1[0]) == pytest.approx((49.5, 1.47, 0.1238, 33.83))
    mh = rk.state_at(np.array([1.15]))[0][0]
    assert mh == pytest.approx(70.0 - 20.5 / 2)


def test_burnout_velocity_in_vacuum_is_tsiolkovsky(rk):
    """No air, no gravity: V_bo = V0 + F_b c ln(m0/m1) exactly (thrust, mass flow and the integration)."""
    env = env_for(ConstantAtmosphere(1e-12), gravity=0.0)
    r = run_rocket_batch(rk, env, np.radians([30.0, 30.0]), factors=Factors(np.array([1.0, 0.95])), boost_only=True)
    v = np.linalg.norm(r["burnout"][:, 3:6], axis=1)
    c = rk.motor.exhaust_velocity
    expect = 26.7 + np.array([1.0, 0.95]) * c * math.log(70.0 / 49.5)
    assert v == pytest.approx(expect, rel=1e-7)


def test_burnout_velocity_table4_sim_within_3_percent(rk):
    th = np.array(list(TABLE4_SIM_VBO))
    r = run_rocket_batch(rk, env_for(StandardAtmosphere()), np.radians(th), boost_only=True)
    v = np.linalg.norm(r["burnout"][:, 3:6], axis=1)
    paper = np.array(list(TABLE4_SIM_VBO.values()))
    assert np.all(np.abs(v / paper - 1) < 0.03), v
    # gravity loss grows with elevation: the highest elevation burns out slowest (as in the paper)
    assert v[0] < v[2] < v[1]


def test_fin_stabilised_rocket_turns_into_crosswind(rk):
    """Weathercocking in the boost: a crosswind toward +z drives a rocket to -z (upwind), the opposite of a
    shell; without it (no wind) the drift is small. Fails if the normal force or moment signs are wrong."""
    env = env_for(StandardAtmosphere())
    w = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 5.0]])
    r = run_rocket_batch(rk, env, np.radians([25.0, 25.0]), wind_offset=w, stop="level")
    z = r["level"][:, 2]
    assert z[1] - z[0] < -100.0
    assert abs(z[0]) < 0.005 * r["level"][0, 0]


def test_motor_bad_input_names_field():
    with pytest.raises(InputError) as e:
        motor_from_table({"burn_time": "2.3 s", "mean_thrust": "17600 N"}, "r.toml")
    assert "propellant_mass" in str(e.value) and "r.toml" in str(e.value)
    with pytest.raises(InputError) as e:
        motor_from_table({"propellant_mass": "20 kg", "burn_time": "2.3", "mean_thrust": "17600 N"}, "r.toml")
    assert "motor.burn_time" in str(e.value)


def test_simulate_rocket_from_shot(tmp_path):
    from reconstruct.inputs.shot import load_shot
    from reconstruct.flight.solvers.six_dof import simulate_rocket
    p = tmp_path / "r.toml"
    p.write_text('bullet = "rocket-122mm-cargo"\n[launch]\nmuzzle_velocity = "26.7 m/s"\nquadrant_elevation = "45.6 deg"\n')
    tr = simulate_rocket(load_shot(p), fuse_time=40.0)
    s = tr.summary
    assert abs(s["burnout_velocity_mps"] / 662.67 - 1) < 0.03
    assert s["separation_t_s"] == pytest.approx(40.0) and 0 < s["separation_x_m"] < s["range_m"]
    assert np.all(np.diff(tr.t) > 0) and tr.mach.max() == pytest.approx(s["max_mach"])
    assert s["apex_m"] > 5000 and tr.summary["impact_angle_deg"] < -30
