"""Physical and numerical limits at the input edge (issue 15 item 3, issue 16 items 1, 3, 5; docs/formats.md "Limits").

One row per reproduction line of the issues: the example file from cases/ copied into tmp_path and edited there,
the command run in-process through ``reconstruct.cli.main``. A refused input exits 2 with one message naming the
file, the field (or the flag) and the value as typed, and no traceback; no refused input reaches the integrator
(the ``no_integration`` fixture makes any integration fail the test).
"""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from reconstruct import limits
from reconstruct.cli import main
from reconstruct.errors import InputError

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "cases"
SHOT = "shot_308_175gr.toml"
CASE = "outdoor-rifle-wall-300m.toml"
SESSION = "sessions/radar_308_crosswind.toml"


class IntegratorCalled(AssertionError):
    pass


@pytest.fixture
def no_integration(monkeypatch):
    """Any trajectory integration (numpy or compiled) fails the test: refusals happen up front. The functions' code
    is swapped in place, so every reference (also one imported during the test) sees it, and it is restored after."""
    from reconstruct.flight import integrate as integ
    from reconstruct.flight.solvers import point_mass_fast

    def boom(*a, **k):
        raise IntegratorCalled("a refused input reached the integrator")

    for fn in (integ.integrate, point_mass_fast.path, point_mass_fast.shot_path):
        monkeypatch.setattr(fn, "__code__", boom.__code__)


def copy_case(tmp_path: Path, rel: str) -> Path:
    src = CASES / rel
    dst = tmp_path / Path(rel).name
    shutil.copy(src, dst)
    if rel.startswith("sessions/"):
        shutil.copy(src.with_suffix(".csv"), tmp_path / src.with_suffix(".csv").name)
    return dst


