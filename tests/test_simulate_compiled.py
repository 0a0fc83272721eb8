"""simulate's compiled fast path (the default for point mass with a constant wind) against the integrator."""

import numpy as np
import pytest
from dataclasses import replace

from reconstruct.inputs.shot import load_shot
from reconstruct.flight.simulate import _compiled_eligible, replace_model, simulate
from reconstruct.flight.solvers import point_mass_fast as fast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.skipif(not fast.available(), reason="numba not installed")


@pytest.mark.parametrize("qe,step", [(0.0175, "range"), (0.3, "time"), (0.6, "steps")])
def test_compiled_path_equals_dopri5(qe, step):
    s = load_shot(ROOT / "cases" / "shot_308_175gr.toml")
    kw = {"range": dict(step_range=50.0, max_range=1000.0), "time": dict(step_range=None, step_time=0.25, max_range=None),
          "steps": dict(step_range=None, max_range=None)}[step]
    s = replace(replace_model(s, **kw), launch=replace(s.launch, quadrant_elevation=qe))
    assert _compiled_eligible(s)
    a = simulate(s)
    b = simulate(replace_model(s, method="dopri5"))
    for key in ("tof_s", "impact_velocity_mps", "impact_angle_deg", "drift_m", "apex_m", "end_x_m"):
        assert a.summary[key] == pytest.approx(b.summary[key], rel=1e-6, abs=1e-4), key
    assert (a.summary["range_m"] is None) == (b.summary["range_m"] is None)
    if step != "steps":  # same output points
        np.testing.assert_allclose(a.pos, b.pos, atol=2e-4)
        np.testing.assert_allclose(a.speed, b.speed, atol=1e-3)


def test_not_eligible_falls_back_to_the_reference_integrator():
    s = load_shot(ROOT / "cases" / "shot_308_175gr.toml")
    s = replace(s, launch=replace(s.launch, latitude=0.7))  # Coriolis: the compiled engine does not have it
    assert not _compiled_eligible(s)
    got = simulate(s)
    ref = simulate(replace_model(s, method="dopri5"))      # the Python integrator, asked for by name
    np.testing.assert_array_equal(got.t, ref.t)
    np.testing.assert_array_equal(got.pos, ref.pos)
    np.testing.assert_array_equal(got.speed, ref.speed)
    for key in ("tof_s", "impact_velocity_mps", "drift_m", "apex_m", "end_x_m"):
        assert got.summary[key] == ref.summary[key], key
    # and the Coriolis term it fell back for is in the path: fired east at 40 deg N, the bullet goes right and rises
    no_earth = simulate(replace(s, launch=replace(s.launch, latitude=None)))
    assert got.summary["drift_m"] - no_earth.summary["drift_m"] > 0.05
    assert got.summary["apex_m"] > no_earth.summary["apex_m"]
