"""Sessions and observations: parsing, defaults, anchors, and bad sessions that must fail clearly."""


import pytest

from reconstruct.diagnosis.diagnose import diagnose
from reconstruct.errors import InputError
from reconstruct.inputs.observations import (ANCHORS, SigmaDefaults, load_session, parse_observation_rows)

SESSION = """
title = "t"
bullet = "litz-308-175-smk-g7"
observations = "obs.csv"
[launch]
muzzle_velocity = "790 m/s"
[[shots]]
id = "a"
quadrant_elevation = "0.2 deg"
[[shots]]
id = 2
quadrant_elevation = "3 mrad"
muzzle_velocity = "2600 ft/s"
"""

CSV = """# comment
shot,t_s,x_m,y_m,z_m,v_mps,sigma_v_mps,at
a,0.1,,,,700,0.5,
a,,300,0.1,0.02,,,
2,0.5,400,0.2,,,,x
2,,800,0,,,,y_desc
"""


def write(tmp_path, session=SESSION, csv=CSV):
    (tmp_path / "s.toml").write_text(session)
    (tmp_path / "obs.csv").write_text(csv)
    return tmp_path / "s.toml"


def test_session_parses_units_ids_anchors_and_default_sigmas(tmp_path):
    s = load_session(write(tmp_path))
    assert s.shot_ids == ["a", "2"]
    assert s.shots[1].muzzle_velocity == pytest.approx(2600 * 0.3048)
    assert s.shots[1].quadrant_elevation == pytest.approx(3e-3)
    o = s.observations
    assert [ANCHORS[a] for a in o.anchor] == ["t", "x", "x", "y_desc"]
    assert o.sigmas[0, 4] == 0.5                                # stated
    assert o.sigmas[1, 2] == pytest.approx(0.005 + 2e-4 * 300)  # default: 5 mm + 0.2 mrad x range
    assert o.sigmas[2, 0] == pytest.approx(0.001)               # default time sigma
    comp = o.compared
    assert comp[2, 0] and not comp[2, 1]                        # row anchored by x compares t, not x
    assert comp[3, 1] and not comp[3, 2]                        # a ground impact compares the range
    assert str(tmp_path / "obs.csv") in s.inputs


def test_shot_in_csv_not_in_session(tmp_path):
    with pytest.raises(InputError) as e:
        load_session(write(tmp_path, csv=CSV + "zz,0.2,,,,690,,\n"))
    assert "obs.csv" in str(e.value) and "shot (line 7)" in str(e.value) and "'zz'" in str(e.value)


def test_session_shot_missing_from_csv(tmp_path):
    csv = "\n".join(l for l in CSV.splitlines() if not l.startswith("2,")) + "\n"
    with pytest.raises(InputError) as e:
        load_session(write(tmp_path, csv=csv))
    assert "shot '2'" in str(e.value) and "no rows" in str(e.value)


@pytest.mark.parametrize("col", ["range", "x", "v_fps", "speed"])
def test_column_without_unit_meaning(tmp_path, col):
    with pytest.raises(InputError) as e:
        load_session(write(tmp_path, csv=f"shot,t_s,{col}\na,0.1,700\n"))
    assert f"column '{col}'" in str(e.value) and "x_m" in str(e.value)


@pytest.mark.parametrize("text", ["", "# only a comment\n", "\n\n"])
def test_empty_file(tmp_path, text):
    with pytest.raises(InputError) as e:
        load_session(write(tmp_path, csv=text))
    assert "obs.csv" in str(e.value) and "empty" in str(e.value)


def test_header_only_and_bad_cells(tmp_path):
    with pytest.raises(InputError, match="at least one observation row"):
        load_session(write(tmp_path, csv="shot,t_s,v_mps\n"))
    with pytest.raises(InputError, match=r"v_mps \(line 2\)"):
        load_session(write(tmp_path, csv="shot,t_s,v_mps\na,0.1,fast\n"))
    with pytest.raises(InputError, match="nothing to compare"):
        load_session(write(tmp_path, csv="shot,t_s,v_mps\na,0.1,\n"))
    with pytest.raises(InputError, match="sigma_v_mps"):
        load_session(write(tmp_path, csv="shot,t_s,v_mps,sigma_v_mps\na,0.1,700,-1\n"))
    with pytest.raises(InputError, match="at \\(line 2\\)"):
        load_session(write(tmp_path, csv="shot,t_s,v_mps,at\na,0.1,700,when\n"))


def test_session_fields_checked(tmp_path):
    with pytest.raises(InputError, match="shots\\[0\\].quadrant_elevation"):
        load_session(write(tmp_path, session=SESSION.replace('"0.2 deg"', "0.2")))
    with pytest.raises(InputError, match="top level"):
        load_session(write(tmp_path, session="bogus = 1\n" + SESSION))
    with pytest.raises(InputError, match="observations"):
        load_session(write(tmp_path, session=SESSION.replace('observations = "obs.csv"', 'observations = "none.csv"')))
    # the names are checked by diagnose (inputs/ does not import diagnosis/), before any work; the type here
    with pytest.raises(InputError, match="candidate_effects"):
        diagnose(load_session(write(tmp_path, session='candidate_effects = ["wind_of_change"]\n' + SESSION)))
    with pytest.raises(InputError, match="candidate_effects"):
        load_session(write(tmp_path, session='candidate_effects = [3]\n' + SESSION))


def test_sigma_table_overrides_defaults():
    sd = SigmaDefaults(t=0.01, position=0.1, position_per_range=0.0)
    o = parse_observation_rows([{"shot": "a", "x_m": 500.0, "y_m": 0.1, "t_s": 0.7, "at": "x"}], ["a"], sd,
                               source="rows")
    assert o.sigmas[0, 2] == pytest.approx(0.1) and o.sigmas[0, 0] == pytest.approx(0.01)
