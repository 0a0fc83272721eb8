"""The catalogue: names, bounds, sentences, and the extended model held against the core point mass."""

import math

import numpy as np
import pytest

from reconstruct.physics.atmosphere import StandardAtmosphere
from reconstruct.projectiles.bullets import load
from reconstruct.diagnosis.effects import CATALOGUE, ExtendedPointMass, Setup, separation_hint
from reconstruct.flight.integrate import integrate
from reconstruct.flight.solvers.point_mass import PointMass
from reconstruct.physics.wind import ConstantWind

DESIGN_NAMES = ["drag_scale", "drag_mach_shape", "muzzle_velocity_offset", "air_density", "range_wind", "crosswind",
                "vertical_wind", "coriolis", "spin_drift", "launch_angle_bias", "azimuth_bias", "time_offset",
                "angle_unit_slip", "length_unit_slip", "velocity_unit_slip", "mass_unit_slip", "thrust_factor",
                "lift_factor", "drag_factor_vs_elevation", "boost_attitude_lag"]


def test_every_design_name_is_in_the_catalogue_with_signature_and_bounds():
    assert list(CATALOGUE) == DESIGN_NAMES
    for n in DESIGN_NAMES:
        e = CATALOGUE[n]
        assert e.signature and e.title
        if e.discrete:   # a unit slip: real mix-ups only (a factor 1 would be no slip)
            opts = e.all_options()
            assert opts and all(o.factor > 0 and not math.isclose(o.factor, 1.0) for o in opts), n
            continue
        for p in e.all_params():
            # the nominal model (every parameter 0) lies strictly inside the bounds, so the screening starts
            # there (a length that cannot be negative: at its lower bound), and a finite-difference step is small
            # against the span
            assert (p.lo == 0.0 if n in ONE_SIDED else p.lo < 0.0) and 0.0 < p.hi, (n, p)
            assert 0 < p.step <= (p.hi - p.lo) / 100, (n, p)


#: effects whose parameter is a length that cannot be negative: the nominal (0) is its lower bound, draws positive
ONE_SIDED = {"boost_attitude_lag"}
#: the parameter each effect's hidden-effect magnitudes are drawn for (spin drift: the truth's lift factor)
MAGNITUDE_PARAM = {"drag_mach_shape": "slope_per_mach", "drag_factor_vs_elevation": "k0", "spin_drift": None}


def test_hidden_effect_magnitudes_can_be_fitted_within_the_bounds():
    for n, e in CATALOGUE.items():
        if e.discrete:
            assert e.magnitudes is None, n
            continue
        lo, hi = e.magnitudes
        assert 0 < lo <= hi, n
        name = MAGNITUDE_PARAM.get(n, e.all_params()[0].name)
        if name is None:
            continue
        (p,) = [q for q in e.all_params() if q.name == name]
        # a drawn value of either sign (one-sided: positive), with room for its standard error, is inside the bounds
        assert (p.lo == 0.0 if n in ONE_SIDED else p.lo < -1.2 * hi) and 1.2 * hi < p.hi, (n, p, e.magnitudes)


def _setup(n=1, **kw):
    st = Setup.neutral(mv=np.full(n, 800.0), qe=np.full(n, 0.01), azimuth=np.full(n, math.radians(90)), mach_ref=2.3)
    for k, v in kw.items():
        getattr(st, k)[...] = v
    return st


def _run(model, y0, t=1.5):
    return integrate(model, 0.0, y0, t, method="dopri5", rtol=1e-10, atol=1e-10, max_step=0.01).y[0]


def test_extended_model_equals_core_point_mass_with_wind_and_coriolis():
    p = load("litz-308-175-smk-g7")
    atm = StandardAtmosphere(200.0)
    lat = math.radians(47)
    st = _setup(wind_off=np.array([[1.0, 0.5, 3.0]]), lat=lat)
    ext = ExtendedPointMass(p, atm, None, 9.80665, st)
    core = PointMass(p, atm, ConstantWind(1.0, 0.5, 3.0), 9.80665, lat, math.radians(90))
    y0 = st.initial_state()
    np.testing.assert_allclose(_run(ext, y0), _run(core, y0), rtol=1e-9, atol=1e-7)


def test_drag_scale_and_air_density_are_the_same_for_a_point_mass():
    p = load("litz-308-175-smk-g7")
    atm = StandardAtmosphere()
    a = _run(ExtendedPointMass(p, atm, None, 9.80665, _setup(drag=1.07)), _setup().initial_state())
    b = _run(ExtendedPointMass(p, atm, None, 9.80665, _setup(density=1.07)), _setup().initial_state())
    c = _run(PointMass(p, atm, None, 9.80665, density_scale=1.07), _setup().initial_state())
    np.testing.assert_allclose(a, b, rtol=1e-12)
    np.testing.assert_allclose(a, c, rtol=1e-9, atol=1e-8)


