"""The command line end to end: typer's CliRunner, one real subprocess, and bad input."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from reconstruct.cli import app
from reconstruct.flight.simulate import simulate
from reconstruct.inputs.shot import load_shot

ROOT = Path(__file__).resolve().parent.parent
runner = CliRunner()

GOOD = """
[projectile]
mass = "175 gr"
diameter = "0.308 in"
bc = 0.243
drag_function = "G7"

[launch]
muzzle_velocity = "2600 ft/s"
quadrant_elevation = "1 deg"

[model]
step = "100 m"
max_range = "600 m"
"""


def write(tmp_path, text, name="shot.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_simulate_json(tmp_path):
    f = write(tmp_path, GOOD)
    r = runner.invoke(app, ["simulate", str(f), "--json"])
    assert r.exit_code == 0, r.output
    obj = json.loads(r.stdout)
    assert set(obj["summary"]) >= {"range_m", "apex_m", "tof_s", "impact_velocity_mps", "impact_angle_deg", "drift_m"}
    xs = [p["x_m"] for p in obj["points"]]
    assert xs[0] == 0 and abs(xs[-1] - 600.0) < 1e-6
    assert set(obj["points"][0]) >= {"t_s", "x_m", "y_m", "z_m", "v_mps", "mach"}
    assert obj["provenance"]["inputs_sha256"][str(f)]


def test_simulate_flags_and_csv(tmp_path):
    out = tmp_path / "t.csv"
    r = runner.invoke(app, ["simulate", "--bullet", "litz-308-175-smk-g7", "--mv", "2600 ft/s", "--qe", "2 deg",
                            "--step", "50 m", "--csv", str(out)])
    assert r.exit_code == 0, r.output
    lines = out.read_text().splitlines()
    assert lines[0] == "t_s,x_m,y_m,z_m,v_mps,mach" and len(lines) > 10


def test_real_subprocess(tmp_path):
    f = write(tmp_path, GOOD)
    env = dict(os.environ, CI="true")
    p = subprocess.run([sys.executable, "-m", "reconstruct.cli", "simulate", str(f), "--json"],
                       capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0, p.stderr
    # the installed entry point prints the library's own numbers (JSON floats round-trip exactly)
    summary = json.loads(p.stdout)["summary"]
    lib = simulate(load_shot(f)).summary
    for key in ("tof_s", "range_m", "apex_m", "impact_velocity_mps", "drift_m"):
        assert summary[key] == lib[key], key


BAD = {
    "unknown bullet": ('bullet = "no-such-bullet"\n[launch]\nmuzzle_velocity = "800 m/s"\nquadrant_elevation = "1 deg"\n', "bullet"),
    "no unit": (GOOD.replace('"2600 ft/s"', "2600"), "launch.muzzle_velocity"),
    "negative mass": (GOOD.replace('"175 gr"', '"-175 gr"'), "projectile.mass"),
    "nan": (GOOD.replace('"1 deg"', '"nan deg"'), "launch.quadrant_elevation"),
    "unknown field": (GOOD.replace("[launch]", "[launch]\nmuzle_height = \"1 m\""), "launch.muzle_height"),
    "malformed": (GOOD.replace("[model]", "[model"), "(file)"),
    "wrong dimension": (GOOD.replace('"0.308 in"', '"0.308 kg"'), "projectile.diameter"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_names_file_and_field_and_writes_nothing(tmp_path, case):
    text, field = BAD[case]
    f = write(tmp_path, text)
    before = f.read_bytes()
    out = tmp_path / "out.csv"
    rrd = tmp_path / "out.rrd"
    r = runner.invoke(app, ["simulate", str(f), "--csv", str(out), "--rrd", str(rrd)])
    assert r.exit_code != 0
    msg = " ".join(r.stderr.split())
    assert str(f.name) in msg and field in msg, msg
    assert not out.exists() and not rrd.exists()
    assert f.read_bytes() == before
    assert list(tmp_path.iterdir()) == [f]  # no temp files left behind either


def test_missing_file(tmp_path):
    r = runner.invoke(app, ["simulate", str(tmp_path / "nope.toml")])
    assert r.exit_code != 0 and "nope.toml" in r.stderr


def test_bullets_list_and_show():
    r = runner.invoke(app, ["bullets", "list", "--json", "--calibre", ".308"])
    assert r.exit_code == 0
    rows = json.loads(r.stdout)
    assert any("B2" in row["aliases"] for row in rows)
    assert all(".308" in row["calibre"] for row in rows)
    r = runner.invoke(app, ["bullets", "show", "B2", "--json"])
    info = json.loads(r.stdout)
    assert info["drag_function"] == "G1" and len(info["bc_bands"]) == 3
    assert "average_cd_mach_0_4_seed002_mode" in info
    r = runner.invoke(app, ["bullets", "show", "nonexistent"])
    assert r.exit_code != 0


def test_simulate_rrd_readback(tmp_path):
    from reconstruct.output.recording import entity_paths
    f = write(tmp_path, GOOD)
    rrd = tmp_path / "s.rrd"
    r = runner.invoke(app, ["simulate", str(f), "--rrd", str(rrd)])
    assert r.exit_code == 0, r.output
    paths = entity_paths(rrd)
    assert "/shot/point_mass/path" in paths and "/plots/speed_mps/point_mass" in paths
    rerun_exe = Path(sys.executable).parent / "rerun"
    v = subprocess.run([str(rerun_exe) if rerun_exe.exists() else "rerun", "rrd", "verify", str(rrd)], capture_output=True, text=True, env=dict(os.environ, CI="true"))
    assert v.returncode == 0, v.stderr


def test_simulate_six_dof_and_mpm_from_flags():
    for model in ("mpm", "6dof"):
        r = runner.invoke(app, ["simulate", "--bullet", "mccoy-308-168-sierra-m852", "--mv", "2600 ft/s", "--qe", "0.3 deg",
                                "--model", model, "--max-range", "300 m", "--json"])
        assert r.exit_code == 0, r.output
        obj = json.loads(r.stdout)
        assert obj["model"] == model
        assert obj["summary"]["sg_muzzle"] == pytest.approx(1.70, abs=0.02)  # McCoy Example 9.1
        assert obj["summary"]["drift_m"] > 0  # right-hand twist drifts right
