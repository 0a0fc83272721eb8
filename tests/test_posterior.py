"""The honest posterior of issue 11: the stated prior, the Jacobian weights, PSIS, HPD polygons, one answer."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from test_inverse import PISTOL, RIFLE, independent_shooters, make_doc, rod_item  # noqa: E402

from reconstruct.errors import InputError  # noqa: E402
from reconstruct.inputs.scene import case_from_dict, direction_from_angles  # noqa: E402
from reconstruct.inverse import in_region, solve  # noqa: E402
from reconstruct.inverse.regions import hpd_regions, in_part  # noqa: E402
from reconstruct.inverse.weights import psis  # noqa: E402
from reconstruct.projectiles import bullets  # noqa: E402


def pistol_doc(prior=None, **cons):
    d = direction_from_angles(np.radians(30.0), np.radians(-2.0))
    c = {"ground_height": "0 m", "muzzle_height": ["1.2 m", "1.8 m"], "max_range": "80 m", **cons}
    doc = make_doc(PISTOL, 350.0, 10.0, [rod_item([0.0, 0.0, 0.8], d, 0.005, 1.0)], c)
    if prior is not None:
        doc["prior"] = prior
    return doc


@pytest.fixture(scope="module")
def pistol_res():
    return solve(case_from_dict(pistol_doc(), "sim"), 4000, seed=3)


# ---------------------------------------------------------------------------------------------------------------
# [prior]
# ---------------------------------------------------------------------------------------------------------------
def test_default_prior_is_stated_in_the_output(pistol_res):
    pr = pistol_res.summary["shooter"]["prior"]
    assert pr["kind"] == "uniform-area" and pr["stated_in_case"] is False and "plan area" in pr["meaning"]


@pytest.mark.parametrize("table, field", [({"kind": "uniform"}, "prior.kind"), ({"kind": "map"}, "prior.file"),
                                          ({"kind": "uniform-range", "file": "x.csv"}, "prior.file"),
                                          ({"kind": "uniform-area", "shape": 1}, "prior.shape")])
def test_bad_prior_tables_name_the_field(table, field):
    with pytest.raises(InputError) as e:
        case_from_dict(pistol_doc(prior=table), "case.toml")
    assert field in str(e.value) and "case.toml" in str(e.value)


def test_prior_map_errors_name_the_file(tmp_path):
    m = tmp_path / "map.csv"
    m.write_text("e_m,n_m,density\n0,0,1\n10,0,-1\n0,10,1\n10,10,1\n")
    with pytest.raises(InputError) as e:
        case_from_dict(pistol_doc(prior={"kind": "map", "file": str(m)}), "case.toml")
    assert "map.csv" in str(e.value) and "non-negative" in str(e.value)
    m.write_text("e_m,n_m,u_m\n0,0,1\n")
    with pytest.raises(InputError) as e:
        case_from_dict(pistol_doc(prior={"kind": "map", "file": str(m)}), "case.toml")
    assert "e_m,n_m,density" in str(e.value)


def test_a_prior_map_confines_the_posterior(tmp_path, pistol_res):
    """A map that allows only a band of ranges: every weighted solution lies where the map is positive, and the
    region is inside the band (up to the map's bilinear edge)."""
    sh0 = pistol_res.summary["shooter"]
    lo, hi = sh0["intervals"]["range_m"]["50"]
    mid = 0.5 * (lo + hi)
    # a map over the plane: density 1 within +-5 m of the median range from the impact, 0 elsewhere
    g = np.linspace(-100, 100, 201)
    lines = ["e_m,n_m,density"]
    for e in g:
        for n in g:
            lines.append(f"{e:g},{n:g},{1.0 if abs(math.hypot(e, n) - mid) < 5 else 0.0:g}")
    m = tmp_path / "band.csv"
    m.write_text("\n".join(lines) + "\n")
    res = solve(case_from_dict(pistol_doc(prior={"kind": "map", "file": str(m)}), "sim"), 4000, seed=3)
    sh = res.summary["shooter"]
    assert sh["prior"]["kind"] == "map" and sh["prior"]["stated_in_case"]
    w = res.solutions["weight"]
    r = res.solutions["range_m"][w > 0]
    assert r.min() > mid - 6.5 and r.max() < mid + 6.5
    assert sh["intervals"]["range_m"]["95"][1] - sh["intervals"]["range_m"]["95"][0] < 13.0


# ---------------------------------------------------------------------------------------------------------------
# weights
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("proj, mv, pa, band, rmax, sig", [
    (PISTOL, 350.0, -2.0, ["1.2 m", "1.8 m"], "80 m", 0.3),      # one branch
    (RIFLE, 800.0, -0.6, ["1.0 m", "1.6 m"], "1200 m", 0.1)])    # long range, near the flat-fire fold
def test_jacobian_matches_independent_finite_differences(proj, mv, pa, band, rmax, sig):
    """dR/dpsi in each solution's weight (from the predictor table) against ranges found independently by
    tight-tolerance DOPRI5 bisection at psi +- 0.02 deg (tests/test_inverse.independent_shooters), near branch."""
    doc = make_doc(proj, mv, 5.0, [rod_item([0.0, 0.0, 1.0], direction_from_angles(0.3, math.radians(pa)),
                                            0.001, sig)],
                   {"ground_height": "0 m", "muzzle_height": band, "max_range": rmax})
    res = solve(case_from_dict(doc, "sim"), 400, seed=2)
    sol = res.solutions
    ok = np.nonzero((sol["weight"] > 0) & (sol["branch"] == 0))[0][:10]
    assert ok.size >= 6
    R, psi = sol["range_m"][ok], np.radians(sol["impact_path_angle_deg"][ok])
    got = np.exp(sol["log_jacobian"][ok]) * np.cos(psi) / R       # |dR/dpsi|
    p = bullets.projectile_from_table(proj, source="test")
    az = np.radians(sol["impact_azimuth_deg"][ok])
    P = np.stack([sol["impact_e_m"][ok], sol["impact_n_m"][ok], sol["impact_u_m"][ok]], 1)
    mvs, h = sol["muzzle_velocity_mps"][ok], sol["muzzle_height_m"][ok]
    d = math.radians(0.02)
    Rs = []
    for s in (+1, -1):
        S, _ = independent_shooters(p, P, direction_from_angles(az, psi + s * d), mvs, h)
        Rs.append(np.hypot(S[:, 0] - P[:, 0], S[:, 1] - P[:, 1]))
    ref = np.abs(Rs[0] - Rs[1]) / (2 * d)
    # the bisection's root is the near one while both neighbours have a near root: compare where it is continuous
    cont = np.abs(Rs[0] - Rs[1]) < 0.2 * R
    assert cont.sum() >= 5
    np.testing.assert_allclose(got[cont], ref[cont], rtol=0.02)


def test_psis_recovers_a_known_pareto_tail():
    rng = np.random.default_rng(1)
    for alpha in (2.0, 5.0):
        _, k = psis(np.log(rng.pareto(alpha, 20000) + 1.0))
        assert abs(k - 1.0 / alpha) < 0.1
    lw, k = psis(0.1 * rng.standard_normal(20000))
    assert k < 0.2 and np.isclose(np.exp(lw).sum(), 1.0)


def test_psis_tames_a_heavy_tail_without_moving_the_bulk():
    rng = np.random.default_rng(2)
    lw = np.log(rng.pareto(0.8, 5000) + 1.0)            # infinite-variance weights
    sm, k = psis(lw)
    assert k > 0.7                                      # reported as unreliable
    raw = np.exp(lw - lw.max())
    assert np.exp(sm).max() <= raw.max() / raw.sum() + 1e-12   # never above the largest raw weight
    # the bulk (all but the tail) keeps its relative weights
    o = np.argsort(lw)[: 4000]
    np.testing.assert_allclose(np.exp(sm[o]) / np.exp(sm[o]).sum(), raw[o] / raw[o].sum(), rtol=1e-9)


# ---------------------------------------------------------------------------------------------------------------
# regions
# ---------------------------------------------------------------------------------------------------------------
def test_hpd_of_a_known_density_holds_its_mass_and_area():
    """Samples of a known plan density: uniform in a wedge 100-200 m x 2 deg, every sample weight 1. The 95 % HPD
    region of a uniform density is the wedge less 5 % of its area: check area and mass."""
    rng = np.random.default_rng(0)
    n = 40000
    r = np.sqrt(rng.uniform(100 ** 2, 200 ** 2, n))      # uniform per area
    b = np.radians(rng.uniform(-1.0, 1.0, n))
    e, nn = r * np.sin(b), r * np.cos(b)
    reg = hpd_regions(e, nn, np.ones(n), np.zeros(n, int), (0.95, 0.5), (0.0, 0.0))
    wedge = math.radians(2.0) / 2 * (200 ** 2 - 100 ** 2)
    assert reg[0.95]["mass_in_polygons"] == pytest.approx(0.95, abs=0.01)
    assert reg[0.5]["mass_in_polygons"] == pytest.approx(0.5, abs=0.02)
    # a smoothed uniform: the 95 % region is close to 95 % of the wedge (the kernel rounds the corners)
    assert 0.85 * wedge < reg[0.95]["area_m2"] < 1.02 * wedge


@pytest.mark.parametrize("corrected", [True, False])
def test_hpd_region_of_a_density_cut_by_a_limit_is_the_smallest(corrected, monkeypatch):
    """A density per plan area rising linearly with range, (r - 100 m), over 100-200 m and +-1 deg, cut by a
    max-range limit at 200 m where it is highest: its 50 % HPD region is the wedge from r50 = 174.6 m (quadrature) to
    the limit, 166.1 m^2. A kernel estimate sags at the limit, so its densest part moves inward and the region grows
    (+8 %); divided by the kernel's share inside the admissible area it is the wedge. The correction off
    (EDGE_SHARE_FLOOR huge: every share below it) shows the test can fail."""
    import reconstruct.inverse.regions as regions
    from scipy import integrate, optimize
    if not corrected:
        monkeypatch.setattr(regions, "EDGE_SHARE_FLOOR", 1e9)
    rng = np.random.default_rng(1)
    r = rng.uniform(100, 200, 20000)
    r = r[rng.uniform(0, 1, r.size) < (r - 100) * r / (100 * 200)][:2000]   # radial pdf (r - 100) r
    b = np.radians(rng.uniform(-1, 1, r.size))
    reg = hpd_regions(r * np.sin(b), r * np.cos(b), np.ones(r.size), np.zeros(r.size, int), (0.5,), (0.0, 0.0),
                      admissible=lambda E, N: np.hypot(E, N) <= 200.0)
    f = lambda x: (x - 100) * x  # noqa: E731
    total = integrate.quad(f, 100, 200)[0]
    r50 = optimize.brentq(lambda a: integrate.quad(f, a, 200)[0] / total - 0.5, 100, 200)
    wedge = math.radians(2.0) / 2 * (200 ** 2 - r50 ** 2)
    if corrected:
        assert reg[0.5]["area_m2"] == pytest.approx(wedge, rel=0.04)
    else:
        assert reg[0.5]["area_m2"] > 1.05 * wedge


def test_regions_hold_their_mass_and_stay_where_solutions_are(pistol_res):
    sh = pistol_res.summary["shooter"]
    sol = pistol_res.solutions
    w = sol["weight"] / sol["weight"].sum()
    xy = np.stack([sol["e_m"], sol["n_m"]], 1)
    for key, lvl in (("region", 0.95), ("region_50", 0.5)):
        reg = sh[key]
        assert reg["level"] == lvl and reg["parts"] and "polygon_m" in reg["parts"][0]
        inside = np.zeros(len(w), bool)
        for p in reg["parts"]:
            inside |= in_part(p, xy)
        assert w[inside].sum() == pytest.approx(lvl, abs=0.02)
        # never behind the impact (the first impact is the origin of the wedge) nor beyond the range limit
        P0 = np.array([0.0, 0.0])
        for p in reg["parts"]:
            V = np.asarray(p["polygon_m"])
            r = np.hypot(*(V - P0).T)
            assert r.max() <= 80.0 + 1e-3
            fwd = direction_from_angles(np.radians(30.0), 0.0)[:2]
            assert (V @ fwd < 0).all()                  # every vertex on the shooter's side of the impact


def test_ellipses_are_a_labelled_summary(pistol_res):
    el = pistol_res.summary["shooter"]["ellipses"]
    assert "summary" in el["meaning"] and "semi-axes" in el["meaning"]
    assert el["95"]["parts"][0]["semi_major_m"] >= el["95"]["parts"][0]["semi_minor_m"]


# ---------------------------------------------------------------------------------------------------------------
# one answer
# ---------------------------------------------------------------------------------------------------------------
def test_headline_describes_one_point(pistol_res):
    sh = pistol_res.summary["shooter"]
    pos = np.array(sh["position_m"])
    P0 = np.array([0.0, 0.0, 0.8])
    assert sh["range_m"] == pytest.approx(math.hypot(*(pos - P0)[:2]), abs=0.02)
    assert sh["muzzle_height_m"] == pytest.approx(pos[2], abs=0.01)         # flat ground at 0
    # the range is the posterior median of the main branch
    b = next(x for x in sh["branches"] if x["branch"] == sh["main_branch"])
    assert sh["range_m"] == pytest.approx(b["intervals"]["range_m"]["median"], rel=0.01)
    assert sh["headline"]["kind"] == "one answer" and "one point" in sh["headline"]["method"]


def test_two_possibilities_when_no_branch_dominates():
    """A near-level rifle shot into a wall at the height of the band's bottom, arriving 0.5 deg down: a near place
    (firing slightly down) and a far one (firing slightly up), separated by the fold. Under a prior uniform in range
    both branches hold mass; the headline then gives both with their probabilities, which
    are the branch masses, and the intervals cover the whole posterior."""
    d = direction_from_angles(0.0, math.radians(-0.5))
    doc = make_doc(RIFLE, 800.0, 5.0, [rod_item([0.0, 0.0, 1.0], d, 0.005, 0.05)],
                   {"ground_height": "0 m", "muzzle_height": ["1.0 m", "1.8 m"], "max_range": "1500 m"})
    doc["prior"] = {"kind": "uniform-range"}
    res = solve(case_from_dict(doc, "sim"), 4000, seed=1)
    sh = res.summary["shooter"]
    masses = sorted((b["mass"] for b in sh["branches"]), reverse=True)
    assert len(masses) >= 2 and masses[0] < 0.9
    hl = sh["headline"]
    assert hl["kind"].endswith("possibilities")
    ps = hl["possibilities"]
    assert ps[0]["probability"] == pytest.approx(masses[0]) and ps[1]["probability"] == pytest.approx(masses[1])
    assert ps[0]["range_m"] != pytest.approx(ps[1]["range_m"], rel=0.05)
    # the whole-posterior range interval spans both branches
    lo, hi = sh["intervals"]["range_m"]["95"]
    assert lo < min(p["range_m"] for p in ps) and hi > max(p["range_m"] for p in ps)
    # and the sensitivity line reports the other prior
    alt = sh["prior_sensitivity"][0]
    assert alt["prior"] == "uniform-area" and alt["region_95_area_m2"] > 0
    # uniform-area favours far ranges: more mass on the far branch than under uniform-range
    far = max(b["branch"] for b in sh["branches"])
    assert alt["branch_masses"][far] > next(b["mass"] for b in sh["branches"] if b["branch"] == far)


def test_truth_inside_region_for_a_noise_free_scene():
    """Evidence exactly from a truth: the truth lies inside the 95 % region and the 50 % region's area is smaller."""
    rifle = bullets.projectile_from_table(RIFLE, source="test")
    P = np.array([[5.0, 3.0, 1.2]])
    D = direction_from_angles(np.array([1.0]), np.radians([-0.4]))
    S, _ = independent_shooters(rifle, P, D, np.array([800.0]), np.array([1.5]))
    doc = make_doc(RIFLE, 800.0, 5.0, [rod_item(P[0], D[0], 0.005, 0.25)],
                   {"ground_height": "0 m", "muzzle_height": ["1.0 m", "1.8 m"], "max_range": "1000 m"})
    sh = solve(case_from_dict(doc, "sim"), 4000, seed=5).summary["shooter"]
    assert in_region(sh["region"], S[0, :2])
    assert sh["region_50"]["area_m2"] < sh["region"]["area_m2"]


def _arrival_angles(proj, R, h, mv, zP, ground=0.0):
    """Arrival path angle at the wall R downrange (height zP) of the low-angle path from a muzzle h above the ground:
    forward RK4 (dt 1 ms) with Newton on QE — no backward table, no Jacobian."""
    from reconstruct.flight.integrate import Event, integrate
    from reconstruct.flight.solvers.point_mass import PointMass
    from reconstruct.inverse import _Shifted
    from reconstruct.physics.atmosphere import StandardAtmosphere
    model = PointMass(proj, _Shifted(StandardAtmosphere(), 0.0), None)
    ev = Event("x", lambda t, y, i: y[:, 0] - R[i], terminal=True, direction=1)

    def fly(qe):
        y0 = np.zeros((R.size, 6))
        y0[:, 1] = ground + h
        y0[:, 3] = mv * np.cos(qe)
        y0[:, 4] = mv * np.sin(qe)
        return integrate(model, 0.0, y0, 3.0, method="rk4", dt=1e-3, events=[ev]).events["x"].y

    qe = np.arctan2(zP - (ground + h), R)
    for _ in range(4):
        y, y2 = fly(qe), fly(qe + 1e-5)
        qe = qe - (y[:, 1] - zP) / ((y2[:, 1] - y[:, 1]) / 1e-5)
    y = fly(qe)
    return np.arctan2(y[:, 4], y[:, 3])


def test_range_posterior_matches_quadrature_through_the_fold():
    """A near-level rifle shot into a wall (near and far places fit): the solver's weighted range posterior against
    the posterior computed directly by quadrature over range x muzzle height x muzzle velocity, with the arrival
    angle of each grid point from a forward shot (prior uniform in range). No hole at the fold, the right branch
    masses: the two CDFs agree to 0.04 (Kolmogorov distance)."""
    psi_m, sig = math.radians(-0.3), math.radians(0.1)
    d = direction_from_angles(0.0, psi_m)
    doc = make_doc(RIFLE, 800.0, 5.0, [rod_item([0.0, 0.0, 1.0], d, 0.001, math.degrees(sig))],
                   {"ground_height": "0 m", "muzzle_height": ["1.0 m", "1.8 m"], "min_range": "50 m",
                    "max_range": "1500 m"})
    doc["prior"] = {"kind": "uniform-range"}
    res = solve(case_from_dict(doc, "sim"), 20000, seed=11)
    sol = res.solutions
    w = sol["weight"]
    assert sol["range_m"][w > 0].max() < 700.0           # (the likelihood is negligible beyond: the grid ends there)
    # quadrature: R on a 10 m grid, h by the midpoint rule (8), mv by Gauss-Hermite (3 nodes)
    rifle = bullets.projectile_from_table(RIFLE, source="test")
    Rg = np.arange(55.0, 700.0, 10.0)
    hg = 1.0 + 0.8 * (np.arange(8) + 0.5) / 8
    xg, wg = np.polynomial.hermite_e.hermegauss(3)
    RR, HH, MM = np.meshgrid(Rg, hg, 800.0 + 5.0 * xg, indexing="ij")
    psi = _arrival_angles(rifle, RR.ravel(), HH.ravel(), MM.ravel(), 1.0).reshape(RR.shape)
    L = np.exp(-0.5 * ((psi - psi_m) / sig) ** 2)
    p = (L * wg[None, None, :]).sum(axis=(1, 2))            # uniform in range: no further factor
    cdf_q = np.cumsum(p) / p.sum()
    # the solver's CDF at the grid cells' upper edges
    o = np.argsort(sol["range_m"])
    r_s, c_s = sol["range_m"][o], np.cumsum(w[o]) / w.sum()
    cdf_s = np.interp(Rg + 5.0, r_s, c_s, left=0.0, right=1.0)
    ks = float(np.max(np.abs(cdf_s - cdf_q)))
    assert ks < 0.03, ks
    # both places carry mass in both
    # the fold: the posterior is one continuous stretch of range here (no valley between near and far), so one
    # branch, whose 95 % interval spans both sides of the fold
    lo, hi = res.summary["shooter"]["intervals"]["range_m"]["95"]
    assert lo < 120 and hi > 450
