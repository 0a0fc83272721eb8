"""What a session cannot tell apart, and the search that must still try every rival.

Two selected effects the session fixes only together are reported confounded (diagnose.confounded_pairs). The measure is the largest partial canonical correlation of the two effects' Jacobian blocks (every other
parameter projected out): closed forms first, then a session whose truth (another drag table's shape,
benchmarks/independent_sessions.py) makes the search add a range wind beside the drag shape — a head wind and
a Mach slope of the drag change the radar speeds almost alike — which the report must call confounded.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from dataclasses import replace

from reconstruct.diagnosis.diagnose import (CONFOUNDED_CORRELATION, DEFAULT_THRESHOLD, diagnose,
                                            partial_canonical_correlation)
from reconstruct.diagnosis.effects import _EVERY_SESSION, CATALOGUE
from reconstruct.inputs.observations import session_from_dict
from reconstruct.output.diagnose_report import markdown

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_hidden_independent import draw_seed  # noqa: E402
from independent_sessions import independent_case  # noqa: E402


@pytest.mark.parametrize("angle_deg", [0.0, 10.0, 45.0, 80.0, 90.0])
def test_two_columns_correlate_as_the_cosine_of_their_angle(angle_deg):
    rng = np.random.default_rng(1)
    q, _ = np.linalg.qr(rng.normal(size=(40, 2)))
    c = math.radians(angle_deg)
    J = np.column_stack([3.0 * q[:, 0], 0.2 * (math.cos(c) * q[:, 0] + math.sin(c) * q[:, 1])])  # scale-free
    assert partial_canonical_correlation(J, slice(0, 1), slice(1, 2)) == pytest.approx(abs(math.cos(c)), abs=1e-12)


def test_a_shared_third_column_is_projected_out():
    rng = np.random.default_rng(2)
    e1, e2, e3 = np.linalg.qr(rng.normal(size=(30, 3)))[0].T
    J = np.column_stack([e1 + 2 * e3, e2 - e3, e3])         # a and b alike only through the third parameter
    assert partial_canonical_correlation(J, slice(0, 1), slice(1, 2)) == pytest.approx(0.0, abs=1e-12)
    assert partial_canonical_correlation(J[:, :2], slice(0, 1), slice(1, 2)) > 0.3   # not once it is free


def test_a_block_is_confounded_when_a_combination_of_it_is_the_other():
    rng = np.random.default_rng(3)
    e = np.linalg.qr(rng.normal(size=(50, 3)))[0].T
    # a has two columns; b = 0.6 a1 + 0.8 a2 exactly, then nearly (canonical correlation cos 5 deg)
    J = np.column_stack([e[0], e[1], 0.6 * e[0] + 0.8 * e[1]])
    assert partial_canonical_correlation(J, slice(0, 2), slice(2, 3)) == pytest.approx(1.0, abs=1e-12)
    c = math.radians(5.0)
    J[:, 2] = math.cos(c) * (0.6 * e[0] + 0.8 * e[1]) + math.sin(c) * e[2]
    assert partial_canonical_correlation(J, slice(0, 2), slice(2, 3)) == pytest.approx(math.cos(c), abs=1e-12)
    # with their sum a third parameter, a and b are seen only through their difference: confounded
    J = np.column_stack([e[0], e[1], e[0] + e[1]])
    assert partial_canonical_correlation(J, slice(0, 1), slice(1, 2)) == pytest.approx(1.0, abs=1e-12)


def test_a_drag_shape_with_a_range_wind_beside_it_is_reported_confounded():
    # another table's shape (G1/G2/GS/RA4) on a .308 radar range: the search takes drag_mach_shape, then a range
    # wind that bends the Mach law further — the benchmark's draw 2 of this row (seed 22567)
    seed = draw_seed("drag_mach_shape", "drag-table", 2)
    case = independent_case("drag_mach_shape", np.random.default_rng(seed), family="drag-table")
    res = diagnose(session_from_dict(case["session"], "drag-table", rows=case["rows"]), loso=False, bootstrap=0)
    assert res.selected[:2] == ["drag_mach_shape", "range_wind"], res.conclusion
    (c,) = res.confounded
    assert c.effects == ["drag_mach_shape", "range_wind"] and c.correlation >= CONFOUNDED_CORRELATION
    assert c.se_inflation == pytest.approx(1 / math.sqrt(1 - c.correlation**2), rel=1e-3)
    assert "opposite direction" in c.separate_by
    assert "confounded" in res.conclusion and "not the share of each" in res.conclusion
    doc = json.loads(json.dumps(res.to_json()))
    assert doc["confounded"][0]["effects"] == ["drag_mach_shape", "range_wind"]
    assert "are confounded" in markdown(res)


def _layered_range_wind(k):
    # a sheared, layered tail or head wind on a one-direction .308 radar range (the benchmark's draw k of its row)
    seed = draw_seed("range_wind", "layered-wind", k)
    case = independent_case("range_wind", np.random.default_rng(seed), family="layered-wind")
    return case, diagnose(session_from_dict(case["session"], "layered", rows=case["rows"]), loso=False, bootstrap=0)


def test_twins_do_not_crowd_a_rival_out_of_the_refinement():
    # drag_scale, air_density (its exact twin) and drag_mach_shape rank first; the range wind must be refined too
    _, res = _layered_range_wind(0)
    first = {c.effect: c for c in res.candidates if c.round == 1}
    for n in ("drag_scale", "air_density", "drag_mach_shape", "range_wind"):
        assert first[n].refined, n
    assert first["air_density"].chi2 == pytest.approx(first["drag_scale"].chi2, rel=1e-9)


def test_a_rival_within_the_threshold_of_the_winner_is_reported():
    # drag_scale wins by 8.7 over a constant range wind of the truth's size: "drag, not wind" is not very strong
    case, res = _layered_range_wind(7)
    assert res.selected == ["drag_scale"], res.conclusion
    (g,) = res.indistinguishable
    assert g.effects[0] == "drag_scale" and {"air_density", "range_wind"} <= set(g.effects)
    assert 0 < g.delta_bic["range_wind"] < DEFAULT_THRESHOLD
    assert "drag_mach_shape" not in g.effects            # the winner's superset is no rival
    (wind,) = [c for c in res.candidates if c.round == 1 and c.effect == "range_wind"]
    truth = case["truth"]["values"]["range_wind"]["tail"]
    assert abs(wind.parameters["tail"] - truth) < 3 * wind.standard_errors["tail"]      # the wind has its size
    assert "cannot tell" in res.conclusion and "range_wind" in res.conclusion


@pytest.mark.parametrize("sign,lo,hi", [(1.0, 0.0, 0.2), (-1.0, -0.2, 0.0), (0.0, -0.2, 0.2)])
def test_spin_drift_keeps_to_the_side_of_the_stated_twist(sign, lo, hi):
    (p,) = CATALOGUE["spin_drift"].param_list(replace(_EVERY_SESSION, has_twist=bool(sign), twist_sign=sign))
    assert (p.lo, p.hi) == (lo, hi)
