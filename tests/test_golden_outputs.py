"""The golden-output comparison of issue 10, item 7 (benchmarks/golden_outputs.py): the comparison itself on small
documents (fast), and (slow) today's simulate and firing-table outputs against the stored baseline in
benchmarks/golden, exactly."""

import json
import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import golden_outputs as go

DOC = {
    "summary": {"range_m": 812.25, "tof_s": 1.125, "shots": 3, "end": "returned to muzzle height"},
    "points": [{"x_m": 0.0, "y_m": 0.0}, {"x_m": 100.0, "y_m": 0.75}],
    "provenance": {"command": "reconstruct simulate a.toml --json", "python": "3.11.7",
                   "time_utc": "2026-12-16T06:54:43+00:00", "seed": 1,
                   "inputs_sha256": {"cases/a.toml": "aa", "/work/main/bullets_db/b.toml": "bb"}},
    "notes": ["bullet read from /work/main/bullets_db/b.toml (shipped)"],
}


def changed(**edits):
    doc = json.loads(json.dumps(DOC))
    for path, value in edits.items():
        node = doc
        *head, last = path.split(".")
        for k in head:
            node = node[int(k)] if isinstance(node, list) else node[k]
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return doc


def d(old, new, **kw):
    return go.diff(go.normalise(old), go.normalise(new), **kw)


def test_the_same_document_has_no_differences():
    assert d(DOC, json.loads(json.dumps(DOC))) == []


def test_volatile_members_are_ignored_and_listed_in_one_place():
    new = changed(**{"provenance.command": "/opt/venv/bin/reconstruct simulate a.toml --json",
                     "provenance.python": "3.12.1", "provenance.time_utc": "2027-01-01T00:00:00+00:00"})
    assert d(DOC, new) == []
    assert {"*.provenance.time_utc", "*.provenance.command", "*.provenance.python"} <= set(go.VOLATILE)
    # nested provenance (validate's groups) too, and an elapsed time anywhere
    assert d({"groups": [{"provenance": {"time_utc": "a"}, "elapsed_s": 1.0}]},
             {"groups": [{"provenance": {"time_utc": "b"}, "elapsed_s": 2.5}]}) == []
    # but not a member that only looks alike
    assert d({"provenance": {"seed": 1}}, {"provenance": {"seed": 2}}) == [("$.provenance.seed", 1, 2)]


def test_a_moved_directory_is_not_a_difference_but_a_changed_hash_is():
    moved = changed(notes=["bullet read from /elsewhere/reconstruct/data/bullets_db/b.toml (shipped)"])
    moved["provenance"]["inputs_sha256"] = {"cases/a.toml": "aa", "/elsewhere/data/bullets_db/b.toml": "bb"}
    assert d(DOC, moved) == []
    edited = json.loads(json.dumps(moved))
    edited["provenance"]["inputs_sha256"]["/elsewhere/data/bullets_db/b.toml"] = "cc"
    assert d(DOC, edited) == [('$.provenance.inputs_sha256["b.toml"]', "bb", "cc")]
    assert d(DOC, edited, ignore=go.VOLATILE + ("*.inputs_sha256",)) == []
    # a relative path is an input the user gave: a change is reported
    renamed = changed()
    renamed["provenance"]["inputs_sha256"] = {"cases/z.toml": "aa", "/work/main/bullets_db/b.toml": "bb"}
    assert ('$.provenance.inputs_sha256["z.toml"]', "<absent>", "aa") in d(DOC, renamed)


def test_a_real_difference_is_reported_with_its_path_and_both_values():
    new = changed(**{"points.1.y_m": 0.7500000000000001})
    assert d(DOC, new) == [("$.points[1].y_m", 0.75, 0.7500000000000001)]
    # several at once, each with its path; missing and added keys; a shorter list
    new = changed(**{"summary.end": "hit the ground"})
    del new["summary"]["tof_s"]
    new["summary"]["apex_m"] = 2.0
    new["points"].pop()
    assert d(DOC, new) == [
        ("$.summary.tof_s", 1.125, "<absent>"),
        ("$.summary.end", "returned to muzzle height", "hit the ground"),
        ("$.summary.apex_m", "<absent>", 2.0),
        ("$.points.length", 2, 1),
    ]


def test_tolerances_relative_and_absolute():
    new = changed(**{"summary.range_m": 812.25 * (1 + 1e-12)})
    assert d(DOC, new) == [("$.summary.range_m", 812.25, 812.25 * (1 + 1e-12))]     # exact by default
    assert d(DOC, new, rtol=1e-11) == []
    assert d(DOC, new, rtol=1e-13) != []
    assert d(DOC, changed(**{"points.0.y_m": 1e-9}), atol=1e-8) == []
    assert d(DOC, changed(**{"points.0.y_m": 1e-7}), atol=1e-8) == [("$.points[0].y_m", 0.0, 1e-7)]
    # a tolerance never hides a changed string or a changed type
    assert d(DOC, changed(**{"summary.shots": 3.0}), rtol=1.0) == [("$.summary.shots", 3, 3.0)]
    assert d({"a": True}, {"a": 1}, rtol=1.0) == [("$.a", True, 1)]
    assert d({"a": "x"}, {"a": None}) == [("$.a", "x", None)]


def test_nan_equals_nan_and_infinities():
    assert d({"a": math.nan}, {"a": math.nan}) == []
    assert d({"a": math.inf}, {"a": math.inf}) == []
    assert len(d({"a": math.inf}, {"a": 1e308}, rtol=1.0)) == 1
    assert len(d({"a": math.nan}, {"a": 0.0}, atol=1.0)) == 1


def test_big_documents_are_stored_gzip_and_read_back(tmp_path, monkeypatch):
    monkeypatch.setattr(go, "GZIP_ABOVE_BYTES", 100)
    big = {"x": list(range(200))}
    assert go._write_doc(tmp_path, "big", big) == "big.json.gz"
    assert go._write_doc(tmp_path, "small", {"x": 1}) == "small.json"
    assert go.read_doc(tmp_path, "big.json.gz") == big and go.read_doc(tmp_path, "small.json") == {"x": 1}
    first = (tmp_path / "big.json.gz").read_bytes()
    go._write_doc(tmp_path, "big", big)
    assert (tmp_path / "big.json.gz").read_bytes() == first        # the same output, the same bytes


def test_the_baseline_lists_every_example():
    manifest = json.loads((ROOT / "benchmarks" / "golden" / go.MANIFEST).read_text())
    stored = {e["name"] for e in manifest["examples"]}
    assert stored == {e.name for e in go.examples()}
    for e in manifest["examples"]:
        assert (ROOT / "benchmarks" / "golden" / e["file"]).exists()


@pytest.mark.slow
def test_simulate_and_firing_table_match_the_baseline_exactly(capsys):
    exe = Path(sys.executable).with_name("reconstruct")
    code = go.main(["compare", str(ROOT / "benchmarks" / "golden"), "--exe", str(exe),
                    "--only", "simulate-*", "--only", "firing-table-*"])
    out = capsys.readouterr().out
    assert "outputs compared (exact): 0 differences" in out, out
    assert code == 0
