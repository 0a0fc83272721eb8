"""Several bullet paths in one case (issue 12, item 1): parsing, the Bayes factor machinery against a closed form, and
scenes made by an independent forward model (tight DOPRI5, tests/test_inverse.aimed_shooters) with one or two shooters."""

import json
import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from typer.testing import CliRunner

sys.path.insert(0, str(Path(__file__).parent))

from test_inverse import PISTOL, aimed_shooters, make_doc, rod_item  # noqa: E402

from reconstruct.cli import app  # noqa: E402
from reconstruct.errors import InputError  # noqa: E402
from reconstruct.inputs.scene import case_from_dict, load_case, perturb_directions  # noqa: E402
from reconstruct.inverse import in_region, solve  # noqa: E402
from reconstruct.inverse import origins  # noqa: E402
from reconstruct.projectiles import bullets  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PISTOL_P = bullets.projectile_from_table(PISTOL, source="test")


def scene_doc(shots, sigma=1.0, seed=0, max_range="80 m"):
    """Evidence of shots [(muzzle (E, N, U above ground 0), impact (E, N, U))], each its own path, rods drawn around
    the true arrival directions with ``sigma`` deg per axis."""
    rng = np.random.default_rng(seed)
    items = []
    for j, (S, P) in enumerate(shots):
        S, P = np.asarray(S, float), np.asarray(P, float)
        R = np.array([math.hypot(*(P[:2] - S[:2]))])
        b = np.array([math.atan2(P[0] - S[0], P[1] - S[1])])
        _, d = aimed_shooters(PISTOL_P, P[None], R, b, np.array([350.0]), np.array([S[2]]))
        d = perturb_directions(d[0], math.radians(sigma), rng, 1)[0]
        items.append(rod_item(P, d, 0.005, sigma, id=f"E{j + 1}", path=f"p{j + 1}"))
    c = {"ground_height": "0 m", "muzzle_height": ["1.2 m", "1.8 m"], "max_range": max_range}
    return make_doc(PISTOL, 350.0, 10.0, items, c)


# ---------------------------------------------------------------------------------------------------------------
# parsing
# ---------------------------------------------------------------------------------------------------------------
def test_set_partitions_are_the_bell_numbers():
    assert [len(origins.set_partitions(list(range(k)))) for k in range(1, 6)] == [1, 2, 5, 15, 52]
    parts = origins.set_partitions([0, 1, 2])
    assert sorted(sorted(map(sorted, p)) for p in parts) == sorted(
        [[[0], [1], [2]], [[0, 1], [2]], [[0, 2], [1]], [[0], [1, 2]], [[0, 1, 2]]])


def test_paths_tables_give_each_path_its_own_bullet_and_muzzle_velocity():
    doc = scene_doc([((-10, -20, 1.5), (0, 0, 1.0)), ((-10, -20, 1.5), (2, 0, 1.2))])
    doc["paths"] = [{"id": "p2", "bullet": "generic-9mm-147-jhp", "muzzle_velocity": "300 m/s",
                     "muzzle_velocity_sigma": "8 m/s"}]
    case = case_from_dict(doc, "case.toml")
    a, b = case.path_cases()
    assert (a.path_id, b.path_id) == ("p1", "p2")
    assert a.muzzle_velocity == pytest.approx(350.0) and b.muzzle_velocity == pytest.approx(300.0)
    assert b.muzzle_velocity_sigma == pytest.approx(8.0) and b.bullet_id == "generic-9mm-147-jhp"
    assert a.projectile.name != b.projectile.name and [e.id for e in b.evidence] == ["E2"]


@pytest.mark.parametrize("table, field", [({"id": "p9"}, "paths[0].id"),
                                          ({"id": "p1", "bullet": "no-such-bullet"}, "paths[0].bullet"),
                                          ({"id": "p1", "muzzle_velocity": "3 kg"}, "paths[0].muzzle_velocity"),
                                          ({"id": "p1", "colour": 1}, "paths[0]")])
def test_bad_paths_tables_name_the_field(table, field):
    doc = scene_doc([((-10, -20, 1.5), (0, 0, 1.0)), ((-10, -20, 1.5), (2, 0, 1.2))])
    doc["paths"] = [table]
    with pytest.raises(InputError) as e:
        case_from_dict(doc, "case.toml")
    assert field in str(e.value) and "case.toml" in str(e.value)


def test_one_path_solve_refuses_a_scene_and_names_the_way():
    case = case_from_dict(scene_doc([((-10, -20, 1.5), (0, 0, 1.0)), ((-10, -20, 1.5), (2, 0, 1.2))]), "c.toml")
    with pytest.raises(InputError) as e:
        solve(case, 500)
    assert "reconstruct solve" in str(e.value) and "2 paths" in str(e.value)


