"""The compiled extended point mass (reconstruct.flight.solvers.extended_point_mass_fast) against the numpy one.

The diagnosis's forward model runs on the kernel; the numpy derivative (ExtendedPointMass through
reconstruct.flight.integrate) is the reference it must reproduce: the derivative term by term for every catalogue
effect (each one shown to move the derivative, so a flipped sign or a dropped term fails), every wind the kernel
reads, a constant atmosphere, and the predictions and stopping points of whole diagnosis runs on the example
sessions (time, distance and height anchors, a rocket's boost and coast, Coriolis, a floor and a blow-up stop).
What the kernel does not hold falls back to the numpy path, with the reason.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from reconstruct.diagnosis import diagnose as dg
from reconstruct.diagnosis.effects import CATALOGUE, ExtendedPointMass
from reconstruct.flight.solvers import extended_point_mass_fast as xf
from reconstruct.inputs.observations import load_session
from reconstruct.physics.atmosphere import ConstantAtmosphere, StandardAtmosphere
from reconstruct.physics.wind import ConstantWind, LayeredWind, ProfileWind, Wind

pytestmark = pytest.mark.skipif(not xf.available(), reason="numba is not installed")

SESSIONS = Path(__file__).resolve().parent.parent / "cases" / "sessions"
RTOL = 1e-12          # the same operations in the same order: rounding only


def session(stem):
    return load_session(SESSIONS / f"{stem}.toml")


def _value(e, ctx):
    """A parameter vector well inside the effect's bounds, large enough to move the derivative."""
    if e.discrete:
        return np.array([0.0])
    if e.name == "coriolis":
        return np.array([0.8])
    if e.name == "spin_drift":
        return np.array([0.05])
    return np.array([0.3 * (p.hi if k % 2 == 0 else p.lo) for k, p in enumerate(e.param_list(ctx))])


def models(ses, configs, wind=None, atmosphere=None):
    """(numpy ExtendedPointMass, its compiled arrays, states, times, rows) for the batch of ``configs``."""
    ev = dg.Evaluator(ses)
    st = ev.setup(configs)
    m = ExtendedPointMass(ses.projectile, atmosphere or ses.atmosphere, ses.wind if wind is None else wind,
                          ses.gravity, st, ses.motor)
    arrays = m.compiled()
    assert not isinstance(arrays, str), arrays
    rng = np.random.default_rng(5)
    k = 40
    idx = np.repeat(np.arange(st.n), k)
    y0 = st.initial_state(body_axis=ses.motor is not None)[idx]
    y = y0.copy()
    y[:, 0] = rng.uniform(0, 1500, idx.size)
    y[:, 1] = rng.uniform(-20, 3000 if ses.motor is not None else 60, idx.size)
    y[:, 2] = rng.uniform(-5, 5, idx.size)
    y[:, 3:6] *= rng.uniform(0.3, 1.0, (idx.size, 1))
    y[:, 4] += rng.uniform(-50, 50, idx.size)
    burn = ses.motor.burn_time if ses.motor is not None else 1.0
    t = rng.uniform(0.0, 3 * burn, idx.size)
    t[::7] = burn            # the step boundary at burn-out
    return m, arrays, t, y, idx


def assert_same_derivative(m, arrays, t, y, idx):
    ref = m(t, y, idx)
    got = xf.derivative(arrays, t, y, idx)
    scale = np.abs(ref).max(axis=0)
    np.testing.assert_allclose(got, ref, rtol=RTOL, atol=RTOL * scale.max())
    return ref


def bullet_effects(ctx):
    return [n for n, e in CATALOGUE.items() if e.group != "rocket" and not e.discrete and e.ok(ctx)[0]
            and n != "time_offset"]   # a clock offset is read at the rows, not in the derivative


@pytest.mark.parametrize("stem", ["radar_308_crosswind", "tracking_50bmg_coriolis"])
def test_every_bullet_effect_moves_the_derivative_and_the_kernel_follows_it(stem):
    ses = session(stem)
    ctx = dg.Evaluator(ses).ctx
    names = bullet_effects(ctx)
    assert {"drag_scale", "drag_mach_shape", "air_density", "range_wind", "crosswind", "vertical_wind", "coriolis",
            "spin_drift", "muzzle_velocity_offset", "launch_angle_bias", "azimuth_bias"} <= set(names)
    configs = [{}] + [{n: _value(CATALOGUE[n], ctx)} for n in names]
    m, arrays, t, y, idx = models(ses, configs)
    d = assert_same_derivative(m, arrays, t, y, idx)
    per = d.reshape(len(configs), -1, 6)
    nominal = per[0]
    for c, n in enumerate(names, start=1):
        if n in ("launch_angle_bias", "azimuth_bias"):   # launch-side: the initial state, not the derivative
            continue
        if n == "muzzle_velocity_offset":                # in the derivative only through the spin-drift law
            continue
        moved = np.abs(per[c] - nominal).max()
        assert moved > 1e-6 * np.abs(nominal).max(), f"{n} does not move the derivative"


