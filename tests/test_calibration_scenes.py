"""The several-path calibration benchmark (benchmarks/calibration_scenes.py, issue 12 item 7): its truths are drawn
from the prior the case states, its tables are produced from real solves, and (slow) the joint regions cover at the
matched setting."""

import functools
import gzip
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import calibration_scenes as cs  # noqa: E402

from reconstruct.inputs.scene import case_from_dict  # noqa: E402
from reconstruct.inverse import origins  # noqa: E402

IMPACTS = [np.array([3.0, -4.0, 1.2]), np.array([-12.0, 9.0, 0.0]), np.array([14.0, 14.0, 2.0])]


def test_shooters_are_uniform_over_the_admissible_area():
    rng = np.random.default_rng(5)
    xy = np.array([cs.uniform_admissible(rng, IMPACTS) for _ in range(4000)])
    assert cs.admissible(xy[:, 0], xy[:, 1], IMPACTS).all()
    # the 10 m discs take 0.26 % of the box: the marginals are uniform over the box to far below the KS resolution
    for k in (0, 1):
        assert stats.kstest(xy[:, k], stats.uniform(cs.BOX[0], cs.BOX[1] - cs.BOX[0]).cdf).pvalue > 0.01
    # and nothing inside the excluded discs, while a disc of the same size elsewhere gets its share
    near = min(np.hypot(*(xy - p[:2]).T).min() for p in IMPACTS)
    assert near >= cs.MIN_RANGE
    elsewhere = np.hypot(xy[:, 0] - 150.0, xy[:, 1] + 150.0) < 30.0
    expected = 4000 * math.pi * 30.0 ** 2 / (cs.BOX[1] - cs.BOX[0]) ** 2
    assert abs(elsewhere.sum() - expected) < 4 * math.sqrt(expected)


def test_a_biased_draw_fails_the_same_check():
    """The KS check can fail: positions drawn uniformly in range and bearing (denser near the impacts) are caught."""
    rng = np.random.default_rng(5)
    r, b = rng.uniform(10.0, 300.0, 4000), rng.uniform(0, 2 * math.pi, 4000)
    e = r * np.sin(b)
    assert stats.kstest(e, stats.uniform(cs.BOX[0], cs.BOX[1] - cs.BOX[0]).cdf).pvalue < 1e-6


def test_drawn_scenes_use_the_stated_limits_and_the_solver_states_that_prior():
    scene = cs.draw_scene("mix3", 3, seed=0)
    doc = cs.case_dict(scene, 2.0, samples=500, seed=1)
    case = case_from_dict(doc, "<scene>")
    subs = case.path_cases()
    assert [pc.path_id for pc in subs] == ["p1", "p2", "p3"]
    impacts = [pc.path_items()[0].position for pc in subs]
    g = np.linspace(-320.0, 320.0, 257)
    E, N = np.meshgrid(g, g, indexing="ij")
    mine = cs.admissible(E, N, impacts)
    theirs = np.ones_like(mine)
    for p in impacts:
        theirs &= case.constraints.plan_ok(E, N, p)
    assert (mine == theirs).all()
    _, _, area, meaning = origins._scene_prior(case, subs)
    exact = (cs.BOX[1] - cs.BOX[0]) ** 2 - 3 * math.pi * cs.MIN_RANGE ** 2 + _disc_overlaps(impacts)
    assert area == pytest.approx(exact, rel=2e-3) and "uniform per plan area" in meaning
    # every shot flown by the independent model strikes its impact; each shooter inside the admissible area
    for xy in scene.shooters:
        assert cs.admissible(xy[0], xy[1], impacts)
    for j, s in enumerate(scene.shots):
        grp = next(q for q, gg in enumerate(scene.groups) if j in gg)
        assert s.muzzle[:2] == pytest.approx(scene.shooters[grp])
        assert cs.ci.MUZZLE_BAND[0] <= s.muzzle[2] <= cs.ci.MUZZLE_BAND[1]


def _disc_overlaps(impacts):
    """Area counted twice by the disc exclusion (two discs of MIN_RANGE closer than 2 MIN_RANGE)."""
    out = 0.0
    r = cs.MIN_RANGE
    for i in range(len(impacts)):
        for j in range(i + 1, len(impacts)):
            d = math.dist(impacts[i][:2], impacts[j][:2])
            if d < 2 * r:
                out += 2 * r * r * math.acos(d / (2 * r)) - 0.5 * d * math.sqrt(4 * r * r - d * d)
    return out


def test_groupings_are_the_solvers_hypotheses_and_drawn_evenly():
    for k in (2, 3):
        mine = sorted(cs.canonical(p) for p in cs.partitions(k))
        assert mine == sorted(cs.canonical(p) for p in origins.set_partitions(list(range(k))))
    close = cs.draw_scene("close2", 0)
    assert len(close.groups) == 2 and math.dist(*close.shooters) <= cs.CLOSE
    assert cs.draw_scene("one2", 0).groups == [[0, 1]]


