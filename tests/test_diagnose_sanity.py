"""The diagnosis judges its own fit and places observations as the data say (issue 9 item 5, issue 16 item 2:
S1-S5, S14, M9). Sessions are built from the shipped example cases/sessions/radar_308_crosswind (a 2.64 m/s
crosswind nobody wrote down) and from reconstruct.diagnosis.synthetic.hidden_effect_case; small --effects lists and no
held-out folds keep every test to a few seconds.
"""

import csv
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from reconstruct.diagnosis.diagnose import Duplicate, check_step, diagnose
from reconstruct.output.diagnose_report import markdown
from reconstruct.diagnosis.synthetic import hidden_effect_case
from reconstruct.errors import InputError
from reconstruct.inputs.observations import (ANCHORS, PLACED_BY_AT, PLACED_BY_ONLY, PLACED_BY_SIGMAS, SigmaDefaults,
                                      load_session, parse_observation_rows, read_observations_csv,
                                      session_from_dict)

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "cases/sessions/radar_308_crosswind.toml"


@pytest.fixture(scope="session")
def example_crosswind():
    """The example session diagnosed for a crosswind (the control of several tests), computed once."""
    return diagnose(load_session(EXAMPLE), effects=["crosswind"], loso=False)
FEW = ["crosswind", "time_offset", "drag_scale", "muzzle_velocity_offset"]


def example_rows() -> list[dict]:
    lines = [ln for ln in (EXAMPLE.with_suffix(".csv")).read_text().splitlines() if not ln.startswith("#")]
    return list(csv.DictReader(lines))


def write_session(tmp_path: Path, rows: list[dict], columns: list[str], *, name="s",
                  toml_edit=lambda t: t) -> Path:
    """The example session with its observations replaced by ``rows`` (and optional TOML changes)."""
    (tmp_path / f"{name}.csv").write_text(",".join(columns) + "\n" + "".join(
        ",".join(str(r.get(c, "")) for c in columns) + "\n" for r in rows))
    text = toml_edit(EXAMPLE.read_text()).replace("radar_308_crosswind.csv", f"{name}.csv")
    (tmp_path / f"{name}.toml").write_text(text)
    return tmp_path / f"{name}.toml"


def _app():
    from reconstruct.cli.diagnose import register
    app = typer.Typer()
    register(app)

    @app.command()
    def _other():  # a second command so typer keeps the sub-command name
        pass
    return app


def cli(*args):
    return CliRunner().invoke(_app(), ["diagnose", *map(str, args)])


# ------------------------------------------------------------------------------------- placement (issue 9.5)
def test_placement_is_inferred_from_which_coordinate_carries_a_sigma(tmp_path):
    csv_text = ("shot,t_s,x_m,y_m,sigma_t_s,sigma_x_m\n"
                "1,0.98,600,-1.4,0.001,\n"      # board with a timer: range exact, time measured -> at x
                "1,0.5,320,0.3,,0.5\n"          # radar sample: time exact, range measured -> at t
                "1,0.6,,0.2,,\n"                # time only -> at t
                "1,,700,-2.1,,\n")              # range only -> at x
    (tmp_path / "o.csv").write_text(csv_text)
    o = read_observations_csv(tmp_path / "o.csv", ["1"])
    assert [ANCHORS[a] for a in o.anchor] == ["x", "t", "t", "x"]
    assert list(o.placement) == [PLACED_BY_SIGMAS, PLACED_BY_SIGMAS, PLACED_BY_ONLY, PLACED_BY_ONLY]
    comp = o.compared
    assert comp[0, 0] and not comp[0, 1]         # the board's time is compared, its range places it
    assert comp[1, 1] and not comp[1, 0]         # the radar's range is compared, its time places it


@pytest.mark.parametrize("sigmas,why", [(",0.001,0.5", "both carry a sigma"), (",,", "neither carries a sigma")])
def test_ambiguous_row_is_an_error_asking_for_at(tmp_path, sigmas, why):
    (tmp_path / "o.csv").write_text("shot,t_s,x_m,y_m,sigma_t_s,sigma_x_m\n1,,700,-2.1,,\n"
                                    f"1,0.98,600,-1.4{sigmas}\n")
    with pytest.raises(InputError) as e:
        read_observations_csv(tmp_path / "o.csv", ["1"])
    msg = str(e.value)
    assert str(tmp_path / "o.csv") in msg and "at (line 3)" in msg and why in msg
    assert "at = x" in msg and "at = t" in msg


