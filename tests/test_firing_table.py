"""`reconstruct firing-table`: trajectory elements, unit corrections, fitting factors, the CLI."""

import csv
import hashlib
import json
import math
from dataclasses import replace

import pytest
import typer
from typer.testing import CliRunner

from reconstruct.cli import firing_table as cli_firing_table

from reconstruct.firing import firing_table as ft
from reconstruct.physics.atmosphere import Atmosphere
from reconstruct.flight.simulate import simulate
from reconstruct.physics.wind import ConstantWind

runner = CliRunner()
app = typer.Typer()
cli_firing_table.register(app)


@app.command()
def _noop():  # a second command keeps typer in multi-command mode ("firing-table ARGS")
    pass


BULLET = """
bullet = "litz-308-175-smk-g7"
[launch]
muzzle_velocity = "800 m/s"
[firing_table]
elevations = ["3 deg", "12 deg"]
"""

VACUUM = """
[projectile]
mass = "10 g"
diameter = "7.8 mm"
cd = 0.3
[launch]
muzzle_velocity = "300 m/s"
[atmosphere]
density = "1e-12 kg/m^3"
[model]
rtol = 1e-11
atol = 1e-11
[firing_table]
qe_from = "10 deg"
qe_to = "60 deg"
qe_step = "25 deg"
"""


