"""Diagnosis: hidden effects it must name and recover, a null case, two effects, indistinguishable effects,
the CLI (JSON on stdout, report, model file, recording, exit code 2 on bad sessions), and the table API.

The data come from reconstruct.diagnosis.synthetic.hidden_effect_case: a truth computed by an independent path (core
PointMass + DOPRI5 at 1e-10, layered winds, the true station air, earth rotation, a yaw-of-repose spin-drift
truth, per-shot muzzle-velocity and angle jitter, noise at the stated sigmas).
"""

import inspect
import json
import math
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from reconstruct.diagnosis.diagnose import diagnose, diagnose_table
from reconstruct.diagnosis.effects import CATALOGUE
from reconstruct.diagnosis.synthetic import BULLET_EFFECTS, ROCKET_EFFECTS, hidden_effect_case
from reconstruct.inputs.observations import session_from_dict

ROOT = Path(__file__).resolve().parent.parent


def run_case(effect, seed, second=None, scenario=None, **kw):
    case = hidden_effect_case(effect, np.random.default_rng(seed), second=second, scenario=scenario)
    ses = session_from_dict(case["session"], f"hidden-{effect}-{seed}", rows=case["rows"])
    return case, diagnose(ses, loso=kw.pop("loso", False), **kw)


def diagnosed(effect, seed):
    """The hidden-effect suite's diagnosis of ``effect``: one round of the search. The suite asks whether the
    hidden effect is the one the search names first (every sweep of benchmarks/diagnose_results.md names a
    bullet's hidden effect in the first round and accepts nothing after it) and what its fit alone recovers;
    the later rounds are test_two_effects_at_once's."""
    return run_case(effect, seed, max_effects=1)


def fitted(res, name):
    for d in res.selected_detail:
        if d.effect == name:
            return d
    # indistinguishable partner: the same fitted number (drag_scale <-> air_density)
    for g in res.indistinguishable:
        if name in g.effects:
            for d in res.selected_detail:
                if d.effect in g.effects:
                    return d
    return None


def named(res, name) -> bool:
    if name in res.selected:
        return True
    return any(name in g.effects and set(g.effects) & set(res.selected) for g in res.indistinguishable
               if {"drag_scale", "air_density"} >= set(g.effects) or name in ("air_density",))


def recovered(case, res, name) -> tuple[bool, str]:
    """Is the fitted parameter within tolerance of the truth?"""
    truth = case["truth"]["values"][name]
    d = fitted(res, name)
    if d is None:
        return False, "not fitted"
    p, se = d.parameters, d.standard_errors or {}
    if CATALOGUE[name].discrete:
        ok = abs(p["factor"] / truth["factor"] - 1) < 0.03
        return ok, f"factor {p['factor']:.4g} vs {truth['factor']:.4g}"
    if name == "spin_drift":
        ok = abs(d.drift_m / truth["drift_m"] - 1) < 0.25
        return ok, f"drift {d.drift_m:.3f} vs {truth['drift_m']:.3f} m"
    if name == "drag_mach_shape":
        k, tv = "slope_per_mach", truth["slope_per_mach"]
        return abs(p[k] - tv) < 0.3 * abs(tv) + 0.02, f"slope {p[k]:.3g} vs {tv:.3g}"
    if name == "drag_factor_vs_elevation":
        return abs(p["k0"] - truth["k0"]) < 0.02 + 0.2 * abs(truth["k0"]), f"k0 {p['k0']:.3g} vs {truth['k0']:.3g}"
    (k, tv), = truth.items()
    if name in ("air_density",) and k not in p:
        k = "fraction"
    v = p[k]
    s = se.get(k) or 0.0
    rel = {"crosswind": 0.2, "range_wind": 0.2, "vertical_wind": 0.25, "coriolis": 0.0}.get(name, 0.15)
    absolute = {"coriolis": math.radians(12), "muzzle_velocity_offset": 1.0, "launch_angle_bias": 1e-4,
                "azimuth_bias": 1e-4, "time_offset": 1e-3, "crosswind": 0.3, "range_wind": 0.5,
                "vertical_wind": 0.3, "lift_factor": 5.0}.get(name, 0.01)
    ok = abs(v - tv) <= rel * abs(tv) + absolute + 3 * s
    return ok, f"{k} {v:.4g} ± {s:.2g} vs truth {tv:.4g}"


#: every effect of the catalogue, every run, each with its own seed (a seeded stream); air_density and crosswind
#: take the seeds of the tests below that check them together with what else their diagnosis shows (one
#: diagnosis, one test: a cache shared between tests would not survive pytest-xdist's workers)
_rng = np.random.default_rng(20240605)
SEEDS = {e: int(_rng.integers(1000)) for e in CATALOGUE}
SEEDS.update(air_density=21, crosswind=8)
CHECKED_ELSEWHERE = {"air_density": "test_indistinguishable_effects_are_reported_with_the_measurement_that_separates_them",
                     "crosswind": "test_extended_model_from_the_file_predicts_the_measured_hits"}