def test_explicit_at_always_wins():
    rows = [{"shot": "1", "t_s": 0.98, "x_m": 600.0, "y_m": -1.4, "sigma_t_s": 0.001, "at": "t"},
            {"shot": "1", "t_s": 0.5, "x_m": 320.0, "y_m": 0.3, "sigma_x_m": 0.5, "at": "x"},
            {"shot": "1", "t_s": 0.5, "x_m": 320.0, "y_m": 0.3, "at": "x"}]      # would be ambiguous without it
    o = parse_observation_rows(rows, ["1"], SigmaDefaults(), source="rows")
    assert [ANCHORS[a] for a in o.anchor] == ["t", "x", "x"]
    assert set(o.placement) == {PLACED_BY_AT}


def test_existing_example_sessions_keep_their_placement():
    """The shipped sessions place every row as the old default did (explicit 'at', or t_s when given)."""
    for f in sorted((ROOT / "cases/sessions").glob("*.toml")):
        o = load_session(f).observations
        old = ["t" if np.isfinite(o.values[i, 0]) and p != PLACED_BY_AT else None for i, p in enumerate(o.placement)]
        for i, a in enumerate(o.anchor):
            if old[i] is not None:
                assert ANCHORS[a] == old[i], (f.name, int(o.line[i]))


def test_timer_boards_give_no_spurious_time_offset_or_drag_scale(tmp_path):
    """Boards that record x_m, t_s and only sigma_t_s (the example's acoustic frames without their 'at' column):
    placed at x, the diagnosis finds the crosswind alone. Placed by time (the old default, forced here with
    at = t) the same data yield a spurious time_offset and drag_scale — so this test can fail."""
    rows = example_rows()
    for r in rows:
        if r["at"] == "x":
            r["sigma_t_s"] = "0.001"
        r["at"] = ""
    cols = ["shot", "t_s", "x_m", "y_m", "z_m", "v_mps", "sigma_t_s", "at"]
    ses = load_session(write_session(tmp_path, rows, cols, name="timer"))
    assert {(ANCHORS[a], p) for a, p in zip(ses.observations.anchor, ses.observations.placement, strict=True)} == {
        ("x", PLACED_BY_SIGMAS), ("t", PLACED_BY_ONLY)}
    res = diagnose(ses, effects=FEW, loso=False)
    assert res.selected == ["crosswind"], res.conclusion
    assert res.verdict == "explained"
    assert res.placement["1"] == [{"at": "x", "rows": 10, "decided_by": PLACED_BY_SIGMAS},
                                     {"at": "t", "rows": 15, "decided_by": PLACED_BY_ONLY}]
    md = markdown(res)
    assert "Placement of the observations" in md and "| 1 | x | 10 | sigma columns |" in md

    for r in rows:                      # the control: the same boards placed by time
        if r.get("sigma_t_s"):
            r["at"] = "t"
    wrong = diagnose(load_session(write_session(tmp_path, rows, cols, name="by_time")), effects=FEW, loso=False)
    assert {"time_offset", "drag_scale"} & set(wrong.selected), wrong.selected


# ------------------------------------------------------------------------------------- S2: --threshold
@pytest.mark.parametrize("value", ["nan", "-1", "inf", "0"])
def test_threshold_must_be_finite_and_positive(tmp_path, value):
    r = cli(EXAMPLE, f"--threshold={value}", "--json", "--report", tmp_path / "r.md")
    assert r.exit_code == 2, r.output
    assert "--threshold" in r.stderr and "finite positive" in r.stderr
    assert not (tmp_path / "r.md").exists()
    if value == "nan":   # the API refuses NaN too (it would accept every candidate); the TUI's deliberate
        with pytest.raises(InputError, match="--threshold"):   # "accept the best" (-1e300) stays possible
            diagnose(load_session(EXAMPLE), threshold=math.nan, effects=["crosswind"], loso=False)