def test_summaries_of_hand_made_records():
    recs = [{"truth_shooters": 1, "best_shooters": 1, "truth_key": "0+1", "best_key": "0+1", "truth_groups": [[0, 1]],
             "pair_probability": {"0-1": 0.95}},
            {"truth_shooters": 2, "best_shooters": 1, "truth_key": "0|1", "best_key": "0+1",
             "truth_groups": [[0], [1]], "pair_probability": {"0-1": 0.6}},
            {"truth_shooters": 2, "best_shooters": 2, "truth_key": "0|1", "best_key": "0|1",
             "truth_groups": [[0], [1]], "pair_probability": {"0-1": 0.02}}]
    d = cs.decision_table(recs)
    assert d["table"] == {(1, 1): 1, (2, 1): 1, (2, 2): 1} and d["exact"] == 2
    m = cs.merge_rates(recs)
    assert (m["diff_n"], m["merged_05"], m["merged_09"], m["same_n"], m["split_05"]) == (2, 1, 0, 1, 0)
    rows = cs.reliability(cs.pair_outcomes(recs))
    assert [r["n"] for r in rows] == [1, 0, 0, 1, 0, 1]
    assert rows[-1]["observed"] == 1.0 and rows[3]["observed"] == 0.0 and rows[0]["mean_predicted"] == 0.02
    assert cs.proportion(3, 4) == (0.75, pytest.approx(math.sqrt(0.75 * 0.25 / 4)))


def test_the_benchmark_runs_and_writes_its_tables(tmp_path):
    out, rec = tmp_path / "r.md", tmp_path / "r.json.gz"
    assert cs.main(["--n", "2", "--samples", "800", "--settings", "one2,close2", "--sigmas", "2",
                    "--out", str(out), "--json", str(rec)]) == 0
    text = out.read_text()
    for head in ("## Coverage of the true common position", "## Decision", "| one2 | 2° | 2 |", "| close2 | 2° | 2 |"):
        assert head in text
    data = json.loads(gzip.decompress(rec.read_bytes()))
    assert len(data["scenes"]) == 4 and len(data["records"]) == 4
    one = [r for r in data["records"] if r["setting"] == "one2"]
    for r in one:
        assert r["status"] == "ok" and len(r["group_cover"]) == 1 and len(r["path_cover"]) == 2
        c = r["group_cover"][0]
        assert c["area95_m2"] > 0 and 1.0 <= c["effective_points"] <= 2 * 2000   # pooled resampled points
        assert all(p["effective_samples"] > 0 for p in r["path_cover"])
        if c["in_best"]:   # recomputed from the solver's pieces = what it reported
            assert c["same_as_reported"] and c["in95"] == c["best_in95"]
        assert 0.0 <= r["one_position_probability"] <= 1.0
    for r in data["records"]:
        assert r["pair_probability"]["0-1"] == pytest.approx(r["one_position_probability"])
    merged = tmp_path / "m.md"
    assert cs.main(["--merge", str(rec), "--out", str(merged)]) == 0
    assert merged.read_text().split("## Coverage")[1] == text.split("## Coverage")[1]


# ----------------------------------------------------------------------------------------------------------------
# slow: the bands at the matched setting (n = 200 scenes per angle sigma)
# ----------------------------------------------------------------------------------------------------------------
CONFIDENT_MERGE_BOUND = 0.05   # pairs of two true shooters called one with P > 0.9, in the matched mixed setting


@functools.lru_cache(maxsize=None)
def _matched(sigma):
    """one2 (coverage) and mix2 (decisions) at n = 200, 2000 samples per path, seed 0: about 10 min per sigma on a
    quiet machine, run once for the tests below."""
    records, _ = cs.run(["one2", "mix2"], [sigma], 200, 2000, 0)
    return records


@pytest.mark.slow
@pytest.mark.parametrize("sigma", [0.5, 2.0])
def test_joint_95_region_covers_at_the_matched_setting(sigma):
    c = cs.coverage_table(_matched(sigma)[("one2", sigma)])["joint"]
    assert c["n"] == 200
    lo, hi = cs.BANDS[0.95]
    assert lo <= c["in95"] / c["n"] <= hi, c


@pytest.mark.slow
@pytest.mark.parametrize("sigma", [0.5, 2.0])
def test_joint_50_region_covers_at_the_matched_setting(sigma):
    c = cs.coverage_table(_matched(sigma)[("one2", sigma)])["joint"]
    lo, hi = cs.BANDS[0.5]
    assert lo <= c["in50"] / c["n"] <= hi, c


@pytest.mark.slow
@pytest.mark.parametrize("sigma", [0.5, 2.0])
def test_two_shooters_are_rarely_merged_with_confidence_and_the_probability_is_calibrated(sigma):
    recs = _matched(sigma)[("mix2", sigma)]
    m = cs.merge_rates(recs)
    assert m["diff_n"] > 60 and m["merged_09"] / m["diff_n"] < CONFIDENT_MERGE_BOUND, m
    # among pairs called 'same' with P > 0.9, the share that truly shared a position is the mean stated probability
    # within two binomial standard errors: a probability the solver states is one a reader can take at its word
    top = cs.reliability(cs.pair_outcomes(recs))[-1]
    mp = top["mean_predicted"]
    assert top["n"] >= 50 and top["observed"] >= mp - 2 * math.sqrt(mp * (1 - mp) / top["n"]), top