# ---------------------------------------------------------------------------------------------------------------
# the Bayes factor against a closed form
# ---------------------------------------------------------------------------------------------------------------
def fake_result(mu, cov, rng, n=20000):
    xy = rng.multivariate_normal(mu, cov, n)
    sol = {"e_m": xy[:, 0], "n_m": xy[:, 1], "weight": np.ones(n), "log_prior": np.zeros(n),
           "branch": np.zeros(n, int)}
    return SimpleNamespace(status="ok", solutions=sol, summary={"shooter": {"region": {"area_m2": 1.0}}})


@pytest.mark.parametrize("offset", [0.0, 1.5, 4.0])
def test_bayes_factor_of_two_gaussian_posteriors_matches_the_closed_form(offset):
    """Two paths whose plan posteriors are Gaussians N(mu1, C1), N(mu2, C2) far from their impacts: under a uniform
    prior over area A, B = A * N(mu1 - mu2; 0, C1 + C2) (+ the kernels' own small spread)."""
    case = case_from_dict(scene_doc([((-10, -20, 1.5), (0, 0, 1.0)), ((-10, -20, 1.5), (2, 0, 1.2))],
                                    max_range="200 m"), "c.toml")
    pcs = case.path_cases()
    rng = np.random.default_rng(4)
    mu1, mu2 = np.array([-40.0, -60.0]), np.array([-40.0 + offset, -61.0])
    C1 = np.array([[4.0, 1.0], [1.0, 2.0]])
    C2 = np.array([[1.5, -0.3], [-0.3, 3.0]])
    res = [fake_result(mu1, C1, rng), fake_result(mu2, C2, rng)]
    out, _ = origins.origin_analysis(case, pcs, res, seed=1)
    A = out["prior"]["admissible_area_m2"]
    C = C1 + C2
    d = mu1 - mu2
    # the kernels widen each density by ~ (Scott factor)^2 of its covariance: include it in the expected value
    scott2 = 20000 ** (-1 / 3)
    Ck = C * (1 + scott2)
    expect = A * math.exp(-0.5 * d @ np.linalg.solve(Ck, d)) / (2 * math.pi * math.sqrt(np.linalg.det(Ck)))
    got = 10 ** out["groups"][0]["log10_bayes_factor"]
    assert got == pytest.approx(expect, rel=0.08)
    # and the groupings' probabilities follow from it (equal prior on the two groupings)
    one = next(h for h in out["hypotheses"] if len(h["groups"]) == 1)
    assert one["posterior_probability"] == pytest.approx(got / (1 + got), rel=1e-9)
    assert one["prior_sensitivity"]["area_x4"] == pytest.approx(4 * got / (1 + 4 * got), rel=1e-9)


# ---------------------------------------------------------------------------------------------------------------
# scenes from an independent forward model
# ---------------------------------------------------------------------------------------------------------------
def test_two_shots_from_one_position_are_found_to_share_it():
    truth = (-20.0, -30.0)
    doc = scene_doc([((*truth, 1.5), (0, 0, 1.0)), ((*truth, 1.4), (15, -5.0, 1.6))], seed=1)
    sc = origins.solve_scene(case_from_dict(doc, "sim"), 4000, 1)
    o = sc.summary["origin"]
    assert o["one_position_probability"] > 0.8
    jr = o["joint_regions"][0]
    assert jr["paths"] == ["p1", "p2"] and in_region(jr["region"], truth)
    # the joint region is much smaller than either path's own (the lines of fire cross at 21 deg)
    assert max(jr["area_ratio_to_path"].values()) < 0.4
    assert all(f["fits_others"] for f in o["path_fit"])


def test_two_shooters_far_apart_are_kept_apart():
    doc = scene_doc([((-20.0, -30.0, 1.5), (0, 0, 1.0)), ((25.0, -30.0, 1.5), (2, 0.5, 1.6))], seed=1)
    sc = origins.solve_scene(case_from_dict(doc, "sim"), 4000, 1)
    o = sc.summary["origin"]
    assert o["one_position_probability"] < 0.01
    assert o["best"]["groups"] == [["p1"], ["p2"]] and o["joint_regions"] == []
    assert "own position" in o["verdict"] and "fits no other" not in o["verdict"]


def test_a_third_path_that_fits_no_other_is_flagged():
    truth = (-20.0, -30.0)
    doc = scene_doc([((*truth, 1.5), (0, 0, 1.0)), ((*truth, 1.4), (6, 1.0, 1.6)),
                     ((30.0, -25.0, 1.5), (3, 0.5, 1.2))], seed=2)
    sc = origins.solve_scene(case_from_dict(doc, "sim"), 3000, 1)
    o = sc.summary["origin"]
    assert len(o["hypotheses"]) == 5
    assert sorted(map(sorted, o["best"]["groups"])) == [["p1", "p2"], ["p3"]]
    fit = {f["id"]: f["fits_others"] for f in o["path_fit"]}
    assert fit == {"p1": True, "p2": True, "p3": False}
    assert "p3 fits no other path" in o["verdict"]