# ------------------------------------------------------------------------------------- S3: absurd cells
def test_absurd_cell_is_refused_at_reading(tmp_path):
    rows = example_rows()
    rows[2]["y_m"] = "1e300"
    path = write_session(tmp_path, rows, ["shot", "t_s", "x_m", "y_m", "z_m", "v_mps", "at"])
    with pytest.raises(InputError) as e:
        load_session(path)
    assert str(tmp_path / "s.csv") in str(e.value) and "y_m (line 4)" in str(e.value)
    r = cli(path, "--json")
    assert r.exit_code == 2 and "y_m (line 4)" in r.stderr
    assert r.stdout == "" or "selected" not in json.loads(r.stdout)      # at most the {"error": ...} object
    for bad in ({"y_m": math.inf}, {"v_mps": -5.0}, {"t_s": 2e4}, {"z_m": 3e5}):
        row = {"shot": "1", "t_s": 0.5, "y_m": 0.1, **bad}
        with pytest.raises(InputError, match=next(iter(bad))):
            parse_observation_rows([row], ["1"], SigmaDefaults(), source="rows")


def test_moderate_bad_cell_is_named_as_an_outlier(tmp_path, example_crosswind):
    """A board height typed 3 m off (inside the limits) is named with file, line, shot, quantity and z."""
    rows = example_rows()
    i = next(k for k, r in enumerate(rows) if r["shot"] == "2" and r["x_m"] == "500")
    rows[i]["y_m"] = str(float(rows[i]["y_m"]) + 3.0)
    path = write_session(tmp_path, rows, ["shot", "t_s", "x_m", "y_m", "z_m", "v_mps", "at"])
    res = diagnose(load_session(path), effects=["crosswind"], loso=False)
    line = i + 2                                  # the header, then the rows
    worst = res.outliers[0]
    assert (worst.line, worst.shot, worst.quantity) == (line, "2", "y_m"), res.outliers[:3]
    assert worst.standardized > 5 and worst.file == str(tmp_path / "s.csv")
    assert f"line {line}" in res.conclusion and "outlying" in res.conclusion
    assert len(res.outliers) <= 2
    clean = example_crosswind
    assert clean.outliers == [] and clean.verdict == "explained"


# ------------------------------------------------------------------------------------- S4: beyond the flight
def test_row_beyond_the_flight_is_named_and_excluded(tmp_path):
    rows = example_rows() + [{"shot": "1", "x_m": "1000000", "y_m": "-5", "z_m": "0.1", "at": "x"}]
    path = write_session(tmp_path, rows, ["shot", "t_s", "x_m", "y_m", "z_m", "v_mps", "at"])
    res = diagnose(load_session(path), effects=["crosswind", "drag_scale"], loso=False)
    line = len(rows) + 1                          # the header, then the rows: the appended row is the last
    (ex,) = res.excluded_rows
    assert (ex.line, ex.shot, ex.column, ex.value) == (line, "1", "x_m", 1e6)
    assert "beyond the simulated range" in ex.text
    assert f"line {line}" in res.conclusion and "beyond the simulated range" in res.conclusion
    assert res.selected == ["crosswind"] and res.verdict == "explained"
    assert res.session.observations == len(rows) - 1
    assert any("excluded" in w for w in res.warnings)
    rows[-1]["x_m"] = "2e6"              # beyond any flight the catalogue covers: refused at reading
    with pytest.raises(InputError, match=f"x_m \\(line {line}\\)"):
        load_session(write_session(tmp_path, rows, ["shot", "t_s", "x_m", "y_m", "z_m", "v_mps", "at"], name="far"))


# ------------------------------------------------------------------------------------- S5: duplicated rows
def test_duplicated_rows_are_flagged(tmp_path, example_crosswind):
    rows = example_rows()
    path = write_session(tmp_path, rows + rows, ["shot", "t_s", "x_m", "y_m", "z_m", "v_mps", "at"])
    res = diagnose(load_session(path), effects=["crosswind"], loso=False)
    assert len(res.duplicates) == len(rows)
    assert res.duplicates[0] == Duplicate(file=str(tmp_path / "s.csv"), line=len(rows) + 2, shot="1", same_as_line=2)
    assert "standard errors would be understated" in res.conclusion
    assert any("repeat earlier rows exactly" in w for w in res.warnings)
    single = example_crosswind
    assert single.duplicates == [] and "duplicate" not in single.conclusion


