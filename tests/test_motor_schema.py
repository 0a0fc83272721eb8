"""One Motor and one [motor] schema for rocket entries and sessions (issue 10 item 5; docs/formats.md "[motor]").

The session's old key ``thrust`` is read as ``mean_thrust`` with a deprecation warning naming the file and both keys;
the numbers are the same. Wrong units and types are InputErrors naming the file and the field.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from reconstruct import limits
from reconstruct.cli import main
from reconstruct.diagnosis.effects import ExtendedPointMass
from reconstruct.errors import InputError
from reconstruct.inputs.observations import load_session, session_from_dict
from reconstruct.inputs.shot import read_toml
from reconstruct.physics.motor import DEPRECATED_MOTOR_KEYS, Motor, motor_from_table
from reconstruct.projectiles import bullets
from reconstruct.projectiles.rocket import rocket_from_entry

ROOT = Path(__file__).resolve().parent.parent
SESSION = ROOT / "cases" / "sessions" / "seed000_table4.toml"
NEW = {"mean_thrust": "17600 N", "burn_time": "2.3 s", "propellant_mass": "20.5 kg", "boost_lift_coefficient": 0.005}
OLD = {"thrust": "17600 N", "burn_time": "2.3 s", "propellant_mass": "20.5 kg", "boost_lift_coefficient": 0.005}


def _session_with_motor(motor: dict):
    doc = read_toml(SESSION)
    doc["motor"] = motor
    return session_from_dict(doc, str(SESSION), SESSION.parent)


def _same_motor(a: Motor, b: Motor):
    assert np.array_equal(a.times, b.times) and np.array_equal(a.thrust, b.thrust)
    assert (a.propellant_mass, a.boost_lift_coefficient, a.constant_thrust, a.burn_time) == \
           (b.propellant_mass, b.boost_lift_coefficient, b.constant_thrust, b.burn_time)


def test_the_session_and_the_shots_share_one_motor_class():
    ses = _session_with_motor(dict(NEW))
    assert type(ses.motor) is Motor
    assert ses.motor.constant_thrust == 17600.0 and ses.motor.burn_time == 2.3
    assert ses.motor.propellant_mass == 20.5 and ses.motor.boost_lift_coefficient == 0.005
    assert ses.motor.mass_flow(1.0) == pytest.approx(20.5 / 2.3, rel=1e-14)
    assert not [w for w in ses.warnings if "deprecated" in w]


def test_old_session_key_warns_naming_file_and_both_keys_and_gives_the_same_numbers():
    old, new = _session_with_motor(dict(OLD)), _session_with_motor(dict(NEW))
    _same_motor(old.motor, new.motor)
    dep = [w for w in old.warnings if "deprecated" in w]
    assert len(dep) == 1
    assert str(SESSION) in dep[0] and "motor.thrust" in dep[0] and "motor.mean_thrust" in dep[0]
    assert DEPRECATED_MOTOR_KEYS == {"thrust": "mean_thrust"}


def test_old_and_new_name_together_are_refused():
    with pytest.raises(InputError) as e:
        _session_with_motor({**NEW, "thrust": "17600 N"})
    assert e.value.source == str(SESSION) and e.value.field == "motor.thrust"


def test_old_key_warning_reaches_the_json_warnings_of_diagnose(tmp_path, capsys):
    for suffix in (".toml", ".csv"):
        shutil.copy(SESSION.with_suffix(suffix), tmp_path / SESSION.with_suffix(suffix).name)
    path = tmp_path / SESSION.name
    path.write_text(path.read_text().replace('mean_thrust = "17600 N"', 'thrust = "17600 N"'))
    assert 'thrust = "17600 N"' in path.read_text() and "mean_thrust" not in path.read_text()
    rc = main(["diagnose", str(path), "--json", "--effects", "thrust_factor", "--no-held-out"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    dep = [w for w in out["warnings"] if "deprecated" in w]
    assert len(dep) == 1 and path.name in dep[0] and "motor.thrust" in dep[0] and "motor.mean_thrust" in dep[0]


def test_the_rocket_entrys_motor_table_reads_as_a_session_motor_and_back():
    raw = bullets.raw("rocket-122mm-cargo")
    shot_motor = rocket_from_entry(raw, "rocket.toml").motor
    as_session = motor_from_table(raw["motor"], "S.toml", point_mass_proxy=True)
    _same_motor(shot_motor, as_session)
    # a session's table without the proxy-only key is a rocket entry's table
    session_table = {k: v for k, v in NEW.items() if k != "boost_lift_coefficient"}
    m = motor_from_table(session_table, "rocket.toml")
    assert m.constant_thrust == 17600.0 and m.total_impulse == pytest.approx(17600.0 * 2.3, rel=1e-14)
    # the old name also reads in a rocket entry (one schema), with the warning
    with limits.collecting() as warns:
        _same_motor(motor_from_table({"thrust": "17600 N", "burn_time": "2.3 s", "propellant_mass": "20.5 kg"},
                                     "rocket.toml"), m)
    assert any("rocket.toml" in w and "motor.thrust" in w for w in warns)


def test_time_in_tube_works_for_a_session_too():
    ses = _session_with_motor({**NEW, "time_in_tube": "0.23 s"})
    assert ses.motor.burn_time == pytest.approx(2.07, abs=1e-12)
    assert ses.motor.propellant_mass == pytest.approx(20.5 * 0.9, rel=1e-12)
    assert ses.motor.constant_thrust == 17600.0


@pytest.mark.parametrize("key, value, field", [
    ("mean_thrust", "17600 kg", "motor.mean_thrust"),
    ("mean_thrust", 17600, "motor.mean_thrust"),
    ("mean_thrust", "-5 N", "motor.mean_thrust"),
    ("burn_time", "2.3 m", "motor.burn_time"),
    ("burn_time", "2.3", "motor.burn_time"),
    ("propellant_mass", "20.5 N", "motor.propellant_mass"),
    ("propellant_mass", "0 kg", "motor.propellant_mass"),
    ("boost_lift_coefficient", "0.005", "motor.boost_lift_coefficient"),
    ("boost_lift_coefficient", True, "motor.boost_lift_coefficient"),
    ("time_in_tube", "3 s", "motor.time_in_tube"),
    ("thrust_ratio", 1.0, "motor.thrust_ratio"),
])
def test_wrong_units_and_types_name_the_file_and_field(key, value, field):
    with pytest.raises(InputError) as e:
        _session_with_motor({**NEW, key: value})
    assert e.value.source == str(SESSION) and e.value.field == field


def test_a_wrong_unit_under_the_old_name_is_reported_under_the_name_written():
    with pytest.raises(InputError) as e:
        _session_with_motor({**OLD, "thrust": "17600 kg"})
    assert e.value.source == str(SESSION) and e.value.field == "motor.thrust"
    with limits.collecting(), pytest.raises(InputError) as e:
        motor_from_table({"thrust": "17600 s", "burn_time": "2.3 s", "propellant_mass": "20 kg"}, "r.toml")
    assert e.value.source == "r.toml" and e.value.field == "motor.thrust"


def test_a_session_motor_must_be_constant_and_a_rocket_entry_has_no_boost_lift():
    curve = {"propellant_mass": "20.5 kg", "thrust_curve": [["0 s", "10 kN"], ["1 s", "20 kN"], ["2 s", "10 kN"]]}
    with pytest.raises(InputError) as e:
        _session_with_motor(curve)
    assert e.value.field == "motor.thrust_curve"
    flat = {"propellant_mass": "20.5 kg", "thrust_curve": [["0 s", "17600 N"], ["2.3 s", "17600 N"]]}
    assert _session_with_motor(flat).motor.constant_thrust == 17600.0
    assert motor_from_table(curve, "r.toml").constant_thrust is None
    with pytest.raises(InputError) as e:
        motor_from_table({**NEW}, "r.toml")
    assert e.value.source == "r.toml" and e.value.field == "motor.boost_lift_coefficient"


def test_the_point_mass_proxy_refuses_a_thrust_curve_given_in_code():
    tri = Motor(np.array([0.0, 0.5, 2.0]), np.array([0.0, 30000.0, 0.0]), 20.0)
    ses = load_session(SESSION)
    with pytest.raises(ValueError, match="constant-thrust"):   # refused before the set-up is looked at
        ExtendedPointMass(ses.projectile, ses.atmosphere, ses.wind, ses.gravity, None, tri)


def test_motor_limits_hold_for_both_users():
    with limits.collecting() as warns:
        _session_with_motor({**NEW, "mean_thrust": "50 N"})
    assert any("motor.mean_thrust" in w and "50 N" in w for w in warns)
    with limits.collecting() as warns:
        motor_from_table({"mean_thrust": "50 N", "burn_time": "2.3 s", "propellant_mass": "20 kg"}, "r.toml")
    assert any("r.toml" in w and "motor.mean_thrust" in w for w in warns)
    with pytest.raises(InputError) as e:
        motor_from_table({"mean_thrust": "17600 N", "burn_time": "1000 s", "propellant_mass": "20 kg"}, "r.toml")
    assert e.value.field == "motor.burn_time"