def test_example_scenes_from_the_command_line(tmp_path):
    r = CliRunner().invoke(app, ["solve", str(ROOT / "cases" / "two-shots-one-balcony.toml"), "--samples", "4000",
                                 "--json", "--report", str(tmp_path / "r.md")])
    assert r.exit_code == 0, r.output
    js = json.loads(r.stdout)
    assert [p["path"] for p in js["paths"]] == ["shot-1", "shot-2"]
    assert js["origin"]["one_position_probability"] > 0.5
    assert in_region(js["origin"]["joint_regions"][0]["region"], (1.5, -18.5))   # the case header's truth
    md = (tmp_path / "r.md").read_text()
    assert "one position" in md and "×4" in md and "shot-2" in md
    r = CliRunner().invoke(app, ["solve", str(ROOT / "cases" / "two-shooters-courtyard.toml"), "--samples", "4000",
                                 "--json"])
    js = json.loads(r.stdout)
    assert js["origin"]["one_position_probability"] < 0.05
    for p, truth in zip(js["paths"], [(-6.0, -14.0), (7.0, -12.0)], strict=True):
        assert in_region(p["shooter"]["region"], truth)
    # a scene writes --rrd and --figures now (tests/test_scene_outputs.py); a refinement model is still refused
    r = CliRunner().invoke(app, ["solve", str(ROOT / "cases" / "two-shooters-courtyard.toml"), "--model", "mpm",
                                 "--rrd", str(tmp_path / "x.rrd")])
    assert r.exit_code == 2 and "--model" in r.output and not (tmp_path / "x.rrd").exists()


def test_example_scene_files_state_their_truth():
    for name in ("two-shots-one-balcony", "two-shooters-courtyard"):
        case = load_case(ROOT / "cases" / f"{name}.toml")
        assert len(case.paths) == 2
        assert "simulated truth" in (ROOT / "cases" / f"{name}.toml").read_text()


def test_compiled_kernel_sum_is_the_numpy_one():
    rng = np.random.default_rng(3)
    s, phi = rng.normal(3, 0.5, 700), rng.uniform(-math.pi, math.pi, 700)
    ss, pp = rng.normal(3, 0.5, 900), rng.uniform(-math.pi, math.pi, 900)
    a = origins._kernel_sum(s, phi, ss, pp, 0.05, 0.3)
    b = origins._kernel_sum_numpy(s, phi, ss, pp, 0.05, 0.3)
    assert a.max() > 1.0
    np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)


def _box_density(prior_slope, corrected, n=40000, seed=3):
    """A path density from solutions drawn from a prior over the box 0..100 m x 0..100 m (likelihood flat: the density
    must be that prior), with its impact 60 m south of the box's middle."""
    rng = np.random.default_rng(seed)

    def admissible(E, N):
        E, N = np.asarray(E), np.asarray(N)
        return (E >= 0) & (E <= 100) & (N >= 0) & (N <= 100)

    z = (math.exp(prior_slope * 100) - 1) / prior_slope * 100 if prior_slope else 1e4

    def log_pi(xy):
        return prior_slope * xy[:, 0] - math.log(z)

    # east from the prior exp(slope * E) by inversion, north uniform
    u = rng.random(n)
    e = np.log1p(u * (math.exp(prior_slope * 100) - 1)) / prior_slope if prior_slope else 100 * u
    nn = 100 * rng.random(n)
    d = origins._PathDensity(e, nn, np.full(n, 1.0 / n), np.zeros(n, int), (50.0, -60.0), rng,
                             admissible if corrected else None, log_pi if corrected else None)
    return d, log_pi


@pytest.mark.parametrize("slope", [0.0, 0.02])
def test_path_density_holds_its_value_at_the_edge_of_the_admissible_area(slope):
    """Kernel estimates sag at a hard limit (half the kernel falls outside): divided by the prior mass the kernel holds
    there, the density at the box's edges and corners is the prior itself, as in the middle (closed form: the
    solutions are draws from the prior). Uncorrected, the same estimate is ~half at an edge (the test can fail)."""
    d, log_pi = _box_density(slope, corrected=True)
    raw, _ = _box_density(slope, corrected=False)
    t = np.linspace(5.0, 95.0, 19)
    edges = np.concatenate([np.stack([t, np.full_like(t, 0.5)], 1), np.stack([t, np.full_like(t, 99.5)], 1),
                            np.stack([np.full_like(t, 0.5), t], 1), np.stack([np.full_like(t, 99.5), t], 1)])
    middle = np.stack(np.meshgrid(np.linspace(30, 70, 5), np.linspace(30, 70, 5)), -1).reshape(-1, 2)
    for pts in (edges, middle):
        ratio = d(pts) / np.exp(log_pi(pts))
        assert np.mean(ratio) == pytest.approx(1.0, abs=0.06)
    assert np.mean(raw(edges) / np.exp(log_pi(edges))) < 0.7
    corners = np.array([[0.5, 0.5], [99.5, 0.5], [0.5, 99.5], [99.5, 99.5]])
    assert np.mean(d(corners) / np.exp(log_pi(corners))) == pytest.approx(1.0, abs=0.15)