def test_the_hidden_effect_suite_covers_the_whole_catalogue():
    assert set(SEEDS) == set(CATALOGUE) == set(BULLET_EFFECTS) | set(ROCKET_EFFECTS)
    assert ROCKET_EFFECTS == ["thrust_factor", "lift_factor", "drag_factor_vs_elevation", "boost_attitude_lag"]
    for effect, test in CHECKED_ELSEWHERE.items():
        assert f'assert_named_and_recovered(case, res, "{effect}")' in inspect.getsource(globals()[test])


def assert_named_and_recovered(case, res, effect):
    assert case["truth"]["effects"] == [effect] and effect in case["truth"]["values"]
    assert named(res, effect), (effect, res.selected, res.conclusion)
    ok, msg = recovered(case, res, effect)
    assert ok, msg


@pytest.mark.parametrize("effect", [e for e in CATALOGUE if e not in CHECKED_ELSEWHERE])
def test_hidden_effect_is_named_and_recovered(effect):
    case, res = diagnosed(effect, SEEDS[effect])
    assert_named_and_recovered(case, res, effect)


def test_null_case_names_nothing():
    for seed, scen in ((5, "range"), (6, "tracking")):
        case, res = run_case(None, seed, scenario=scen)
        assert res.selected == [], (scen, res.conclusion)
        assert res.conclusion.startswith("No significant discrepancy")
        assert res.gain["held_out"]["note"]


def test_two_effects_at_once():
    case, res = run_case("crosswind", 17, second="muzzle_velocity_offset", loso=True)
    assert set(res.selected) >= {"crosswind", "muzzle_velocity_offset"}, res.conclusion
    assert res.confounded == [], res.confounded      # a crosswind and a muzzle velocity error: separable
    for n in ("crosswind", "muzzle_velocity_offset"):
        ok, msg = recovered(case, res, n)
        assert ok, msg
    g = res.gain
    assert g["in_sample"]["reduction_percent"] > 50 and g["held_out"]["reduction_percent"] > 50
    assert g["held_out"]["rms_normalized_extended"] < 1.5


def test_indistinguishable_effects_are_reported_with_the_measurement_that_separates_them():
    case, res = diagnosed("air_density", SEEDS["air_density"])
    assert_named_and_recovered(case, res, "air_density")
    groups = [set(g.effects) for g in res.indistinguishable]
    assert {"drag_scale", "air_density"} in groups, res.indistinguishable
    assert "cannot tell" in res.conclusion and "atmosphere" in res.conclusion


def test_diagnose_table_for_validate():
    """A seed-style table (observed drops and TOFs at ranges) passed as rows; the cause comes back named."""
    case = hidden_effect_case("muzzle_velocity_offset", np.random.default_rng(3))
    rows = [r for r in case["rows"] if "x_m" in r]          # only the target boards, as a paper's table
    res = diagnose_table(rows, session=case["session"], source="seed table (test)")
    assert res["selected"][:1] == ["muzzle_velocity_offset"], res["conclusion"]
    assert "muzzle velocity" in res["conclusion"]
    # the table API returns the documented JSON: what `diagnose --json` prints, through JSON and back unchanged
    assert json.loads(json.dumps(res)) == res
    assert list(res) == [k for k in DOCUMENTED_KEYS if k != "provenance"]   # provenance: the command's
    assert res["session"] == {"title": case["session"]["title"], "source": "seed table (test)", "shots": 5,
                              "observations": len(rows), "values": res["nominal"]["n"], "model": "point mass",
                              "integration_step_s": res["numerics"]["integration_step_s"]}
    # the table's values are compared (time, drop, lateral at every board), and they alone recover the offset
    assert res["nominal"]["n"] == 3 * len(rows)
    (d,) = [d for d in res["selected_detail"] if d["effect"] == "muzzle_velocity_offset"]
    dv, se = d["parameters"]["dv"], d["standard_errors"]["dv"]
    truth = case["truth"]["values"]["muzzle_velocity_offset"]["dv"]
    assert abs(dv - truth) <= 0.15 * abs(truth) + 1.0 + 3 * se, (dv, se, truth)


# ---------------------------------------------------------------------------------------------- CLI
DOCUMENTED_KEYS = ["session", "nominal", "candidates", "not_applicable", "selected", "selected_detail",
                   "indistinguishable", "confounded", "threshold_delta_bic", "extended", "candidates_tried", "placement", "numerics",
                   "fit_quality", "outliers", "duplicates", "excluded_rows", "unreached_rows", "verdict", "conclusion",
                   "warnings", "gain", "unexplained", "selection_stability", "provenance"]


def _app():
    from reconstruct.cli.diagnose import register
    app = typer.Typer()
    register(app)

    @app.command()
    def _other():  # a second command so typer keeps the sub-command name
        pass
    return app