def test_spin_drift_with_every_other_effect_and_its_muzzle_velocity():
    """The spin-drift law reads the Mach table and V0 / V: with another muzzle velocity, a mass slip and a wind."""
    ses = session("radar_308_crosswind")
    ctx = dg.Evaluator(ses).ctx
    A = np.array([0.05])
    configs = [{"spin_drift": A}, {"spin_drift": A, "muzzle_velocity_offset": np.array([40.0])},
               {"spin_drift": A, "drag_mach_shape": np.array([0.1, -0.3]), "crosswind": np.array([3.0])},
               {"spin_drift": -A, "coriolis": np.array([-0.6])}]
    if CATALOGUE["mass_unit_slip"].ok(ctx)[0]:
        configs.append({"spin_drift": A, "mass_unit_slip": np.array([1.0])})
    m, arrays, t, y, idx = models(ses, configs)
    d = assert_same_derivative(m, arrays, t, y, idx).reshape(len(configs), -1, y.shape[1])
    assert np.abs(d[1, :, 5] - d[0, :, 5]).max() > 1e-6      # V0 enters the law


def test_rocket_factors_boost_and_coast():
    ses = session("seed000_table4")
    assert ses.motor is not None and ses.motor.boost_lift_coefficient
    ctx = dg.Evaluator(ses).ctx
    names = [n for n, e in CATALOGUE.items() if e.group == "rocket" and e.ok(ctx)[0]]
    assert set(names) == {"thrust_factor", "lift_factor", "drag_factor_vs_elevation", "boost_attitude_lag"}
    configs = [{}] + [{n: _value(CATALOGUE[n], ctx)} for n in names] + [
        {"thrust_factor": np.array([0.05]), "lift_factor": np.array([30.0]), "crosswind": np.array([4.0]),
         "drag_mach_shape": np.array([0.05, 0.2])}]
    m, arrays, t, y, idx = models(ses, configs)
    d = assert_same_derivative(m, arrays, t, y, idx).reshape(len(configs), -1, y.shape[1])
    boost = (t < ses.motor.burn_time - 1e-7).reshape(len(configs), -1)[0]
    for c, n in enumerate(names, start=1):
        where = ~boost if n == "drag_factor_vs_elevation" else boost   # K after burn-out, F_b and F_l in the boost
        assert np.abs(d[c][where] - d[0][where]).max() > 1e-6, f"{n} does not move the derivative"


@pytest.mark.parametrize("wind", [
    ConstantWind(1.5, -0.5, 2.5),
    LayeredWind("range", (0.0, 300.0, 800.0), ((1.0, 0.0, 2.0), (-2.0, 0.5, 4.0), (0.0, 0.0, -3.0))),
    LayeredWind("height", (-10.0, 20.0), ((1.0, 0.0, 2.0), (3.0, 0.0, -1.0))),
    ProfileWind((0.0, 15.0, 40.0), ((0.0, 0.0, 1.0), (2.0, 0.0, 3.0), (4.0, 0.0, -2.0))),
], ids=["constant", "layers-by-range", "layers-by-height", "profile"])
def test_every_wind_field_the_kernel_reads(wind):
    ses = session("radar_308_crosswind")
    configs = [{}, {"crosswind": np.array([2.0]), "spin_drift": np.array([0.05])}]
    m, arrays, t, y, idx = models(ses, configs, wind=wind)
    assert_same_derivative(m, arrays, t, y, idx)


def test_a_constant_atmosphere_and_a_standard_one():
    ses = session("boards_308_yards")
    for atm in (ConstantAtmosphere(1.2, 338.0, altitude_m=100.0), StandardAtmosphere(1500.0)):
        m, arrays, t, y, idx = models(ses, [{}, {"air_density": np.array([0.05])}], atmosphere=atm)
        assert_same_derivative(m, arrays, t, y, idx)