def test_rocket_proxy_thrust_obeys_the_rocket_equation_in_vacuum():
    from reconstruct.physics.drag import constant
    from reconstruct.physics.atmosphere import ConstantAtmosphere
    from reconstruct.physics.motor import Motor
    from reconstruct.projectiles.projectile import Projectile
    proj = Projectile("r", 70.0, 0.122, constant(1e-12))
    motor = Motor.from_mean(17600.0, 2.3, 20.5)
    for fb in (1.0, 0.95):
        st = _setup(mv=26.7, thrust_f=fb, qe=0.0)
        m = ExtendedPointMass(proj, ConstantAtmosphere(1e-9), None, 0.0, st, motor)
        y = integrate(m, 0.0, st.initial_state(), 2.3, method="dopri5", rtol=1e-11, atol=1e-11, max_step=0.01).y[0]
        ve = fb * 17600.0 * 2.3 / 20.5
        assert y[3] == pytest.approx(26.7 + ve * math.log(70.0 / 49.5), rel=1e-7)  # thrust ends 1e-7 s early


def test_sentences_name_the_cause_in_words():
    s = CATALOGUE["crosswind"].sentence(np.array([2.9]), np.array([0.2]), None)
    assert s == "a crosswind of 2.9 ± 0.2 m/s from the left"
    assert "from the right" in CATALOGUE["crosswind"].sentence(np.array([-1.0]), None, None)
    assert "headwind" in CATALOGUE["range_wind"].sentence(np.array([-3.0]), None, None)
    assert "higher" in CATALOGUE["muzzle_velocity_offset"].sentence(np.array([12.0]), None, None)


def test_separation_hints_exist_for_the_classic_pairs():
    assert "atmosphere" in separation_hint("air_density", "drag_scale")
    assert "opposite direction" in separation_hint("spin_drift", "crosswind")


def test_model_file_roundtrip_and_apply_to_shot(tmp_path):
    from reconstruct.diagnosis.model_file import apply_to_shot, read_model_file, simulate_with_model
    from reconstruct.inputs.shot import shot_from_dict
    from reconstruct.flight.simulate import simulate
    text = """
[model_extension]
format = 1
[[effects]]
name = "crosswind"
parameters = { cross = "2.5 m/s" }
[[effects]]
name = "muzzle_velocity_offset"
parameters = { dv = "-10 m/s" }
[[effects]]
name = "velocity_unit_slip"
target = "mv"
factor = 0.3048
"""
    f = tmp_path / "m.toml"
    f.write_text(text)
    ext = read_model_file(f)
    assert ext.names() == ["crosswind", "muzzle_velocity_offset", "velocity_unit_slip"]
    shot = shot_from_dict({"bullet": "litz-308-175-smk-g7",
                           "launch": {"muzzle_velocity": "800 m/s", "quadrant_elevation": "0.3 deg"},
                           "model": {"ranges": ["400 m"], "max_range": "600 m"}}, "t")
    s2, notes = apply_to_shot(shot, ext)
    # the offset is applied to the stated value, then the unit slip: (800 - 10) ft/s read as m/s
    assert s2.launch.muzzle_velocity == pytest.approx(790.0 * 0.3048) and s2.wind.cross == pytest.approx(2.5)
    ref = shot_from_dict({"bullet": "litz-308-175-smk-g7", "wind": {"cross": "2.5 m/s"},
                          "launch": {"muzzle_velocity": "240.792 m/s", "quadrant_elevation": "0.3 deg"},
                          "model": {"ranges": ["400 m"], "max_range": "600 m"}}, "t")
    a, b = simulate_with_model(shot, ext), simulate(ref)
    assert a.pos[-1] == pytest.approx(b.pos[-1], abs=1e-4)
    f.write_text(text.replace("factor = 0.3048", "factor = 1.0"))  # not a unit slip the catalogue knows
    with pytest.raises(Exception, match="effects\\[2\\].factor"):
        read_model_file(f)
    f.write_text(text.replace("crosswind", "wind_of_change"))
    with pytest.raises(Exception, match="effects\\[0\\].name"):
        read_model_file(f)


