"""The real-measurement sessions of cases/sessions/ (issue 13 item 3): each loads, its numbers are the reference
file's (read here, independently of the generator), diagnose runs on them and reports the documented fields, and
the validate group "real-data" passes its own checks."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from reconstruct.cli import app
from reconstruct.inputs.observations import ANCHORS, load_session
from reconstruct.inputs.shot import read_toml
from reconstruct.physics import drag
from reconstruct.physics.atmosphere import StandardAtmosphere
from reconstruct.projectiles.bullets import load as load_bullet
from reconstruct.validation import validate
from reconstruct.validation.group import NOT_COMPARED, NOT_REPRODUCED, REPRODUCED
from reconstruct.validation.validation_real_data import (ALL_SESSIONS, RADAR_SESSION, RANGE_TABLE_SESSION,
                                                         SPARK_SESSIONS, group_real_data)

ROOT = Path(__file__).resolve().parents[1]
SESSIONS = ROOT / "cases" / "sessions"
REFERENCE = ROOT.parent / "shared" / "reference"
needs_reference = pytest.mark.skipif(not REFERENCE.is_dir(), reason=f"reference data not at {REFERENCE}")
runner = CliRunner()


def reference_rows(rel: str) -> list[dict]:
    text = (REFERENCE / rel).read_text(encoding="utf-8")
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    return list(csv.DictReader(io.StringIO("\n".join(lines))))


def session_rows(stem: str) -> list[dict]:
    text = (SESSIONS / f"{stem}.csv").read_text(encoding="utf-8")
    return list(csv.DictReader(io.StringIO("\n".join(ln for ln in text.splitlines() if not ln.startswith("#")))))


def air():
    rho, a = StandardAtmosphere(0.0).density_and_sound_speed(np.array([0.0]))
    return float(rho[0]), float(a[0])


# ------------------------------------------------------------------------------------------------ loading
@pytest.mark.parametrize("stem", ALL_SESSIONS)
def test_session_loads_with_a_story_and_a_shipped_or_defined_projectile(stem):
    sess = load_session(SESSIONS / f"{stem}.toml")
    doc = read_toml(SESSIONS / f"{stem}.toml")
    assert len(sess.description) > 300 and "reference" in sess.description
    assert ("bullet" in doc) != ("projectile" in doc)
    if "bullet" in doc:
        assert load_bullet(doc["bullet"]).id == doc["bullet"]
    assert len(sess.observations) == len(session_rows(stem)) >= len(sess.shots) > 0
    assert np.all(np.isfinite(sess.observations.values[:, 4]))   # every row measures a speed


# ------------------------------------------------------------------------------------------------ numbers
SPARK_REF = {"spark_m80_mr1833": ("spark_range/M80_762NATO_BRL_MR1833_table2.csv", "projectile", "M-80", "round",
                                  "YAW_RMS_DEG", 147 * 64.79891e-6, 0.308 * 0.0254),
             "spark_190smk_mr3733": ("spark_range/match762_M118_190SMK_168SMK_BRL_MR3733.csv", "PROJECTILE",
                                     "190 Sierra", "RD", "AT", 12.27e-3, 7.82e-3),
             "spark_m33_mr3810": ("spark_range/M33_50cal_BRL_MR3810.csv", None, None, "RD", "AT", 42.02e-3, 12.95e-3)}


@needs_reference
@pytest.mark.parametrize("stem", sorted(SPARK_REF))
def test_spark_rounds_are_the_reports_rounds(stem):
    rel, col, value, rd, yaw_col, mass, d = SPARK_REF[stem]
    ref = [r for r in reference_rows(rel) if col is None or r[col].strip() == value]
    doc = read_toml(SESSIONS / f"{stem}.toml")
    rows = {r["shot"]: r for r in session_rows(stem)}
    assert len(doc["shots"]) == len(ref) == len(rows)
    rho, a = air()
    for j in (0, len(ref) // 2, len(ref) - 1):       # a few rows, in the report's order
        r, shot = ref[j], doc["shots"][j]
        assert shot["id"].split("-")[0] == r[rd].strip()
        mach, cd = float(r["MACH"]), float(r["CD"])
        assert f"Mach {mach:.3f}, CD {cd:.4f}" in shot["note"]
        if r[yaw_col].strip():
            assert f"yaw {float(r[yaw_col]):g} deg" in shot["note"]
        # the derivation, redone without the generator: constant CD over 100 m; horizontal speed v0 exp(-k x),
        # mid-span = Mach * a; gravity adds a vertical speed ~ g t (up to 0.05 m/s on the speed of a slow round)
        v0 = float(shot["muzzle_velocity"].split()[0])
        k = rho * math.pi * d ** 2 / 4 * cd / (2 * mass)
        row = rows[shot["id"]]
        assert float(row["x_m"]) == 100.0 and row["at"] == "x"
        assert v0 * math.exp(-k * 50.0) == pytest.approx(mach * a, abs=1e-3)
        t = (math.exp(k * 100.0) - 1) / (k * v0)
        assert float(row["v_mps"]) == pytest.approx(math.hypot(v0 * math.exp(-k * 100.0), 9.80665 * t), abs=0.01)
        assert float(row["sigma_v_mps"]) == pytest.approx(0.01 * (v0 - float(row["v_mps"])), abs=1e-3)


@needs_reference
def test_radar_speeds_decelerate_as_the_published_cd():
    ref = reference_rows("radar/lapua_AP492_30cal_radar_cd.csv")
    mach_tab = np.array([float(r["mach"]) for r in ref])
    cd_tab = np.array([float(r["cd"]) for r in ref])
    assert (mach_tab[[0, 8, -1]] == [0.0, 0.875, 5.0]).all() and (cd_tab[[0, 8, -1]] == [0.180, 0.163, 0.210]).all()
    rows = [r for r in session_rows(RADAR_SESSION) if r["shot"] == "1"]
    t = np.array([float(r["t_s"]) for r in rows])
    v = np.array([float(r["v_mps"]) for r in rows])
    rho, a = air()
    m, d = 0.01070, 0.00783
    for i in (1, 4, 7):                          # supersonic samples; gravity's share of dv/dt is < 0.3 %
        dvdt = (v[i + 1] - v[i - 1]) / (t[i + 1] - t[i - 1])
        cd = -2 * m * dvdt / (rho * math.pi * d ** 2 / 4 * v[i] ** 2)
        assert cd == pytest.approx(np.interp(v[i] / a, mach_tab, cd_tab), rel=0.01)


@needs_reference
def test_ap492_bc_is_derived_from_the_radar_table():
    ref = reference_rows("radar/lapua_AP492_30cal_radar_cd.csv")
    mach_tab = np.array([float(r["mach"]) for r in ref])
    cd_tab = np.array([float(r["cd"]) for r in ref])
    g7 = drag.standard("G7")
    pts = (1.5, 1.6, 1.8, 2.0, 2.2, 2.6)
    i7 = np.mean([np.interp(x, mach_tab, cd_tab) / float(g7.cd(np.array([x]))[0]) for x in pts])
    bullet = load_bullet("lapua-30-ap492-10-7g")
    assert bullet.drag_function == "G7"
    assert bullet.bc == pytest.approx(drag.sectional_density(0.01070, 0.00783) / i7, abs=5e-4)


@needs_reference
def test_range_table_rows_are_the_1935_table():
    ref = reference_rows("reference_outputs/us_16in_gun_1935_range_table.csv")
    doc = read_toml(SESSIONS / f"{RANGE_TABLE_SESSION}.toml")
    rows = session_rows(RANGE_TABLE_SESSION)
    assert len(ref) == len(rows) == len(doc["shots"]) == 27
    for j in (0, 13, 26):
        r, row, shot = ref[j], rows[j], doc["shots"][j]
        assert row["shot"] == shot["id"] == r["range_yd"]
        assert float(row["x_m"]) == pytest.approx(int(r["range_yd"]) * 0.9144, abs=1e-3)
        assert float(row["t_s"]) == float(r["tof_s"])
        assert float(row["v_mps"]) == pytest.approx(float(r["striking_vel_fps"]) * 0.3048, abs=1e-4)
        assert float(row["y_m"]) == 0.0 and row["at"] == "y_desc"
        dep = int(r["departure_deg"]) + float(r["departure_min"]) / 60
        assert float(shot["quadrant_elevation"].split()[0]) == pytest.approx(dep, abs=1e-5)
    sess = load_session(SESSIONS / f"{RANGE_TABLE_SESSION}.toml")
    assert sess.projectile.mass == pytest.approx(2100 * 0.45359237)
    assert sess.shots[0].muzzle_velocity == pytest.approx(2600 * 0.3048)
    assert all(ANCHORS[a] == "y_desc" for a in sess.observations.anchor)


# ------------------------------------------------------------------------------------------------ diagnose
DOCUMENTED = ("session", "verdict", "fit_quality", "placement", "numerics", "outliers", "duplicates", "excluded_rows",
              "unreached_rows", "candidates_tried", "warnings", "nominal", "candidates", "not_applicable", "selected",
              "selected_detail", "indistinguishable", "confounded", "conclusion", "gain", "provenance")


def _diagnose_json(stem: str, *extra: str) -> dict:
    r = runner.invoke(app, ["diagnose", str(SESSIONS / f"{stem}.toml"), "--json", *extra])
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def _check_documented(res: dict, stem: str) -> None:
    for key in DOCUMENTED:
        assert key in res, key
    assert res["verdict"] in ("explained", "no_discrepancy", "not_explained", "no_candidate")
    obs = load_session(SESSIONS / f"{stem}.toml").observations
    assert res["nominal"]["n"] == int(obs.compared.sum())            # every compared value, none dropped
    if stem.startswith("spark"):                                      # a spark range measures speeds only
        assert res["nominal"]["n"] == int(np.isfinite(obs.values[:, 4]).sum())
    for c in res["selected_detail"]:
        assert set(c["parameters"]) == set(c["standard_errors"])


def test_diagnose_runs_on_a_spark_session_and_reports_the_documented_fields():
    res = _diagnose_json("spark_m855_mr3476", "--no-held-out")
    _check_documented(res, "spark_m855_mr3476")
    assert res["conclusion"] and res["session"]


@pytest.mark.slow
@pytest.mark.parametrize("stem", ALL_SESSIONS)
def test_diagnose_runs_on_every_real_session(stem):
    _check_documented(_diagnose_json(stem), stem)


# ------------------------------------------------------------------------------------------------ validate
@pytest.fixture(scope="module")
def real_group():
    return group_real_data()


def test_validate_group_is_registered():
    assert "real-data" in validate.GROUPS
    assert list(validate.GROUPS)[-1] == "real-data"   # appended: the other groups' order is unchanged


def test_validate_group_rows(real_group):
    g = real_group
    rows = {r.quantity: r for r in g.rows}
    assert g.name == "real-data" and g.compared == sum(r.status != NOT_COMPARED for r in g.rows)
    scales = {q.split(":")[0]: r.ours for q, r in rows.items() if "drag scale fitted" in q}
    assert len(scales) == len(SPARK_SESSIONS) + 1
    # BCs derived in bullets_db from these very low-yaw rounds: the fitted scale is small
    for name in ("M118", "SS-109", "Ball M33"):
        assert abs(scales[name]) < 2.0, (name, scales[name])
    # the 190 SMK's Litz G7 BC 0.268 against the 1988 lot's 0.249 (bullets_db's own note): about +7.6 % drag
    assert 5.0 < scales["190 Sierra"] < 10.0
    # the yawing rounds carry yaw drag the point mass lacks: never all reproduced
    for q, r in rows.items():
        if q.endswith("all rounds within 2 sigma after it"):
            assert r.status == NOT_REPRODUCED and r.ours < r.paper
    # the range table: every range within 1 % with sjjf's KD6 x 0.996695 in the ICAO atmosphere
    ranges = [r for q, r in rows.items() if q.startswith("16-in") and q.endswith(": range")]
    assert len(ranges) == 27 and all(r.status == REPRODUCED for r in ranges)
    assert max(abs(r.diff_pct) for r in ranges) < 0.6
    # striking velocities 1.6-2.9 % slow: the terminal data the table derived rather than measured
    strike = [r for q, r in rows.items() if q.endswith("striking velocity")]
    assert all(-3.5 < r.diff_pct < -1.0 for r in strike)


def test_validate_only_real_data_json():
    r = runner.invoke(app, ["validate", "--only", "real-data", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    (g,) = doc["groups"]
    assert g["name"] == "real-data" and g["compared"] > g["reproduced"] > 0
    assert g["diagnosis"]["selected"] is None and "docs/diagnose_real_data.md" in g["diagnosis"]["conclusion"]
