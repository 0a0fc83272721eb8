"""Refinement of the inverse solve's final candidates with the modified point-mass (and 6-DOF) model."""

import json
import math

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from reconstruct.projectiles import bullets
from reconstruct.physics.atmosphere import StandardAtmosphere
from reconstruct.errors import InputError
from reconstruct.inverse import solve
from reconstruct.inputs.scene import case_from_dict
from reconstruct.inputs.shot import Launch, ModelSettings, Shot
from reconstruct.flight.solvers.mpm import simulate_mpm

BID = "mccoy-308-168-sierra-m852"     # has a twist and a 6-DOF aero set
MV = 792.48


def q(v, unit):
    return f"{float(v):.9g} {unit}"


def mpm_truth(R=700.0, az_deg=30.0, qe_deg=0.5, h=1.5):
    """Fire the MPM forward (the projectile's own drag curve, fine step) from (0, 0, h) and take the state at
    R downrange: the true impact point and direction, and the truth to recover."""
    proj = bullets.load(BID)
    az, qe = math.radians(az_deg), math.radians(qe_deg)
    shot = Shot(proj, StandardAtmosphere(), Launch(MV, qe, az, muzzle_height=h),
                model=ModelSettings(method="rk4", dt=5e-4, ranges=(0.0, R)))
    tr = simulate_mpm(shot, drag="projectile")
    x, y, z = tr.pos[-1]
    fwd = np.array([math.sin(az), math.cos(az), 0.0])
    right = np.array([math.cos(az), -math.sin(az), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    S = np.array([0.0, 0.0, h])
    P = S + x * fwd + y * up + z * right
    v = tr.vel[-1, 0] * fwd + tr.vel[-1, 1] * up + tr.vel[-1, 2] * right
    return S, P, v / np.linalg.norm(v), az_deg, z


def truth_doc(P, d, bullet=BID, min_range="100 m"):
    return {"bullet": bullet, "case": {"id": "mpm-truth", "title": "made with MPM"},
            "launch": {"muzzle_velocity": q(MV, "m/s"), "muzzle_velocity_sigma": "0.5 m/s"},
            "evidence": [{"id": "E1", "position": [q(c, "m") for c in P], "position_sigma": "1 mm",
                          "azimuth": q(math.degrees(math.atan2(d[0], d[1])) % 360, "deg"),
                          "path_angle": q(math.degrees(math.asin(d[2])), "deg"), "angle_sigma": "0.005 deg"}],
            "constraints": {"ground_height": "0 m", "muzzle_height": ["1.45 m", "1.55 m"], "min_range": min_range,
                            "max_range": "900 m"}}


@pytest.fixture(scope="module")
def truth():
    return mpm_truth()


def test_mpm_refinement_moves_the_azimuth_toward_an_mpm_truth(truth):
    S, P, d, az_true, drift = truth
    assert 0.05 < drift < 0.3                  # right-hand twist: the true path drifts right by ~0.1 m at 700 m
    res = solve(case_from_dict(truth_doc(P, d), "sim"), 2000, seed=1, model="mpm", refine_candidates=64)
    assert res.status == "ok"
    sh, rf = res.summary["shooter"], res.summary["refinement"]
    assert rf["model"] == "mpm" and rf["status"] == "ok" and rf["converged"] == rf["candidates"]
    assert rf["final_miss_m"]["max"] < 1e-3
    err_pm = abs(sh["azimuth_deg"] - az_true)
    err_ref = abs(rf["shooter"]["azimuth_deg"] - az_true)
    assert err_pm > 0.01                       # the point-mass azimuth of fire is off by the path's turn (~0.024 deg)
    assert err_ref < 0.2 * err_pm, (err_pm, err_ref)
    # the refined path, fired with the point-mass angles, strikes to the right by about the true spin drift
    assert rf["point_mass_angles_miss_m"]["lateral"]["median"] == pytest.approx(drift, rel=0.2)
    assert rf["change_from_point_mass"]["azimuth_deg"]["median"] < 0      # aim left to correct a right drift
    # across the line of fire, the refined muzzle is nearer the truth than the point-mass one
    across = np.array([math.cos(math.radians(az_true)), -math.sin(math.radians(az_true))])
    off_pm = abs((np.array(sh["position_m"][:2]) - S[:2]) @ across)
    off_ref = abs((np.array(rf["shooter"]["position_m"][:2]) - S[:2]) @ across)
    assert off_ref < 0.5 * off_pm, (off_pm, off_ref)


def test_point_mass_is_the_main_result_without_refinement(truth):
    S, P, d, _, _ = truth
    case = case_from_dict(truth_doc(P, d), "sim")
    a = solve(case, 1000, seed=2)
    b = solve(case, 1000, seed=2, model="mpm", refine_candidates=16)
    assert "refinement" not in a.summary
    assert a.summary["shooter"]["position_m"] == b.summary["shooter"]["position_m"]


@pytest.mark.parametrize("doc_change, field", [
    (lambda d: d.update(bullet="generic-9mm-124-jhp"), "bullet.twist"),
    (lambda d: (d.pop("bullet"), d.update(projectile={"mass": "168 gr", "diameter": "0.308 in", "bc": 0.218,
                                                      "drag_function": "G7", "twist": "12 in"})), "projectile.aero"),
])
def test_unsuitable_projectile_is_a_clear_error(truth, doc_change, field):
    _, P, d, _, _ = truth
    doc = truth_doc(P, d)
    doc_change(doc)
    case = case_from_dict(doc, "case.toml")
    with pytest.raises(InputError) as ei:
        solve(case, 500, model="mpm")
    assert ei.value.field == field
    assert "mpm" in str(ei.value)


def _write_case(path, doc):
    def val(v):
        return json.dumps(v)
    lines = [f"bullet = {val(doc['bullet'])}", "[case]", 'id = "mpm-truth"', 'title = "made with MPM"', "[launch]"]
    lines += [f"{k} = {val(v)}" for k, v in doc["launch"].items()]
    lines += ["[constraints]"] + [f"{k} = {val(v)}" for k, v in doc["constraints"].items()]
    for e in doc["evidence"]:
        lines += ["[[evidence]]"] + [f"{k} = {val(v)}" for k, v in e.items()]
    path.write_text("\n".join(lines) + "\n")


def test_cli_json_carries_the_refinement_and_rejects_unsuitable_bullets(tmp_path, truth):
    from reconstruct.cli.solve import register
    app = typer.Typer()
    register(app)
    app.command("noop")(lambda: None)
    _, P, d, _, _ = truth
    f = tmp_path / "case.toml"
    _write_case(f, truth_doc(P, d))
    r = CliRunner().invoke(app, ["solve", str(f), "--samples", "1000", "--model", "mpm", "--refine-candidates", "16",
                                 "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    rf = out["refinement"]
    assert rf["model"] == "mpm" and rf["candidates"] >= 8
    for k in ("position_m", "azimuth_deg", "quadrant_elevation_deg"):
        assert k in rf["shooter"]
    assert "azimuth_deg" in rf["change_from_point_mass"]
    assert "quadrant_elevation_deg" in rf["launch_angles_from_point_mass_muzzle"]
    assert out["provenance"]["settings"]["model"] == "mpm"
    bad = truth_doc(P, d, bullet="generic-9mm-124-jhp")
    _write_case(f, bad)
    r = CliRunner().invoke(app, ["solve", str(f), "--samples", "1000", "--model", "6dof", "--json"])
    assert r.exit_code == 2
    assert "bullet.twist" in r.output and r.stdout.strip() == "" or "bullet.twist" in r.output


@pytest.mark.slow
def test_6dof_refinement_runs_and_agrees_with_mpm_on_the_azimuth():
    S, P, d, az_true, _ = mpm_truth(R=300.0, qe_deg=0.2)
    case = case_from_dict(truth_doc(P, d), "sim")
    a = solve(case, 1000, seed=3, model="mpm", refine_candidates=16)
    b = solve(case, 1000, seed=3, model="6dof", refine_candidates=16)
    ra, rb = a.summary["refinement"], b.summary["refinement"]
    assert rb["status"] == "ok"
    assert abs(rb["shooter"]["azimuth_deg"] - ra["shooter"]["azimuth_deg"]) < 0.01