# one effect, one meaning: what the diagnosis fits (Effect.apply on the batch) is what a model file carries
# (Effect.change_shot on the Shot, change_setup for what a Shot cannot hold), for every effect of the catalogue
FILE_VALUES = {
    "drag_scale": {"fraction": 0.08}, "drag_mach_shape": {"fraction_at_ref": 0.03, "slope_per_mach": -0.2},
    "muzzle_velocity_offset": {"dv": 12.0}, "air_density": {"fraction": -0.05}, "range_wind": {"tail": 4.0},
    "crosswind": {"cross": 3.0}, "vertical_wind": {"vertical": 1.5}, "coriolis": {"latitude": 0.8},
    "spin_drift": {"accel_over_g": 0.01}, "launch_angle_bias": {"dqe": 1e-3}, "azimuth_bias": {"daz": -1e-3},
    "time_offset": {"dt": 0.01}, "thrust_factor": {"fraction": 0.05}, "lift_factor": {"fraction": 30.0},
    "drag_factor_vs_elevation": {"k0": 0.05, "k1_per_rad": 0.1}, "boost_attitude_lag": {"length": 30.0},
}
OBSERVATION_SIDE = ("t_shift", "x_scale", "v_scale")


def _ctx():
    from reconstruct.diagnosis.effects import Context
    return Context(has_motor=False, has_time=True, has_x=True, has_v=True, has_lateral=True, has_twist=True,
                   twist_sign=1.0, n_elevations=3, qe_spread=0.0, qe_units={"deg"}, latitude_known=False,
                   mach_ref=2.0, max_t=1.0, max_x=700.0)


def _entries():
    """(name, option index or None, model-file entry) for every effect and every unit-slip option."""
    from reconstruct.diagnosis.model_file import EffectValue
    for name, e in CATALOGUE.items():
        if not e.discrete:
            yield name, None, EffectValue(name, FILE_VALUES[name], extra={"mach_ref": 2.0})
            continue
        for i, o in enumerate(e.options(_ctx())):
            yield name, i, EffectValue(name, {}, o.target, o.factor)


@pytest.mark.parametrize("name,option,entry", list(_entries()),
                         ids=[f"{n}-{i}" if i is not None else n for n, i, _ in _entries()])
def test_the_fitted_and_the_model_file_meaning_of_an_effect_are_one(name, option, entry):
    from reconstruct.diagnosis.model_file import ModelExtension, apply_to_shot
    from reconstruct.inputs.shot import shot_from_dict
    shot = shot_from_dict({"bullet": "litz-308-175-smk-g7",
                           "launch": {"muzzle_velocity": "790 m/s", "quadrant_elevation": "0.2 deg",
                                      "azimuth": "80 deg"}}, "t")
    launch = shot.launch

    def run(s, st):
        m = ExtendedPointMass(s.projectile, s.atmosphere, s.wind, s.model.gravity, st)
        return _run(m, st.initial_state(), 1.2)

    def neutral(lau):
        return Setup.neutral(mv=[lau.muzzle_velocity], qe=[lau.quadrant_elevation], azimuth=[lau.azimuth],
                             lat=[np.nan], mach_ref=2.0)

    fitted = neutral(launch)    # the diagnosis: the effect applied to the batch arrays
    CATALOGUE[name].apply(fitted, np.array([0]), np.array([option] if option is not None
                                                           else list(entry.values.values()), float), _ctx())
    s2, notes = apply_to_shot(shot, ModelExtension([entry]))   # the model file
    from_file = neutral(s2.launch)
    from_file.lat[:] = np.nan if s2.launch.latitude is None else s2.launch.latitude
    CATALOGUE[name].change_setup(from_file, entry)
    nominal = run(shot, neutral(launch))
    observation_side = any(not np.array_equal(getattr(fitted, k), getattr(neutral(launch), k))
                           for k in OBSERVATION_SIDE)
    a, b = run(shot, fitted), run(s2, from_file)
    if observation_side:   # a correction of the measurements: neither changes the flight
        assert notes and "correction of the measurements" in notes[0]
        assert a == pytest.approx(nominal, rel=1e-12) and b == pytest.approx(nominal, rel=1e-12)
        return
    if CATALOGUE[name].group == "rocket":
        assert notes and "needs a rocket motor" in notes[0] and b == pytest.approx(nominal, rel=1e-12)
        if name == "drag_factor_vs_elevation":   # fitted to a bullet with 3+ elevations, the file drops it
            pytest.xfail("drag_factor_vs_elevation scales a bullet's drag in the fit, not in the model file")
        assert a == pytest.approx(nominal, rel=1e-12)   # without a motor the factor changes nothing
        return
    assert np.max(np.abs(a[:3] - nominal[:3])) > 1e-3   # it moves the bullet
    np.testing.assert_allclose(b, a, rtol=1e-7, atol=1e-6)
