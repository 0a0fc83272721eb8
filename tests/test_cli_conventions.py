"""CLI conventions (issue 9 item 3, issue 15, issue 16 S17/M3): help for every option of every command, -h and
--version, texts that print [solver] literally, no <bool> placeholder, validate's --only and reference-file errors,
one JSON error object with --json, errors on one line off a terminal."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import typer
from typer.core import TyperArgument, TyperOption
from typer.testing import CliRunner

import reconstruct.data
from reconstruct import __version__

from reconstruct.validation import validate
from reconstruct.cli import app

runner = CliRunner()
ROOT_CMD = typer.main.get_command(app)


def command_paths():
    """Every command and sub-command of the tree: (path of names, click command)."""
    out = []

    def walk(cmd, path):
        out.append((path, cmd))
        for name, sub in sorted(getattr(cmd, "commands", {}).items()):
            walk(sub, path + [name])

    walk(ROOT_CMD, [])
    return out


PATHS = command_paths()
IDS = [" ".join(p) or "(root)" for p, _ in PATHS]


def test_the_tree_has_the_commands():
    names = {" ".join(p) for p, _ in PATHS}
    assert {"simulate", "solve", "diagnose", "firing-table", "validate", "tui", "bullets list", "bullets show"} <= names


@pytest.mark.parametrize("path,cmd", PATHS, ids=IDS)
def test_every_option_and_argument_has_help(path, cmd):
    missing = [p.opts if isinstance(p, TyperOption) else p.name for p in cmd.params
               if isinstance(p, (TyperOption, TyperArgument)) and not getattr(p, "hidden", False)
               and not (p.help or "").strip()]
    assert not missing, f"reconstruct {' '.join(path)}: no help for {missing}"
    assert (cmd.help or "").strip(), f"reconstruct {' '.join(path)} has no description"


@pytest.mark.parametrize("path,cmd", PATHS, ids=IDS)
def test_dash_h_works_everywhere_and_prints_help_literally(path, cmd):
    r = runner.invoke(app, path + ["-h"])
    assert r.exit_code == 0, r.output
    assert "Usage:" in r.output
    assert "<bool>" not in r.output
    # texts that name a TOML table ([solver], [firing_table]) print it, not swallow it as markup
    for p in cmd.params:
        for token in re.findall(r"\[[a-z_]+\]", getattr(p, "help", None) or ""):
            assert token in r.output, f"{token} missing from `reconstruct {' '.join(path)} -h`"
    r2 = runner.invoke(app, path + ["--help"])
    assert r2.exit_code == 0 and r2.output == r.output


def test_bracketed_names_exist_in_some_help():
    """The literal-bracket check above is not vacuous: solve's --seed and firing-table's argument name tables."""
    tokens = {t for _, cmd in PATHS for p in cmd.params for t in re.findall(r"\[[a-z_]+\]", getattr(p, "help", "") or "")}
    assert {"[solver]", "[firing_table]"} <= tokens


def test_version():
    for flag in ("--version", "-V"):
        r = runner.invoke(app, [flag])
        assert r.exit_code == 0 and r.output.strip() == f"reconstruct {__version__}"


# ---- validate: --only and the reference files ------------------------------------------------------------------

def test_unknown_only_lists_the_groups():
    r = runner.invoke(app, ["validate", "--only", "no-such-group"])
    assert r.exit_code == 2
    assert "--only" in r.stderr and "no-such-group" in r.stderr
    for name in validate.GROUPS:
        assert name in r.stderr
    assert "Traceback" not in r.output


@pytest.mark.parametrize("value", ["", "  "])
def test_empty_only_is_refused_not_every_group(value):
    r = runner.invoke(app, ["validate", "--only", value])
    assert r.exit_code == 2, r.output
    assert "--only" in r.stderr and "leave --only out to run every group" in r.stderr
    assert "validating" not in r.stderr            # nothing was run
    with pytest.raises(validate.InputError):
        validate.run_all(only=value)


def test_missing_reference_file_names_it(tmp_path, monkeypatch):
    monkeypatch.setenv("RECONSTRUCT_REFERENCE", str(tmp_path / "nowhere"))
    r = runner.invoke(app, ["validate", "--only", "peer-gehtsoft-g7_nowind"])
    assert r.exit_code == 2, r.output
    want = str(tmp_path / "nowhere" / "reference_outputs" / "gehtsoft_g7_nowind.txt")
    assert want in r.stderr and "missing" in r.stderr
    assert "Traceback" not in r.output and "FileNotFoundError" not in r.output
    assert r.exception is None or isinstance(r.exception, SystemExit)


@pytest.mark.parametrize("content,what", [("", "an empty file"), ("ammo;0.465G7;65gr;3200ft/s\n", "no 'rifle;' line"),
                                          ((Path(reconstruct.data.__file__).parent / "reference" / "reference_outputs"
                                            / "gehtsoft_g7_nowind.txt").read_text().replace("3200.0", "x"),
                                           "not numbers")])
def test_damaged_reference_file_is_blamed_not_the_only_argument(tmp_path, monkeypatch, content, what):
    (tmp_path / "reference_outputs").mkdir()
    f = tmp_path / "reference_outputs" / "gehtsoft_g7_nowind.txt"
    f.write_text(content)
    monkeypatch.setenv("RECONSTRUCT_REFERENCE", str(tmp_path))
    r = runner.invoke(app, ["validate", "--only", "peer-gehtsoft-g7_nowind", "--json"])
    assert r.exit_code == 2, r.output
    assert str(f) in r.stderr and what in r.stderr
    assert "field '--only'" not in r.stderr
    obj = json.loads(r.stdout)
    assert obj["error"]["source"] == str(f) and obj["error"]["exit_code"] == 2


# ---- --json failures: one error object on stdout ------------------------------------------------------------------

@pytest.mark.parametrize("command", ["simulate", "solve", "diagnose", "firing-table"])
def test_json_failure_prints_one_error_object(tmp_path, command):
    missing = tmp_path / "missing.toml"
    r = runner.invoke(app, [command, str(missing), "--json"])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.stdout.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stdout
    err = json.loads(lines[0])["error"]
    assert err["source"] == str(missing) and err["field"] == "(file)" and err["exit_code"] == 2
    assert str(missing) in r.stderr and "Traceback" not in r.output


def test_validate_json_failure_prints_one_error_object(tmp_path, monkeypatch):
    monkeypatch.setenv("RECONSTRUCT_REFERENCE", str(tmp_path))
    r = runner.invoke(app, ["validate", "--only", "peer-gehtsoft-g1_nowind", "--json"])
    assert r.exit_code == 2
    obj = json.loads(r.stdout)
    assert obj["error"]["kind"] == "input" and obj["error"]["source"].endswith("gehtsoft_g1_nowind.txt")
    r = runner.invoke(app, ["validate", "--only", "nope", "--json"])
    assert r.exit_code == 2 and json.loads(r.stdout)["error"]["field"] == "--only"


def test_without_json_a_failure_prints_nothing_on_stdout(tmp_path):
    r = runner.invoke(app, ["simulate", str(tmp_path / "missing.toml")])
    assert r.exit_code == 2 and r.stdout == ""


# ---- errors are one line off a terminal -------------------------------------------------------------------------

@pytest.mark.parametrize("command", ["simulate", "firing-table", "solve", "diagnose"])
def test_errors_are_not_hard_wrapped_off_a_terminal(tmp_path, command):
    deep = tmp_path / ("a_rather_long_folder_name_" * 6) / ("another_long_folder_name_" * 6)
    missing = deep / "a_shot_file_that_does_not_exist.toml"
    env = dict(os.environ, CI="true", COLUMNS="80")
    p = subprocess.run([sys.executable, "-m", "reconstruct.cli", command, str(missing)], capture_output=True, text=True,
                       env=env, timeout=120, check=False)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert str(missing) in lines[0] and len(lines[0]) > 300
