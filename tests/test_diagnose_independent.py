"""Issue 13 item 1: hidden-effect sessions whose truth is another model (benchmarks/independent_sessions.py) and the
diagnosis on them (benchmarks/bench_hidden_independent.py, whose draws the slow sweep below repeats).

Fast: the truth generators are physically sensible (6-DOF spin drift to the right for a right-hand twist, a thrust
phase in the rocket 6-DOF, a layered wind's equivalent of the drawn sign). Slow (--run-slow): per family a few draws,
each either names the hidden effect or reports unexplained structure, and never names a cause that is not in the
truth while saying nothing is left unexplained.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import bench_hidden_independent as bench  # noqa: E402
from independent_sessions import SIXDOF_SETS, independent_case, null_case  # noqa: E402
from reconstruct.inputs.observations import session_from_dict  # noqa: E402
from reconstruct.projectiles.bullets import aero_for_projectile, load  # noqa: E402


def _per_shot(rows, key):
    out = {}
    for r in rows:
        if key in r:
            out.setdefault(r["shot"], []).append((r["t_s"], r[key]))
    return {s: np.array(sorted(v)) for s, v in out.items()}


@pytest.mark.parametrize("family", list(SIXDOF_SETS))
def test_sixdof_truth_drifts_right_for_a_right_hand_twist(family):
    case = independent_case("spin_drift", np.random.default_rng(0), family=family)
    bullet, t_last, _ = SIXDOF_SETS[family]
    proj = load(bullet)
    assert proj.twist > 0 and case["session"]["bullet"] == bullet          # 1:12 in right-hand
    v = case["truth"]["values"]["spin_drift"]
    # every shot departs to the right (+z) of the point mass with the same CD0 and launch; M80 at 4 s: about 1.8 m,
    # the 168 gr at 1.4 s: about 0.16 m (McCoy's Fig. 9.x order of magnitude: ~0.1 m at 1000 yd-class times)
    assert all(d > 0 for d in v["_drift_per_shot_m"]), v["_drift_per_shot_m"]
    lo, hi = {"sixdof-m80": (0.8, 4.0), "sixdof-mccoy": (0.05, 0.5)}[family]
    assert lo < v["drift_m"] < hi and v["at_t_s"] == t_last
    # the drift is in the measured data: the shots' last tracked positions are to the right on average
    last = [zs[-3:, 1].mean() for zs in _per_shot(case["rows"], "z_m").values()]
    assert np.mean(last) > 0.5 * v["drift_m"], last
    # the point-mass drag the session states is the 6-DOF set's CD0 (only the rigid body's physics is hidden)
    m = np.linspace(0.7, 2.4, 18)
    aero = aero_for_projectile(proj)
    assert np.allclose(proj.drag.cd(m), aero.coeff("CD0", m), rtol=0.02)
    # speeds fall along the path; the session reads
    for vs in _per_shot(case["rows"], "v_mps").values():
        assert vs[-1, 1] < vs[0, 1] - 100.0
    session_from_dict(case["session"], family, rows=case["rows"])


def test_rocket_6dof_truth_has_its_thrust_phase_and_the_drawn_thrust():
    case = independent_case("thrust_factor", np.random.default_rng(0))
    null = null_case("rocket6dof", np.random.default_rng(0))
    f = case["truth"]["values"]["thrust_factor"]["fraction"]
    assert 0.02 <= abs(f) <= 0.08
    for c in (case, null):
        for s, vs in _per_shot(c["rows"], "v_mps").items():
            t, v = vs[:, 0], vs[:, 1]
            assert np.all(t <= 2.3) and np.all(np.diff(v) / np.diff(t) > 250.0), (s, v)   # burning to 2.3 s
            assert 550.0 < v[-1] < 800.0
        impacts = [r["x_m"] for r in c["rows"] if r.get("at") == "y_desc"]
        assert len(impacts) == 6 and all(14e3 < x < 24e3 for x in impacts)
        assert "motor" in c["session"] and c["truth"]["family"] == "rocket6dof"
    bo = lambda c: np.mean([r["v_mps"] for r in c["rows"] if r.get("t_s") == 2.3])   # noqa: E731
    # a thrust factor F_b changes the burn-out speed in its own sense (1 % of thrust is about 7 m/s here)
    assert math.copysign(1.0, bo(case) - bo(null)) == math.copysign(1.0, f)
    assert abs(bo(case) - bo(null)) > 300.0 * abs(f)
    assert set(case["truth"]["present"]) == {"lift_factor", "drag_factor_vs_elevation", "boost_attitude_lag"}


def test_layered_wind_equivalent_has_the_sign_and_about_the_size_of_the_mean():
    case = independent_case("crosswind", np.random.default_rng(5))
    v = case["truth"]["values"]["crosswind"]
    assert math.copysign(1, v["cross"]) == math.copysign(1, v["_mean_drawn"])
    assert 0.3 < v["cross"] / v["_mean_drawn"] < 1.9, v       # shear up to +-60 %, layers +-25 %, gusts


def test_air_density_truth_changes_the_speed_of_sound_too():
    case = independent_case("air_density", np.random.default_rng(2))
    v = case["truth"]["values"]["air_density"]
    assert 0.02 < abs(v["fraction"]) < 0.2
    # a T error of 8-25 K changes the speed of sound by 1.4-4.5 %: what a density factor does not model
    assert 0.013 < abs(v["_sound_speed_ratio"] - 1) < 0.046
    assert math.copysign(1, v["_sound_speed_ratio"] - 1) == math.copysign(1, v["_dT_K"])


# ------------------------------------------------------------------------------------------------ slow: the diagnosis
#: draws (the benchmark's first two of each row) where the diagnosis names a cause absent from the truth and
#: reports nothing unexplained (or neither names the effect nor reports structure): the failures
#: benchmarks/hidden_independent_results.md lists, found on the committed diagnosis (f496a0b); strict, so a fix shows
CONFIDENT_WRONG = {
    ("lift_factor", "rocket6dof", 0): "the 6-DOF's F_l taken up by boost_attitude_lag (present); lift_factor not named",
    ("lift_factor", "rocket6dof", 1): "the 6-DOF's F_l taken up by boost_attitude_lag (present); lift_factor not named",
    ("drag_factor_vs_elevation", "rocket6dof", 0): "time_offset 4 ms beside K and boost_attitude_lag",
    ("drag_factor_vs_elevation", "rocket6dof", 1): "vertical_wind -1.0 m/s + drag_scale -20 % beside K (k0 +0.34)",
    ("drag_scale", "drag-table", 0): "a Mach-shifted Cd: drag_mach_shape + range_wind 14 m/s (no wind in the truth)",
    ("air_density", "drag-table", 0): "drag_scale + drag_mach_shape (collinear: se 1.7) + range_wind 13.7 m/s",
    ("range_wind", "layered-wind", 0): "a layered headwind named drag_scale +2.2 %, not reported indistinguishable",
    ("vertical_wind", "layered-wind", 0): "a sheared vertical wind split into vertical_wind + launch_angle_bias 0.26 mrad",
}

SWEEP_ROWS = [("spin_drift", "sixdof-mccoy"), ("spin_drift", "sixdof-m80"), ("thrust_factor", "rocket6dof"),
              ("lift_factor", "rocket6dof"), ("drag_factor_vs_elevation", "rocket6dof"),
              ("drag_scale", "drag-table"), ("drag_mach_shape", "drag-table"), ("air_density", "drag-table"),
              ("crosswind", "layered-wind"), ("range_wind", "layered-wind"), ("vertical_wind", "layered-wind"),
              ("time_offset", "other-base"), ("muzzle_velocity_offset", "other-base"), ("null", "all")]
SWEEP = [pytest.param(e, f, k, marks=pytest.mark.xfail(strict=True, reason=CONFIDENT_WRONG[(e, f, k)]))
         if (e, f, k) in CONFIDENT_WRONG else (e, f, k) for e, f in SWEEP_ROWS for k in (0, 1)]


@pytest.mark.slow
@pytest.mark.parametrize("effect,family,k", SWEEP)
def test_independent_truth_is_named_or_unexplained_never_confidently_wrong(effect, family, k):
    rec = bench.one_draw((effect, family, k))
    assert "error" not in rec, rec
    assert not rec["confident_wrong"], (rec["selected"], rec["absent"], rec["text"])
    if effect != "null":
        assert rec["named"] or rec["remains"], rec


@pytest.mark.parametrize("kind", ["range", "tracking"])
def test_turbulent_null_states_its_mean_wind(kind):
    # the equivalent constant wind of layers drawn within +-0.3 m/s is a weighted mean of them: inside that bound,
    # and not zero (the benchmark judges a wind named on a null against it)
    case = null_case(kind, np.random.default_rng(11))
    turb = case["truth"]["turbulence"]
    assert set(turb) == {"range_wind", "vertical_wind", "crosswind"}
    vals = [v for d in turb.values() for v in d.values()]
    assert all(abs(v) <= 0.3 for v in vals) and max(abs(v) for v in vals) > 0.005, turb