def _both_paths(ses, configs, monkeypatch):
    ev = dg.Evaluator(ses)
    got = ev.predict(configs)
    stop_c = ev.last_stop
    monkeypatch.setattr(dg, "COMPILED", False)
    ref = ev.predict(configs)
    stop_n = ev.last_stop
    monkeypatch.setattr(dg, "COMPILED", True)
    return got, ref, stop_c, stop_n


def assert_same_run(got, ref, stop_c, stop_n):
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(ref))   # the same rows reached
    ok = np.isfinite(ref)
    assert ok.any()
    np.testing.assert_allclose(got[ok], ref[ok], rtol=1e-11, atol=1e-9)
    np.testing.assert_array_equal(stop_c[2], stop_n[2])                 # the same terminal event
    np.testing.assert_allclose(stop_c[0], stop_n[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(stop_c[1], stop_n[1], rtol=1e-11, atol=1e-9)


@pytest.mark.parametrize("stem,names", [
    ("radar_308_crosswind", ["crosswind", "spin_drift", "drag_mach_shape", "time_offset", "velocity_unit_slip",
                             "length_unit_slip", "azimuth_bias"]),
    ("tracking_50bmg_coriolis", ["coriolis", "range_wind", "vertical_wind", "launch_angle_bias"]),
    ("boards_308_yards", ["length_unit_slip", "muzzle_velocity_offset", "air_density", "angle_unit_slip"]),
])
def test_diagnosis_runs_predict_the_same_rows(stem, names, monkeypatch):
    ses = session(stem)
    ev = dg.Evaluator(ses)
    configs = [{}]
    for n in names:
        e = CATALOGUE[n]
        if e.ok(ev.ctx)[0]:
            configs.append({n: np.array([0.0]) if e.discrete else _value(e, ev.ctx)})
    assert len(configs) > 2
    assert_same_run(*_both_paths(ses, configs, monkeypatch))


def test_rocket_run_boost_then_coast_predicts_the_same_rows(monkeypatch):
    ses = session("seed000_table4")
    configs = [{}, {"thrust_factor": np.array([0.04])}, {"drag_factor_vs_elevation": np.array([0.05, 0.1, 0.0])}]
    assert_same_run(*_both_paths(ses, configs, monkeypatch))


def test_floor_and_blowup_stops(monkeypatch):
    """A candidate that falls short of the rows stops on the floor, one that diverges on the blow-up event."""
    ses = session("boards_308_yards")
    configs = [{}, {"drag_scale": np.array([30.0])}, {"drag_scale": np.array([-1.3])},
               {"angle_unit_slip": np.array([0.0])}]
    got, ref, stop_c, stop_n = _both_paths(ses, configs, monkeypatch)
    assert_same_run(got, ref, stop_c, stop_n)
    events = set(stop_n[2].tolist())
    assert xf.EV_FLOOR in events and xf.EV_DONE in events
    assert np.isnan(got[1]).any()            # the rows beyond the short path are not reached


def test_the_diagnosis_is_the_same_on_both_paths(monkeypatch):
    ses = session("radar_308_crosswind")
    a = dg.diagnose(ses, loso=False)
    monkeypatch.setattr(dg, "COMPILED", False)
    b = dg.diagnose(ses, loso=False)
    assert a.selected == b.selected == ["crosswind"]
    fa, fb = a.selected_detail[0], b.selected_detail[0]
    for k, v in fb.parameters.items():
        assert abs(fa.parameters[k] - v) <= 1e-6 * fb.standard_errors[k]


class _Gusts(Wind):
    def velocity(self, pos):
        return np.column_stack([np.zeros(len(pos)), np.zeros(len(pos)), np.sin(pos[:, 0] / 100.0)])


class _Tabled(StandardAtmosphere):
    def density_and_sound_speed(self, altitude_m):
        rho, a = super().density_and_sound_speed(altitude_m)
        return rho * 1.01, a


def test_what_the_kernel_does_not_hold_runs_on_the_numpy_path():
    ses = session("radar_308_crosswind")
    st = dg.Evaluator(ses).setup([{}])
    m = ExtendedPointMass(ses.projectile, ses.atmosphere, _Gusts(), ses.gravity, st)
    assert "wind of type _Gusts" in m.compiled()
    m = ExtendedPointMass(ses.projectile, _Tabled(524.1), ses.wind, ses.gravity, st)
    assert "atmosphere of type _Tabled" in m.compiled()
    gusty = replace(ses, wind=_Gusts())
    pred = dg.Evaluator(gusty).predict([{}])       # the numpy path predicts it
    assert np.isfinite(pred).any()