def test_cli_json_report_model_file_and_recording(tmp_path):
    from reconstruct.output.recording import entity_paths
    r = CliRunner().invoke(_app(), ["diagnose", str(ROOT / "cases/sessions/radar_308_crosswind.toml"), "--json",
                                    "--report", str(tmp_path / "r.md"), "--model-file-out", str(tmp_path / "m.toml"),
                                    "--rrd", str(tmp_path / "d.rrd"), "--no-held-out",
                                    "--effects", "crosswind,azimuth_bias,spin_drift,drag_scale"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert out["selected"] == ["crosswind"]
    assert list(out) == DOCUMENTED_KEYS     # docs/diagnose.md, "Outputs"; in the order diagnose has printed them
    assert "rms" in out["nominal"] and "rms_normalized_extended" in out["gain"]["in_sample"]
    # --no-held-out: no leave-one-shot-out refits (test_two_effects_at_once checks them)
    assert "rms_normalized_extended" not in out["gain"]["held_out"]
    assert out["provenance"]["settings"]["leave_one_shot_out"] is False
    # --effects: only those are tried (the whole catalogue is the hidden-effect suite's)
    assert out["candidates_tried"] == ["crosswind", "azimuth_bias", "spin_drift", "drag_scale"]
    assert out["provenance"]["inputs_sha256"]
    assert "crosswind" in (tmp_path / "r.md").read_text()
    from reconstruct.diagnosis.model_file import read_model_file
    assert read_model_file(tmp_path / "m.toml").names() == ["crosswind"]
    paths = entity_paths(tmp_path / "d.rrd")
    assert any(p.startswith("/diagnose/residuals/z_m/extended") for p in paths), sorted(paths)[:5]
    assert "/report" in paths


@pytest.mark.parametrize("csv", ["", "shot,range\n1,100\n", "shot,t_s,v_mps\n99,0.1,700\n"])
def test_cli_bad_session_exits_2_without_output(tmp_path, csv):
    (tmp_path / "s.toml").write_text('bullet = "litz-308-175-smk-g7"\nobservations = "o.csv"\n[launch]\n'
                                     'muzzle_velocity = "790 m/s"\n[[shots]]\nid = "1"\nquadrant_elevation = "0.2 deg"\n')
    (tmp_path / "o.csv").write_text(csv)
    r = CliRunner().invoke(_app(), ["diagnose", str(tmp_path / "s.toml"), "--json", "--report", str(tmp_path / "r.md"),
                                    "--model-file-out", str(tmp_path / "m.toml")])
    assert r.exit_code == 2
    assert set(json.loads(r.stdout)) == {"error"}  # with --json stdout holds only the error object
    assert "o.csv" in r.stderr
    assert not (tmp_path / "r.md").exists() and not (tmp_path / "m.toml").exists()


def test_extended_model_from_the_file_predicts_the_measured_hits(tmp_path):
    """The model file written by diagnose, applied through simulate_with_model, moves the path onto the hits."""
    from reconstruct.diagnosis.model_file import read_model_file, simulate_with_model, write_model_file
    from reconstruct.inputs.shot import shot_from_dict
    from reconstruct.flight.simulate import simulate
    case, res = diagnosed("crosswind", SEEDS["crosswind"])
    assert_named_and_recovered(case, res, "crosswind")
    write_model_file(tmp_path / "m.toml", res)
    doc = case["session"]
    sh = doc["shots"][0]
    shot = shot_from_dict({"bullet": doc["bullet"], "atmosphere": doc["atmosphere"],
                           "launch": {"muzzle_velocity": sh["muzzle_velocity"], "quadrant_elevation": sh["quadrant_elevation"],
                                      "azimuth": doc["launch"]["azimuth"], "muzzle_height": "100 m"},
                           "model": {"ranges": ["1000 m"], "max_range": "1001 m"}}, "t")
    tr = simulate_with_model(shot, read_model_file(tmp_path / "m.toml"))
    hit = [r for r in case["rows"] if r.get("x_m") == 1000.0 and r["shot"] == "1"][0]
    nominal = simulate(shot)
    assert abs(tr.pos[-1, 2] - hit["z_m"]) < 0.6        # board sigma 0.2 m
    assert abs(nominal.pos[-1, 2] - hit["z_m"]) > 1.0   # the nominal model misses by more


# ---------------------------------------------------------------------------------------------- full sweep
SWEEP = [(e, s) for e in list(CATALOGUE) for s in (101, 202, 303)]


@pytest.mark.slow
@pytest.mark.parametrize("effect,seed", SWEEP, ids=[f"{e}-{s}" for e, s in SWEEP])
def test_full_sweep(effect, seed):
    case, res = run_case(effect, seed)
    assert named(res, effect), (effect, res.selected, res.conclusion)
    ok, msg = recovered(case, res, effect)
    assert ok, msg