def sub(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


def append(path: Path, text: str) -> None:
    path.write_text(path.read_text() + "\n" + text + "\n")


def set_solver_dt(p, v):
    sub(p, "[solver]\n", f"[solver]\ndt = {v}\n")


# (id, base file, edit(path), extra argv, field named, text typed)
SHOT_ROWS = [
    ("S6 station pressure 1e9 hPa", lambda p: sub(p, 'model = "standard"\naltitude = "0 m"',
                                                  'model = "station"\naltitude = "0 m"\npressure = "1e9 hPa"\n'
                                                  'temperature = "15 degC"'), [], "atmosphere.pressure", "1e9 hPa"),
    ("S7 muzzle velocity 1e9 m/s", lambda p: sub(p, '"2600 ft/s"', '"1e9 m/s"'), [], "launch.muzzle_velocity",
     "1e9 m/s"),
    ("S8 gravity 0", lambda p: sub(p, 'max_range = "1000 m"', 'max_range = "1000 m"\ngravity = "0 m/s^2"'), [],
     "model.gravity", "0 m/s^2"),
    ("S8 gravity negative", lambda p: sub(p, 'max_range = "1000 m"', 'max_range = "1000 m"\ngravity = "-9.81 m/s^2"'),
     [], "model.gravity", "-9.81 m/s^2"),
    ("S9 dt 1e-12 s", lambda p: sub(p, 'max_range = "1000 m"', 'max_range = "1000 m"\ndt = "1e-12 s"'), [],
     "model.dt", "1e-12 s"),
    ("S14 BC 1e6", lambda p: sub(p, "bc = 0.243", "bc = 1e6"), [], "projectile.bc", "1000000"),
    ("S14 Cd 1e6", lambda p: sub(p, 'bc = 0.243\ndrag_function = "G7"', "cd = 1e6"), [], "projectile.cd", "1000000"),
    ("S14 mass 1e6 kg", lambda p: sub(p, '"175 gr"', '"1e6 kg"'), [], "projectile.mass", "1e6 kg"),
    ("S14 mass 1e-30 kg", lambda p: sub(p, '"175 gr"', '"1e-30 kg"'), [], "projectile.mass", "1e-30 kg"),
    ("S14 diameter 1e6 m", lambda p: sub(p, 'diameter = "0.308 in"', 'diameter = "1e6 m"'), [], "projectile.diameter",
     "1e6 m"),
    ("S14 muzzle height 1e9 m", lambda p: sub(p, '"1.5 m"', '"1e9 m"'), [], "launch.muzzle_height", "1e9 m"),
    ("S14 crosswind 1e6 m/s", lambda p: sub(p, 'cross = "2 m/s"', 'cross = "1e6 m/s"'), [], "wind.cross", "1e6 m/s"),
    ("H1 bc 1e-12", lambda p: sub(p, "bc = 0.243", "bc = 1e-12"), [], "projectile.bc", "1e-12"),
    ("H2 step 1e-9 s", lambda p: sub(p, 'step = "100 m"', 'step = "1e-9 s"'), [], "model.step", "1e-9 s"),
    ("S13 duplicate wind layer", lambda p: sub(p, '[wind]\ncross = "2 m/s"',
                                               '[wind]\nlayers = [{from = "0 m", cross = "1 m/s"}, '
                                               '{from = "0 m", cross = "2 m/s"}]'), [], "wind.layers[1].from", "0 m"),
    ("S13 two 0 ft/s BC bands", lambda p: sub(p, 'bc = 0.243\ndrag_function = "G7"',
                                              'drag_function = "G1"\nbc_bands = [{bc = 0.5, min_velocity = "0 ft/s"}, '
                                              '{bc = 0.45, min_velocity = "0 ft/s"}]'),
     [], "projectile.bc_bands[1].min_velocity", "0 ft/s"),
    ("S16 ranges 1e9 m", lambda p: sub(p, 'step = "100 m"\nmax_range = "1000 m"', 'ranges = ["1e9 m"]'), [],
     "model.ranges[0]", "1e9 m"),
    ("issue15 muzzle velocity 1e300 m/s", lambda p: sub(p, '"2600 ft/s"', '"1e300 m/s"'), [],
     "launch.muzzle_velocity", "1e300 m/s"),
    ("issue15 step 1e-9 m (MemoryError)", lambda p: sub(p, 'step = "100 m"', 'step = "1e-9 m"'), [], "model.step",
     "1e-9 m"),
    ("issue15 empty wind layers", lambda p: sub(p, '[wind]\ncross = "2 m/s"', "[wind]\nlayers = []"), [],
     "wind.layers", "[]"),
    ("max_time 1e6 s", lambda p: sub(p, 'max_range = "1000 m"', 'max_range = "1000 m"\nmax_time = "1e6 s"'), [],
     "model.max_time", "1e6 s"),
    ("temperature 1000 degC", lambda p: sub(p, 'model = "standard"\naltitude = "0 m"',
                                            'model = "station"\npressure = "1000 hPa"\ntemperature = "1000 degC"'),
     [], "atmosphere.temperature", "1000 degC"),
    ("density 1e3 kg/m^3", lambda p: sub(p, 'model = "standard"\naltitude = "0 m"', 'density = "1e3 kg/m^3"'), [],
     "atmosphere.density", "1e3 kg/m^3"),
    ("NaN muzzle velocity", lambda p: sub(p, '"2600 ft/s"', "nan"), [], "launch.muzzle_velocity", "nan"),
    ("inf BC", lambda p: sub(p, "bc = 0.243", "bc = inf"), [], "projectile.bc", "inf"),
    ("twist 1e-9 in", lambda p: sub(p, '"11.25 in"', '"1e-9 in"'), [], "projectile.twist", "1e-9 in"),
    # flags: the error names the flag (M7, S10) -- as a file would be refused
    ("S10 --latitude 100 deg", None, ["--latitude", "100 deg"], "--latitude", "100 deg"),
    ("M7 --mv 1e9 m/s", None, ["--mv", "1e9 m/s"], "--mv", "1e9 m/s"),
    ("M7 --qe 95 deg", None, ["--qe", "95 deg"], "--qe", "95 deg"),
    ("M7 --step 1e-9 m", None, ["--step", "1e-9 m"], "--step", "1e-9 m"),
    ("M7 --max-range 1e9 m", None, ["--max-range", "1e9 m"], "--max-range", "1e9 m"),
    ("M7 --crosswind 1e6 m/s", None, ["--crosswind", "1e6 m/s"], "--crosswind", "1e6 m/s"),
    ("M6 --model flat-fire-analytic", None, ["--model", "flat-fire-analytic"], "--model", "flat-fire-analytic"),
    ("M6 --model 6dof", None, ["--model", "6dof"], "--model", "6dof"),
]


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def assert_refused(code, out, err, source: str, field: str, typed: str):
    assert code == 2, (code, out, err)
    assert "Traceback" not in out + err
    line = err.strip().splitlines()[-1]
    assert line.startswith("error: "), err
    assert source in line, line
    assert f"field '{field}'" in line, line
    assert typed in line, line
    assert "np.float64" not in line and "contradiction" not in line


@pytest.mark.parametrize("name,edit,argv,field,typed", SHOT_ROWS, ids=[r[0] for r in SHOT_ROWS])
def test_shot_refused(tmp_path, capsys, no_integration, name, edit, argv, field, typed):
    p = copy_case(tmp_path, SHOT)
    if edit is not None:
        edit(p)
    code, out, err = run(["simulate", str(p), *argv], capsys)
    # a flag is named with the command line as its source; a solver flag's error also names the file (M6)
    assert_refused(code, out, err, "command line" if field.startswith("--") else p.name, field, typed)
    if field == "--model":
        assert p.name in err


def test_flags_only_errors_name_the_flag(capsys, no_integration):
    """M7: with no file, a flag's value is not reported as launch.muzzle_velocity."""
    code, out, err = run(["simulate", "--bullet", "litz-308-175-smk-g7", "--mv", "1e9 m/s", "--qe", "1 deg"], capsys)
    assert_refused(code, out, err, "command line", "--mv", "1e9 m/s")
    assert "launch.muzzle_velocity" not in err


def test_step_refusal_states_the_memory_estimate(tmp_path, capsys, no_integration):
    p = copy_case(tmp_path, SHOT)
    sub(p, 'step = "100 m"', 'step = "1e-9 m"')
    code, out, err = run(["simulate", str(p), "--json"], capsys)
    assert code == 2
    assert re.search(r"would need [\d.]+ TiB", err), err
    assert json.loads(out)["error"]["field"] == "model.step"


CASE_ROWS = [
    ("M2 [solver] dt 10 s", lambda p: set_solver_dt(p, '"10 s"'), "solver.dt", "10 s"),
    ("H3 [solver] dt 1e-9 s", lambda p: set_solver_dt(p, '"1e-9 s"'), "solver.dt", "1e-9 s"),
    ("issue15 string slopes", lambda p: sub(p, 'ground_height = "8 m"', 'ground_height = "8 m"\nground_slope = ["2 %", "0"]'),
     "constraints.ground_slope[0]", "2 %"),
    ("slope 2 (63 deg)", lambda p: sub(p, 'ground_height = "8 m"', 'ground_height = "8 m"\nground_slope = [2, 0]'),
     "constraints.ground_slope[0]", "2"),
    ("issue15 bullet_weights 1e308", lambda p: sub(p, 'bullet = "litz-308-175-smk-g7"',
                                                   'bullet = ["litz-308-175-smk-g7", "m118-special-ball-308-174-fmjbt"]'
                                                   '\nbullet_weights = [1e308, 1e308]'), "bullet_weights[0]", "1e+308"),
    ("samples 50", lambda p: sub(p, "samples = 20000", "samples = 50"), "solver.samples", "50"),
    ("evidence position 1e9 m", lambda p: sub(p, '["1.03 m", "0.00 m", "1.27 m"]', '["1e9 m", "0.00 m", "1.27 m"]'),
     "evidence[0].position[0]", "1e9 m"),
    ("evidence position_sigma 1 km", lambda p: sub(p, 'position_sigma = "1 cm"', 'position_sigma = "1 km"'),
     "evidence[0].position_sigma", "1 km"),
    ("muzzle height band 1e9 m", lambda p: sub(p, '["0.3 m", "1.8 m"]', '["0.3 m", "1e9 m"]'),
     "constraints.muzzle_height[1]", "1e9 m"),
    ("bullet weight 1e-13", lambda p: sub(p, 'bullet = "litz-308-175-smk-g7"',
                                          'bullet = ["litz-308-175-smk-g7", "m118-special-ball-308-174-fmjbt"]'
                                          '\nbullet_weights = [1e-13, 1]'), "bullet_weights[0]", "1e-13"),
    ("case muzzle velocity 1e9 m/s", lambda p: sub(p, 'muzzle_velocity = "790 m/s"', 'muzzle_velocity = "1e9 m/s"'),
     "launch.muzzle_velocity", "1e9 m/s"),
]


@pytest.mark.parametrize("name,edit,field,typed", CASE_ROWS, ids=[r[0] for r in CASE_ROWS])
def test_case_refused(tmp_path, capsys, no_integration, name, edit, field, typed):
    p = copy_case(tmp_path, CASE)
    edit(p)
    code, out, err = run(["solve", str(p)], capsys)
    assert_refused(code, out, err, p.name, field, typed)


@pytest.mark.parametrize("old,new,field,typed", [
    ("surface_normal = [0, 0, 1]", 'surface_normal = ["up", 0, 1]', "evidence[0].surface_normal[0]", "up"),
    ('width = "11.5 mm"', 'width = "1e-9 mm"', "evidence[0].width", "1e-9 mm"),
])
def test_hole_ellipse_refused(tmp_path, capsys, no_integration, old, new, field, typed):
    p = copy_case(tmp_path, "roof-shooter-into-ground.toml")
    sub(p, old, new)
    code, out, err = run(["solve", str(p)], capsys)
    assert_refused(code, out, err, p.name, field, typed)


def test_m2_numerics_is_not_a_contradiction_in_json(tmp_path, capsys, no_integration):
    p = copy_case(tmp_path, CASE)
    set_solver_dt(p, '"10 s"')
    code, out, err = run(["solve", str(p), "--json"], capsys)
    assert code == 2 and "contradiction" not in err
    e = json.loads(out)["error"]
    assert e["kind"] == "input" and e["field"] == "solver.dt" and e["got"] == "10 s"
    assert "1/20" in e["expected"]


SESSION_ROWS = [
    ("S1 session dt 10 s", lambda p: append(p, '[model]\ndt = "10 s"'), "model.dt", "10 s"),
    ("H4 session dt 1e-9 s", lambda p: append(p, '[model]\ndt = "1e-9 s"'), "model.dt", "1e-9 s"),
    ("session dt 1e-4 s (minutes)", lambda p: append(p, '[model]\ndt = "1e-4 s"'), "model.dt", "1e-4 s"),
    ("S14 session crosswind 1e6 m/s", lambda p: append(p, '[wind]\ncross = "1e6 m/s"'), "wind.cross", "1e6 m/s"),
    ("session gravity 0", lambda p: append(p, '[model]\ngravity = "0 m/s^2"'), "model.gravity", "0 m/s^2"),
    ("session shot muzzle velocity", lambda p: sub(p, '"789.99 m/s"', '"1e7 m/s"'), "shots[0].muzzle_velocity",
     "1e7 m/s"),
]


@pytest.mark.parametrize("name,edit,field,typed", SESSION_ROWS, ids=[r[0] for r in SESSION_ROWS])
def test_session_refused(tmp_path, capsys, no_integration, name, edit, field, typed):
    p = copy_case(tmp_path, SESSION)
    edit(p)
    code, out, err = run(["diagnose", str(p)], capsys)
    assert_refused(code, out, err, p.name, field, typed)


MODEL_FILE = """[model_extension]
format = {fmt}
session = "x.toml"
conclusion = "c"
"""
CROSS = '[[effects]]\nname = "crosswind"\nparameters = {{ cross = "{v}" }}\n'

MODEL_ROWS = [
    ("S12 duplicate effect", MODEL_FILE.format(fmt=1) + CROSS.format(v="2 m/s") + CROSS.format(v="2 m/s"),
     "effects[1].name", "crosswind"),
    ("S12 empty parameters", MODEL_FILE.format(fmt=1) + '[[effects]]\nname = "crosswind"\nparameters = {}\n',
     "effects[0].parameters", "{}"),
    ("S12 format 2", MODEL_FILE.format(fmt=2) + CROSS.format(v="2 m/s"), "model_extension.format", "2"),
    ("S12 parameter out of bounds", MODEL_FILE.format(fmt=1) + CROSS.format(v="1e6 m/s"),
     "effects[0].parameters.cross", "1e6 m/s"),
    ("S12 unit-slip factor not in the catalogue", MODEL_FILE.format(fmt=1)
     + '[[effects]]\nname = "velocity_unit_slip"\noption = "x"\ntarget = "mv"\nfactor = 7.0\n',
     "effects[0].factor", "7.0"),
]


@pytest.mark.parametrize("name,text,field,typed", MODEL_ROWS, ids=[r[0] for r in MODEL_ROWS])
def test_model_file_refused(tmp_path, capsys, no_integration, name, text, field, typed):
    p = copy_case(tmp_path, SHOT)
    m = tmp_path / "model.toml"
    m.write_text(text)
    code, out, err = run(["simulate", str(p), "--model-file", str(m)], capsys)
    assert_refused(code, out, err, m.name, field, typed)


FT = '\n[firing_table]\n{body}\n'


@pytest.mark.parametrize("name,body,field,typed", [
    ("S11 explicit list of 2001", "elevations = [" + ", ".join(['"1 deg"'] * 2001) + "]", "firing_table.elevations",
     "a list of 2001"),
    ("M4 generated elevation beyond 89 deg names qe_to", 'qe_from = "80 deg"\nqe_to = "91 deg"\nqe_step = "1 deg"',
     "firing_table.qe_to", "91 deg"),
    ("explicit elevation 95 deg", 'elevations = ["5 deg", "95 deg"]', "firing_table.elevations[1]", "95 deg"),
    ("S14 K 1e6", 'elevations = ["5 deg"]\n\n[fitting_factors]\nK = 1e6', "fitting_factors.K", "1e+06"),
], ids=lambda v: v if isinstance(v, str) and len(v) > 12 else None)
def test_firing_table_refused(tmp_path, capsys, no_integration, name, body, field, typed):
    p = copy_case(tmp_path, SHOT)
    append(p, FT.format(body=body))
    code, out, err = run(["firing-table", str(p)], capsys)
    assert_refused(code, out, err, p.name, field, typed)
    if name.startswith("M4"):
        assert "90 deg'" not in err and "91 deg" in err


def test_profile_csv_pressure_refused(tmp_path, capsys, no_integration):
    """S6 for a measured profile: a level at 1e9 hPa is refused naming the CSV, the column and the line."""
    p = copy_case(tmp_path, SHOT)
    prof = tmp_path / "profile.csv"
    prof.write_text("height_m,temperature_K,pressure_Pa,humidity_pct\n0,288.15,101325,50\n"
                    "100,287.5,1e11,50\n")
    sub(p, 'model = "standard"\naltitude = "0 m"', 'model = "profile"\nprofile = "profile.csv"')
    code, out, err = run(["simulate", str(p)], capsys)
    assert_refused(code, out, err, "profile.csv", "pressure_Pa (line 3)", "1e11")


def test_m5_missing_database_folder_message(tmp_path, capsys, monkeypatch, no_integration):
    monkeypatch.setenv("RECONSTRUCT_BULLETS_DB", str(tmp_path / "nowhere"))
    from reconstruct.projectiles import bullets
    for f in ("_db_files", "_db_raw", "db_files", "entries"):
        fn = getattr(bullets, f, None)
        if hasattr(fn, "cache_clear"):
            fn.cache_clear()
    code, out, err = run(["simulate", "--bullet", "B2", "--mv", "800 m/s", "--qe", "1 deg", "--json"], capsys)
    assert json.loads(out)["error"]["kind"] == "input"
    for f in ("_db_files", "_db_raw", "db_files", "entries"):
        fn = getattr(bullets, f, None)
        if hasattr(fn, "cache_clear"):
            fn.cache_clear()
    assert code == 2 and "Traceback" not in err
    assert "e.g. )" not in err and "nowhere" in err


def test_m8_numpy_values_print_as_typed():
    e = InputError("f.csv", "t_s (line 3)", "a time since launch >= 0", np.float64(0.0))
    assert "np.float64" not in str(e) and str(e).endswith("got 0.0")
    assert InputError("f", "x", "y", [np.float64(1.5), np.int64(2)]).got == [1.5, 2]


# ---- plausible but unusual: a warning, in the output --------------------------------------------------------------
def test_plausible_but_unusual_is_a_warning_in_json(tmp_path, capsys):
    p = copy_case(tmp_path, SHOT)
    sub(p, '"2600 ft/s"', '"2000 m/s"')
    code, out, err = run(["simulate", str(p), "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert any("launch.muzzle_velocity" in w and "2000 m/s" in w for w in doc["warnings"]), doc.get("warnings")
    assert "warning:" in err and "2000 m/s" in err


def test_flag_warning_names_the_flag(tmp_path, capsys):
    p = copy_case(tmp_path, SHOT)
    code, out, err = run(["simulate", str(p), "--mv", "2000 m/s", "--json"], capsys)
    assert code == 0, err
    assert any("'--mv'" in w for w in json.loads(out)["warnings"])


def test_no_warnings_for_the_shipped_examples(tmp_path):
    from reconstruct.inputs.observations import load_session
    from reconstruct.inputs.scene import load_case
    from reconstruct.inputs.shot import load_shot
    assert load_shot(CASES / SHOT).warnings == []
    assert load_case(CASES / CASE).warnings == []
    for f in sorted((CASES / "sessions").glob("*.toml")):   # a rocket's 26.7 m/s launch velocity too
        assert load_session(f).warnings == [], f


def test_warning_collected_on_the_loaded_object(tmp_path):
    from reconstruct.inputs.shot import load_shot
    p = copy_case(tmp_path, SHOT)
    sub(p, 'model = "standard"\naltitude = "0 m"', 'model = "station"\npressure = "250 hPa"\ntemperature = "15 degC"')
    s = load_shot(p)
    assert len(s.warnings) == 1 and "atmosphere.pressure" in s.warnings[0] and "250 hPa" in s.warnings[0]


# ---- the table itself --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", sorted(limits.LIMITS))
def test_every_limit_is_consistent_and_documented(kind):
    lim = limits.LIMITS[kind]
    plo, phi = lim.plausible
    lo, hi = lim.possible
    assert lo <= plo <= phi <= hi, kind
    assert lim.why
    docs = (ROOT / "docs" / "formats.md").read_text()
    section = docs.split("## Limits", 1)[1]
    assert f"`{kind}`" in section, f"{kind} missing from docs/formats.md Limits"


def test_check_bands():
    w: list = []
    assert limits.check("muzzle_velocity", 853.0, source="f", field="v", typed="853 m/s", warnings=w) == 853.0
    assert w == []
    limits.check("muzzle_velocity", 2000.0, source="f", field="v", typed="2000 m/s", warnings=w)
    assert len(w) == 1 and "2000 m/s" in w[0]
    for bad in (1e9, float("nan"), float("inf"), 0.5):
        with pytest.raises(InputError) as ei:
            limits.check("muzzle_velocity", bad, source="f", field="v", typed=str(bad), warnings=w)
        assert ei.value.field == "v" and ei.value.got == str(bad)
    # a tiny lower bound is not blurred by an absolute tolerance; an exact bound after a unit round trip holds
    with pytest.raises(InputError):
        limits.check("bullet_weight", 1e-13, source="f", field="w", warnings=w)
    limits.check("latitude", math.radians(90.0), source="f", field="lat", warnings=w)
    # magnitude bands (signed winds) and a unit offset (degC)
    with pytest.raises(InputError):
        limits.check("wind", -200.0, source="f", field="w", warnings=w)
    limits.check("temperature", 273.15, source="f", field="T", warnings=w)
    with pytest.raises(InputError):
        limits.check("temperature", 1000.0, source="f", field="T", warnings=w)


def test_flight_estimate_is_in_the_right_range():
    """The cheap estimate against a real point-mass flight: within a factor of 2 (all the step checks need)."""
    from reconstruct.inputs.shot import load_shot
    from reconstruct.flight.simulate import simulate
    s = load_shot(CASES / SHOT)
    est = limits.check_shot_numerics(s)
    tr = simulate(s)
    assert 0.5 < est.time_s / tr.t[-1] < 2.0
    assert 0.5 < est.range_m / tr.pos[-1, 0] < 2.0


def test_memory_estimate_refuses_before_allocating():
    with pytest.raises(InputError) as ei:
        limits.check_step_count(steps=1e13, source="f", field="model.dt", typed="1e-12 s", sensible="a step",
                                per_step_s=1e-5)
    assert "TiB" in str(ei.value) or "PiB" in str(ei.value)


def test_the_no_integration_guard_works(tmp_path, capsys, no_integration):
    """The guard itself: a valid shot does reach the integrator, and the run fails (so the refusals above prove
    that nothing was integrated)."""
    p = copy_case(tmp_path, SHOT)
    code, _out, err = run(["simulate", str(p)], capsys)
    assert code == 70 and "IntegratorCalled" in err