def write(tmp_path, text, name="ft.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_vacuum_limit_closed_form(tmp_path):
    shot, spec = ft.load_input(write(tmp_path, VACUUM))
    tab = ft.compute(shot, spec)
    g, v = shot.model.gravity, 300.0
    for r in tab["rows"]:
        th = math.radians(r["qe_deg"])
        assert r["range_m"] == pytest.approx(v * v * math.sin(2 * th) / g, rel=1e-7)
        assert r["tof_s"] == pytest.approx(2 * v * math.sin(th) / g, rel=1e-7)
        assert r["apex_m"] == pytest.approx((v * math.sin(th)) ** 2 / (2 * g), rel=1e-7)
        assert r["angle_of_fall_deg"] == pytest.approx(r["qe_deg"], abs=1e-6)
        assert r["remaining_velocity_mps"] == pytest.approx(v, rel=1e-7)
        # X = v^2 sin(2 th)/g: the central difference is exact, 2 v sin(2 th)/g per m/s
        assert r["dX_muzzle_velocity_m"] == pytest.approx(2 * v * math.sin(2 * th) / g, rel=1e-6)
        assert abs(r["dX_air_density_m"]) < 1e-6 and abs(r["dX_air_temperature_m"]) < 1e-6


class ScaledAtmosphere(Atmosphere):
    """Another atmosphere with its density scaled: a direct re-run with +1 % air."""

    def __init__(self, base, f, fa=1.0):
        self.base, self.f, self.fa, self.altitude_m = base, f, fa, base.altitude_m

    def density_and_sound_speed(self, z):
        rho, a = self.base.density_and_sound_speed(z)
        return rho * self.f, a * self.fa


def _range(shot, qe):
    s = replace(shot, launch=replace(shot.launch, quadrant_elevation=qe))
    tr = simulate(s)
    return tr.summary["range_m"], tr.summary["drift_m"]


def test_unit_corrections_match_direct_reruns(tmp_path):
    shot, spec = ft.load_input(write(tmp_path, BULLET))
    tab = ft.compute(shot, spec)
    for r, qe in zip(tab["rows"], spec.elevations, strict=True):
        x0, z0 = _range(shot, qe)
        assert r["range_m"] == pytest.approx(x0, rel=1e-6)
        x_mv, _ = _range(replace(shot, launch=replace(shot.launch, muzzle_velocity=801.0)), qe)
        x_tail, _ = _range(replace(shot, wind=ConstantWind(tail=1.0)), qe)
        _, z_cross = _range(replace(shot, wind=ConstantWind(cross=1.0)), qe)
        x_rho, _ = _range(replace(shot, atmosphere=ScaledAtmosphere(shot.atmosphere, 1.01)), qe)
        T0 = float(shot.atmosphere.station_state().temperature_K)
        x_T, _ = _range(replace(shot, atmosphere=ScaledAtmosphere(shot.atmosphere, 1.0, math.sqrt((T0 + 1) / T0))), qe)
        # one-sided re-runs against central differences: equal to first order (2 % + 5 cm)
        for corr, direct in ((r["dX_muzzle_velocity_m"], x_mv - x0), (r["dX_range_wind_m"], x_tail - x0),
                             (r["dZ_crosswind_m"], z_cross - z0), (r["dX_air_density_m"], x_rho - x0),
                             (r["dX_air_temperature_m"], x_T - x0)):
            assert corr == pytest.approx(direct, rel=0.02, abs=0.05)
        assert r["dX_muzzle_velocity_m"] > 0 and r["dX_range_wind_m"] > 0 and r["dX_air_density_m"] < 0
        assert r["dZ_crosswind_m"] > 0          # a bullet drifts downwind


ROCKET = """
bullet = "rocket-122mm-cargo"
[launch]
muzzle_velocity = "26.7 m/s"
[firing_table]
elevations = ["30 deg"]
"""


def test_rocket_table_signs_and_fitting_factors(tmp_path):
    shot, spec = ft.load_input(write(tmp_path, ROCKET))
    nominal = ft.compute(shot, spec)
    r = nominal["rows"][0]
    assert nominal["solver"] == "rocket-6dof"
    assert r["dX_muzzle_velocity_m"] > 0 and r["dX_range_wind_m"] > 0 and r["dX_air_density_m"] < 0
    assert r["dZ_crosswind_m"] < 0          # a fin-stabilised rocket turns into the wind in the boost
    shot2, spec2 = ft.load_input(write(tmp_path, ROCKET + '\n[fitting_factors]\nF_b = [0.866, 0.400967, -0.37626]\n'
                                       'F_l = [-53.253, 314.11, -247.4507]\nK = [-0.8471, 6.87381, -5.8091]\n', "f.toml"))
    fitted = ft.compute(shot2, spec2)["rows"][0]
    th = math.radians(30.0)
    assert fitted["F_b"] == pytest.approx(0.866 + 0.400967 * th - 0.37626 * th * th)
    assert fitted["range_m"] < r["range_m"] - 200      # F_b ~ 0.97, K ~ 1.1: shorter


def test_cli_json_and_csv(tmp_path):
    f = write(tmp_path, BULLET)
    out = tmp_path / "t.csv"
    res = runner.invoke(app, ["firing-table", str(f), "--json", "--csv", str(out)])
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert len(obj["rows"]) == 2
    assert obj["provenance"]["inputs_sha256"][str(f)] == hashlib.sha256(f.read_bytes()).hexdigest()
    lines = out.read_text().splitlines()
    assert lines[0].startswith("qe_deg,range_m,tof_s,drift_m,apex_m,angle_of_fall_deg") and len(lines) == 3
    # the CSV holds the same rows as the JSON, to its printed digits
    for row, line in zip(obj["rows"], csv.DictReader(lines), strict=True):
        for key in ("qe_deg", "range_m", "tof_s", "apex_m"):
            digits = len(line[key].partition(".")[2])
            assert float(line[key]) == pytest.approx(row[key], abs=0.5 * 10.0 ** -digits + 1e-12), key


@pytest.mark.parametrize("patch, field", [
    (("[firing_table]\nelevations = [\"3 deg\", \"12 deg\"]", "[firing_table]\nelevations = [5]"), "firing_table.elevations[0]"),
    (("[firing_table]", "[firing_table]\nspacing = 2"), "firing_table.spacing"),
    (("elevations = [\"3 deg\", \"12 deg\"]", "qe_from = \"5 deg\"\nqe_to = \"10 deg\"\nqe_step = \"-1 deg\""), "firing_table.qe_step"),
    (("[firing_table]", "[fitting_factors]\nK = [1, 2]\n[firing_table]"), "fitting_factors.K"),
    (("[firing_table]", "[fitting_factors]\nF_b = 0.95\n[firing_table]"), "fitting_factors.F_b"),
    (("muzzle_velocity = \"800 m/s\"", "muzzle_velocity = 800"), "launch.muzzle_velocity"),
])
def test_cli_bad_input_names_file_and_field_and_writes_nothing(tmp_path, patch, field):
    f = write(tmp_path, BULLET.replace(*patch))
    out = tmp_path / "t.csv"
    res = runner.invoke(app, ["firing-table", str(f), "--csv", str(out)])
    assert res.exit_code == 2
    msg = " ".join(res.output.split())
    assert str(f) in msg.replace(" ", "") or str(f) in msg
    assert field in msg.replace(" ", "")
    assert not out.exists()
