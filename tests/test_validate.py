"""`validate` reproduces independent published tables; its rows are computed, never typed in."""

import json

import pytest
from typer.testing import CliRunner

from reconstruct.validation import validate
from reconstruct.validation.group import GroupDiagnosis
from reconstruct.cli import app


def test_gehtsoft_peer_tables_reproduced():
    for name in ("g1_nowind", "g7_nowind"):
        g = validate.group_gehtsoft(name)
        assert len(g.rows) == 60
        misses = [r for r in g.rows if r.status != "reproduced"]
        assert not misses, misses


def test_status_reflects_the_miss():
    g = validate.Group("x", "x", [], "1 %")
    g.add("a", 100.0, 100.5, rel_tol=0.01)
    g.add("b", 100.0, 102.0, rel_tol=0.01)
    assert [r.status for r in g.rows] == ["reproduced", "not reproduced"]
    assert g.rows[1].diff_pct == 2.0


def test_validate_cli_json_one_group():
    r = CliRunner().invoke(app, ["validate", "--json", "--only", "peer-gehtsoft-g7_nowind"])
    assert r.exit_code == 0, r.output
    obj = json.loads(r.stdout)
    assert obj["groups"][0]["reproduced"] == 60
    r = CliRunner().invoke(app, ["validate", "--only", "no-such-group"])
    assert r.exit_code != 0


def test_seed002_table4_within_0p2_percent_under_paper_assumptions():
    g = validate.GROUPS["seed002-table4"]()
    assert g.compared == 21
    for r in g.rows:
        assert r.status == "reproduced", r
        assert abs(r.diff_pct) < 0.2
        # the full model (G1 BCs read as G1, real atmosphere) flies much shorter for the Sierra bullets
    full_b2 = [r for r in g.rows if r.quantity == "B2 range"][0].full
    assert full_b2 < 0.9 * 5245.051


def test_seed002_flat_fire_table_not_reproduced_at_the_stated_angle():
    g = validate.GROUPS["seed002-table7"]()
    assert g.reproduced == 0  # at 12' no bullet flies 3000 yd: the paper's angle is not what it states


def test_seed001_table4_reference_tof_reproduced_ranges_not():
    g = {r.quantity: r for r in validate.GROUPS["seed001-table4"]().rows}
    assert g["996.1 m/s ref.[4] Cd 0.2297: time of flight"].status == "reproduced"
    assert g["996.1 m/s ref.[4] Cd 0.2297: range"].status == "not reproduced"


def test_validate_hands_unreproduced_tables_to_diagnosis():
    """Seed 002 Table 8 cannot be reproduced at its stated angles; the diagnosis must name the cause itself."""
    g = validate.run_all(only="seed002-table8")[0]
    assert g.reproduced == 0
    assert g.diagnosis.selected == ["angle_unit_slip"]
    assert "rad" in g.diagnosis.conclusion


def test_reproduced_group_is_not_diagnosed_and_undiagnosable_says_why():
    g = validate.run_all(only="seed002-table4")[0]
    assert g.diagnosis is None and "diagnosis" not in g.to_json()
    g = validate.run_all(only="seed002-table3")[0]
    assert g.diagnosis.selected is None and "not passed" in g.diagnosis.conclusion


def test_group_json_is_the_documented_format():
    """`validate --json` objects: the members in their documented order; `full`, `paper_text` and `diagnosis`
    only where a group has them."""
    g = validate.Group("x", "title", ["a"], "1 %")
    g.add("plain", 10.0, 10.05, "m", rel_tol=0.01)
    g.add("with full", 10.0, 11.0, "m", rel_tol=0.01, full=9.5)
    g.add("quoted", None, 3.0, "m", note="n", paper_text="1 / 2")
    obj = g.to_json()
    assert list(obj) == ["name", "title", "assumptions", "tolerance", "reproduced", "compared", "rows", "notes"]
    assert (obj["reproduced"], obj["compared"]) == (1, 2)
    base = ["quantity", "paper", "ours", "unit", "diff", "diff_pct", "status", "note"]
    assert [list(r) for r in obj["rows"]] == [base, base + ["full"], base + ["paper_text"]]
    assert obj["rows"][1]["full"] == 9.5 and obj["rows"][2]["paper_text"] == "1 / 2"
    assert obj["rows"][2]["status"] == "not compared" and obj["rows"][2]["diff"] is None
    assert obj["rows"][0]["diff"] == pytest.approx(0.05) and obj["rows"][0]["diff_pct"] == pytest.approx(0.5)
    g.diagnosis = GroupDiagnosis(None, None, "why not")
    assert g.to_json()["diagnosis"] == {"source": None, "selected": None, "conclusion": "why not"}


def test_run_all_returns_fresh_groups_without_diagnosis_when_asked():
    """The seed groups are cached; a diagnosis attached in one call must not leak into a later --no-diagnosis."""
    with_d = validate.run_all(only="seed002-table3")[0]
    without = validate.run_all(only="seed002-table3", diagnose=False)[0]
    assert with_d.diagnosis is not None and without.diagnosis is None
    assert without.rows == with_d.rows