# ------------------------------------------------------------------------------------- S14: not explained
def test_huge_crosswind_session_is_not_explained(tmp_path):
    """A wind far outside what the catalogue can absorb: chi2/n >> 1 must never read 'No significant
    discrepancy'. 1e6 m/s if the session parser accepts it, else the largest wind it does accept."""
    rows = example_rows()
    cols = ["shot", "t_s", "x_m", "y_m", "z_m", "v_mps", "at"]
    ses = None
    for cross in ("1e6 m/s", "100 m/s"):
        try:
            ses = load_session(write_session(tmp_path, rows, cols, toml_edit=lambda t, c=cross: t.replace(
                "[launch]", f'[wind]\ncross = "{c}"\n\n[launch]')))
            break
        except InputError:
            continue
    assert ses is not None and abs(ses.wind.cross) >= 100
    res = diagnose(ses, effects=["crosswind", "drag_scale"], loso=False)
    assert res.fit_quality.chi2_per_dof > 100 and not res.fit_quality.explained
    assert res.verdict == "not_explained"
    assert res.conclusion.startswith("The data are not explained by the model or any catalogue effect")
    assert "No significant discrepancy" not in res.conclusion
    assert any("not explained" in w for w in res.warnings)
    assert "**not explained**" in markdown(res)


def test_fit_judgement_threshold_follows_the_chi2_distribution():
    from reconstruct.diagnosis.diagnose import judge_fit
    assert judge_fit(250.0, 225, 1).explained                 # chi2/dof 1.1: fine
    assert judge_fit(2.5 * 1000, 1000, 1).explained           # p tiny but only 2.5x: a caveat, not a failure
    assert not judge_fit(3.5 * 1000, 1000, 1).explained
    assert judge_fit(28.0, 7, 0).explained                    # chi2/n = 4 on 7 values: p = 2e-4, not 1e-6
    assert not judge_fit(60.0, 7, 0).explained                # p = 1.6e-10


# ------------------------------------------------------------------------------------- M9: no candidate
def test_no_candidate_could_be_tried(tmp_path):
    r = cli(EXAMPLE, "--effects", "mass_unit_slip", "--json", "--no-held-out")
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert out["verdict"] == "no_candidate" and out["candidates_tried"] == []
    assert out["conclusion"].startswith("No candidate effect could be tried")
    assert "mass_unit_slip" in out["conclusion"] and "BC" in out["conclusion"]
    assert "No significant discrepancy" not in out["conclusion"]
    assert "no candidate effect could be tried" in r.stderr
    # even where the nominal model fits (a null case), "nothing tried" is not "no discrepancy"
    case = hidden_effect_case(None, np.random.default_rng(5), scenario="range")
    res = diagnose(session_from_dict(case["session"], "null", rows=case["rows"]), effects=["mass_unit_slip"],
                   loso=False)
    assert res.verdict == "no_candidate" and res.fit_quality.explained
    assert "No significant discrepancy" not in res.conclusion


# ------------------------------------------------------------------------------------- S1: coarse numerics
def test_coarse_step_is_refused_not_explained_by_unit_slips(tmp_path):
    path = write_session(tmp_path, example_rows(), ["shot", "t_s", "x_m", "y_m", "z_m", "v_mps", "at"],
                         toml_edit=lambda t: t.replace("[launch]", '[model]\ndt = "10 s"\n\n[launch]'))
    try:
        ses = load_session(path)
    except InputError as e:            # the session parser already refuses it: then the diagnosis back-stop
        assert "model.dt" in str(e)
        ses = replace(load_session(EXAMPLE), dt=10.0)
    for dt in (10.0, 0.5):
        with pytest.raises(InputError) as e:
            diagnose(replace(ses, dt=dt), effects=["crosswind"], loso=False)
        assert "model.dt" in str(e.value) and "halving" in str(e.value)
    ev, info = check_step(replace(ses, dt=0.05))                 # a fine stated step passes unchanged
    assert ev.dt == 0.05 and info.half_step_change_sigma < 1


def test_automatic_step_is_refined_for_very_precise_data():
    ses = load_session(EXAMPLE)
    sd = SigmaDefaults(t=1e-8, position=1e-7, position_per_range=0.0, velocity=1e-6, velocity_fraction=0.0)
    obs = read_observations_csv(EXAMPLE.with_suffix(".csv"), ses.shot_ids, sd)
    ev, info = check_step(replace(ses, observations=obs, sigma=sd))
    assert info.refined_from_s == 0.02 and ev.dt < 0.02
    ev0, info0 = check_step(ses)                                  # the example itself keeps its step
    assert ev0.dt == 0.02 and info0.refined_from_s is None
