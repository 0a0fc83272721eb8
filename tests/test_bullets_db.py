"""The bullet database checked whole (issue 9 items 1 and 6, issue 15 item 6): user databases beside the shipped one,
clashes and broken entries as errors naming the file, `bullets check`, calibre search, tidy JSON, traceable sources
and bc_sigma in every entry, and `solve` sampling the BC."""

import json
import re
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from reconstruct.projectiles import bullets
from reconstruct.cli import app
from reconstruct.errors import InputError

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = sorted((ROOT / "bullets_db").glob("*.toml"))
runner = CliRunner()

USER_BULLET = """id = "{id}"
name = "My test bullet {id}"
calibre = ".308/7.62x51"
aliases = {aliases}
mass = "150 gr"
diameter = "0.308 in"
drag_function = "G7"
bc = 0.21
bc_sigma = 0.04

[[sources]]
what = "everything"
citation = "Doe, J., 'Chronograph firings', lab report 12, 2024"
"""


def user_bullet(folder: Path, bid: str, aliases=("my-alias",), text=None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / f"{bid}.toml"
    p.write_text(text if text is not None else USER_BULLET.format(id=bid, aliases=json.dumps(list(aliases))))
    return p


@pytest.fixture(autouse=True)
def clean_config(monkeypatch):
    """Every test starts and ends with the shipped database only."""
    monkeypatch.delenv(bullets.ENV_VAR, raising=False)
    bullets.configure([])
    yield
    bullets.configure([])


def cli(*args, env=None):
    return runner.invoke(app, list(args), env=env)


# ---- user databases ------------------------------------------------------------------------------------------------

def test_shipped_database_is_every_file_of_bullets_db():
    assert len(SHIPPED) >= 30
    assert sorted(bullets.list_ids()) == sorted(p.stem for p in SHIPPED)
    assert bullets.shipped_dir().resolve() == (ROOT / "bullets_db").resolve()  # editable install: the same folder


def test_env_var_adds_user_folders_beside_the_shipped_ones(tmp_path, monkeypatch):
    a = user_bullet(tmp_path / "a", "user-a", aliases=["UA"])
    b = user_bullet(tmp_path / "b", "user-b", aliases=["UB"])
    monkeypatch.setenv(bullets.ENV_VAR, f"{a.parent}{__import__('os').pathsep}{b.parent}")
    ids = bullets.list_ids()
    assert {"user-a", "user-b"} <= set(ids) and len(ids) == len(SHIPPED) + 2
    assert bullets.resolve_id("ub") == "user-b"
    p = bullets.load("UA")
    assert p.bc == 0.21 and p.bc_sigma == 0.04
    monkeypatch.delenv(bullets.ENV_VAR)        # the cache follows the configuration
    assert "user-a" not in bullets.list_ids()


def test_bullets_db_option_is_repeatable_and_used_by_commands(tmp_path):
    user_bullet(tmp_path / "a", "user-a", aliases=["UA"])
    user_bullet(tmp_path / "b", "user-b", aliases=["UB"])
    r = cli("--bullets-db", str(tmp_path / "a"), "--bullets-db", str(tmp_path / "b"), "bullets", "list", "--json")
    assert r.exit_code == 0, r.output
    ids = [row["id"] for row in json.loads(r.stdout)]
    assert "user-a" in ids and "user-b" in ids and len(ids) == len(SHIPPED) + 2
    # a simulate with the user's bullet, by alias
    r = cli("--bullets-db", str(tmp_path / "a"), "simulate", "--bullet", "UA", "--mv", "2700 ft/s", "--qe", "1 deg",
            "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["projectile"]["id"] == "user-a"
    # the next command without the option no longer sees it
    r = cli("bullets", "show", "UA")
    assert r.exit_code == 2 and "UA" in r.stderr


def test_id_clash_with_a_shipped_bullet_names_both_files(tmp_path):
    mine = user_bullet(tmp_path / "db", "litz-308-175-smk-g7", aliases=["x-unique"])
    r = cli("--bullets-db", str(tmp_path / "db"), "bullets", "list")
    assert r.exit_code == 2
    assert str(mine) in r.stderr and "bullets_db/litz-308-175-smk-g7.toml" in r.stderr


def test_alias_clash_names_both_files(tmp_path):
    mine = user_bullet(tmp_path / "db", "my-b2", aliases=["B2"])
    bullets.configure([tmp_path / "db"])
    with pytest.raises(InputError) as e:
        bullets.list_ids()
    msg = str(e.value)
    assert str(mine) in msg and "sierra-2190-308-150-hpbt.toml" in msg and "aliases" in msg


def test_two_user_folders_with_one_id_clash(tmp_path):
    a = user_bullet(tmp_path / "a", "same-id", aliases=["SA"])
    b = user_bullet(tmp_path / "b", "same-id", aliases=["SB"])
    bullets.configure([a.parent, b.parent])
    with pytest.raises(InputError) as e:
        bullets.list_ids()
    assert str(a) in str(e.value) and str(b) in str(e.value)


@pytest.mark.parametrize("kind, text, field", [
    ("empty", "", "(file)"),
    ("malformed", "id = \"bad\"\nmass = \n", "(file)"),
    ("no sources", USER_BULLET.split("[[sources]]")[0].format(id="bad", aliases="[]"), "sources"),
    ("no mass", USER_BULLET.format(id="bad", aliases="[]").replace('mass = "150 gr"\n', ""), "mass"),
    ("wrong id", USER_BULLET.format(id="other", aliases="[]"), "id"),
    ("two drags", USER_BULLET.format(id="bad", aliases="[]").replace("bc = 0.21", "bc = 0.21\ncd = 0.3"), "bc"),
    ("bc_sigma text", USER_BULLET.format(id="bad", aliases="[]").replace("bc_sigma = 0.04", 'bc_sigma = "4 %"'),
     "bc_sigma"),
    ("bc_sigma too big", USER_BULLET.format(id="bad", aliases="[]").replace("bc_sigma = 0.04", "bc_sigma = 2"),
     "bc_sigma"),
    ("source without citation", USER_BULLET.format(id="bad", aliases="[]").replace('citation = "Doe',
                                                                                    'citation = ""\nnotes = "Doe'),
     "sources[0].citation"),
    ("unknown source field", USER_BULLET.format(id="bad", aliases="[]").replace("citation", "cite"),
     "sources[0].cite"),
], ids=lambda v: v if isinstance(v, str) and len(v) < 30 else "")
def test_broken_entry_is_an_error_naming_the_file_at_load(tmp_path, kind, text, field):
    p = user_bullet(tmp_path / "db", "bad", text=text)
    r = cli("--bullets-db", str(p.parent), "bullets", "list", "--json")
    assert r.exit_code == 2, (kind, r.output)
    assert str(p) in r.stderr and f"field '{field}'" in r.stderr, r.stderr
    err = json.loads(r.stdout)["error"]
    assert err["source"] == str(p) and err["field"] == field


def test_directory_named_like_an_entry_is_an_error(tmp_path):
    (tmp_path / "db" / "x.toml").mkdir(parents=True)
    user_bullet(tmp_path / "db", "fine")
    r = cli("--bullets-db", str(tmp_path / "db"), "bullets", "list")
    assert r.exit_code == 2
    assert str(tmp_path / "db" / "x.toml") in r.stderr and "directory" in r.stderr


def test_unreadable_entry_is_an_error(tmp_path):
    p = user_bullet(tmp_path / "db", "bin", text="")
    p.write_bytes(b"\xff\xfe\x00garbage")
    r = cli("--bullets-db", str(p.parent), "bullets", "list")
    assert r.exit_code == 2 and str(p) in r.stderr


def test_missing_or_empty_folder_is_an_error_saying_where_it_looked(tmp_path):
    r = cli("--bullets-db", str(tmp_path / "nowhere"), "bullets", "list")
    assert r.exit_code == 2 and str(tmp_path / "nowhere") in r.stderr and "no such folder" in r.stderr
    (tmp_path / "empty").mkdir()
    r = cli("bullets", "list", env={bullets.ENV_VAR: str(tmp_path / "empty")})
    assert r.exit_code == 2 and str(tmp_path / "empty") in r.stderr and "no bullets" in r.stderr
    assert "0 bullets" not in r.stdout


def test_unknown_bullet_says_where_it_looked(tmp_path):
    user_bullet(tmp_path / "db", "user-a")
    r = cli("--bullets-db", str(tmp_path / "db"), "bullets", "show", "nonexistent")
    assert r.exit_code == 2 and str(tmp_path / "db") in r.stderr and "shipped" in r.stderr


# ---- bullets check -------------------------------------------------------------------------------------------------

def test_check_reports_every_problem_with_file_and_field(tmp_path):
    db = tmp_path / "db"
    good = user_bullet(db, "good-one")
    neg = user_bullet(db, "neg-bc", text=USER_BULLET.format(id="neg-bc", aliases="[]").replace("bc = 0.21",
                                                                                               "bc = -0.2"))
    empty = user_bullet(db, "empty-one", text="")
    aero = user_bullet(db, "bad-aero", text=USER_BULLET.format(id="bad-aero", aliases="[]")
                       + '\n[aero]\nreference_diameter = "7.82 mm"\nbogus = 1\n')
    r = cli("bullets", "check", str(db), "--json")
    assert r.exit_code == 2
    out = json.loads(r.stdout)
    assert out["checked"] == [str(good)]
    probs = {(p["source"], p["field"]) for p in out["problems"]}
    assert (str(neg), "projectile.bc") in probs
    assert (str(empty), "(file)") in probs
    assert any(src == str(aero) and f.startswith("aero") for src, f in probs), probs
    r = cli("bullets", "check", str(db))
    assert r.exit_code == 2 and str(neg) in r.stderr and "3 problems" in r.stderr


def test_check_of_a_good_folder_and_of_the_shipped_database(tmp_path):
    user_bullet(tmp_path / "db", "good-one")
    r = cli("bullets", "check", str(tmp_path / "db"))
    assert r.exit_code == 0, r.output
    r = cli("bullets", "check", "--json")
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert len(out["checked"]) == len(SHIPPED) and out["problems"] == [] and out["warnings"] == []


def test_check_finds_a_clash_with_the_shipped_database(tmp_path):
    user_bullet(tmp_path / "db", "my-b2", aliases=["b2"])
    r = cli("bullets", "check", str(tmp_path / "db"))
    assert r.exit_code == 2 and "sierra-2190-308-150-hpbt.toml" in r.stderr


def test_check_of_a_missing_folder(tmp_path):
    r = cli("bullets", "check", str(tmp_path / "nope"))
    assert r.exit_code == 2 and str(tmp_path / "nope") in r.stderr


# ---- list: search, JSON, table ---------------------------------------------------------------------------------------

def listed(*args):
    r = cli("bullets", "list", "--json", *args)
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def test_search_223_finds_223_and_556_bullets():
    want = {p.stem for p in SHIPPED if tomllib.loads(p.read_text())["calibre"] == ".223/5.56"}
    assert len(want) >= 4
    for q in ("223", ".223", "5.56", "5.56x45"):
        got = {r["id"] for r in listed("--search", q)}
        assert got == want, (q, got ^ want)


def test_calibre_aliases_in_search_and_calibre_filter():
    nato = {r["id"] for r in listed("--search", "7.62x51")}
    assert {r["id"] for r in listed("--search", "308")} >= nato and "m80-762x51-147-ball" in nato
    nine = {r["id"] for r in listed("--calibre", "9x19")}
    assert nine == {"generic-9mm-115-fmj", "generic-9mm-124-jhp", "generic-9mm-147-jhp"}
    assert {r["id"] for r in listed("--calibre", "12.7x99")} == {"m33-50bmg-ball"}
    assert listed("--search", "no-such-bullet-anywhere") == []


def test_list_json_has_every_shipped_bullet_without_float_noise():
    r = cli("bullets", "list", "--json")
    rows = json.loads(r.stdout)
    assert sorted(x["id"] for x in rows) == sorted(p.stem for p in SHIPPED)
    m193 = next(x for x in rows if x["id"] == "m193-556x45-55-fmjbt")
    assert m193["mass_gr"] == 55.0 and '"mass_gr": 55.0,' in r.stdout
    # no number carries more than 6 significant digits
    for num in re.findall(r"(?<![\w.])-?\d+\.\d+(?:e-?\d+)?", r.stdout):
        digits = num.lstrip("-").split("e")[0].replace(".", "").strip("0")
        assert len(digits) <= 6, num
    assert bullets.significant(55.000000000000014) == 55.0 and bullets.significant(0.00356394334) == 0.00356394


def test_list_table_fits_80_columns_without_breaking_ids():
    r = runner.invoke(app, ["bullets", "list"], env={"COLUMNS": "80"})
    assert r.exit_code == 0
    lines = r.stdout.splitlines()
    assert max(len(x) for x in lines) <= 80
    first_cells = {ln.split()[0] for ln in lines if ln.strip()}
    for p in SHIPPED:
        assert p.stem in first_cells, p.stem      # whole, on one line
    assert "…" not in r.stdout


def test_show_prints_sources_and_bc_sigma():
    r = cli("bullets", "show", "litz-308-175-smk-g7")
    assert r.exit_code == 0
    assert "Sources" in r.stdout and "Litz" in r.stdout and "bc_sigma" in r.stdout and "2.0 %" in r.stdout
    info = json.loads(cli("bullets", "show", "B2", "--json").stdout)
    assert info["bc_sigma"] == 0.02 and info["sources"] and info["mass_gr"] == 150.0


# ---- the data: traceable sources, bc_sigma -------------------------------------------------------------------------

LOCAL_PATH = re.compile(r"(?<![\w:/.])(/(work|home|tmp|usr|root|mnt|Users)/|\.\./|~/|[A-Za-z]:\\)")
UNTRACEABLE = re.compile(r"code[- ]?search|code[- ]index|search corp|corpora|found by search|in this session", re.I)
PUBLIC = re.compile(r"https?://|\b(1[89]|20)\d\d\b|\bBRL\b|DTIC|doi|[A-Z][a-z]+, [A-Z]\.")


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_entry_cites_public_sources_and_states_bc_sigma(path):
    text = path.read_text()
    assert not LOCAL_PATH.search(text), LOCAL_PATH.search(text).group(0)
    assert not UNTRACEABLE.search(text), UNTRACEABLE.search(text).group(0)
    d = tomllib.loads(text)
    assert d["sources"] and all(isinstance(s, dict) and s["citation"].strip() for s in d["sources"])
    public = [s for s in d["sources"] if PUBLIC.search(" ".join(str(v) for v in s.values()))]
    estimates = [s for s in d["sources"] if s["citation"].startswith("Estimate")]
    assert public or estimates, "no public source and no stated estimate"
    assert 0.0 < d["bc_sigma"] <= bullets.BC_SIGMA_MAX
    assert any(s["what"].startswith("bc_sigma") and len(s.get("notes", "")) > 20 for s in d["sources"]), \
        "where bc_sigma comes from"


# ---- solve samples the BC ------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def rifle_case():
    from reconstruct.inputs.scene import load_case
    return load_case(ROOT / "cases" / "outdoor-rifle-wall-300m.toml")


def test_solve_samples_the_drag_with_bc_sigma(rifle_case):
    from reconstruct.inverse import solve
    case = rifle_case
    sig = case.projectile.bc_sigma
    assert sig == 0.02
    exact = replace(case, projectile=replace(case.projectile, bc_sigma=None))
    loose = replace(case, projectile=replace(case.projectile, bc_sigma=0.10))
    r0 = solve(exact, 1500, seed=5)
    r1 = solve(loose, 1500, seed=5)
    assert r0.status == r1.status == "ok"
    assert np.all(r0.solutions["drag_scale"] == 1.0)
    ds = r1.solutions["drag_scale"]
    assert abs(np.std(ds) - 0.10) < 0.01 and abs(np.mean(ds) - 1.0) < 0.01
    # the exact paths fly with the sampled drag and land on the sampled muzzle height (the predictor, then one Newton
    # step on the exact path where it missed by more than 1 mm)
    assert r1.numerics["predictor_height_miss_m"]["p99_abs"] < 0.05
    assert r1.numerics["height_miss_m"]["p99_abs"] < 0.002
    # each path flew with its own drag: more drag, more speed lost between muzzle and impact
    w = r1.solutions["weight"] > 0
    corr = np.corrcoef(ds[w], r1.solutions["impact_speed_mps"][w])[0, 1]
    assert corr < -0.3, corr
    # ~170 m/s lost over ~300 m; 10 % drag adds ~17 m/s to the 27 m/s spread from geometry: sqrt(27^2+17^2) = 32
    assert np.std(r1.solutions["impact_speed_mps"][w]) > 1.1 * np.std(r0.solutions["impact_speed_mps"][
        r0.solutions["weight"] > 0])
    # the stated assumption and the JSON name the bc_sigma used
    assert "10.0 %" in " ".join(r1.summary["assumptions"]) and r1.summary["projectile"]["bc_sigma"] == 0.10


def test_exact_bc_reproduces_the_unsampled_solve(rifle_case):
    """bc_sigma 0 changes nothing: the BC deviates come from their own stream and the table has one drag node."""
    from reconstruct.inverse import solve
    exact = replace(rifle_case, projectile=replace(rifle_case.projectile, bc_sigma=None))
    a = solve(exact, 800, seed=2)
    b = solve(replace(exact, projectile=replace(exact.projectile, bc_sigma=0.0)), 800, seed=2)
    assert np.array_equal(a.solutions["e_m"], b.solutions["e_m"])


def test_case_report_lists_bc_sigma(rifle_case, tmp_path):
    out = tmp_path / "r.md"
    r = cli("solve", str(ROOT / "cases" / "outdoor-rifle-wall-300m.toml"), "--samples", "800", "--report", str(out))
    assert r.exit_code == 0, r.output
    text = out.read_text()
    assert "bc_sigma) 2.0 %" in text
