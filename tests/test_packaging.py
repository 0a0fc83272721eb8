"""The package is complete (issue 9 item 1): data found with importlib.resources, never through the checkout; one copy
of bullets_db/ and cases/ mapped into the wheel; `reconstruct examples` copies the examples out."""

import json
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from importlib import resources
from pathlib import Path

import pytest
from typer.testing import CliRunner

from reconstruct.cli import app

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
runner = CliRunner()


def example_files_in_checkout():
    return sorted(p.relative_to(ROOT / "cases") for p in (ROOT / "cases").rglob("*")
                  if p.is_file() and p.suffix in {".toml", ".csv"})


def test_every_subpackage_is_listed_in_pyproject():
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    on_disk = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "reconstruct").rglob("__init__.py")
               if "__pycache__" not in p.parts}
    assert on_disk <= listed, f"add to [tool.setuptools] packages: {sorted(on_disk - listed)}"


def test_data_folders_are_mapped_once_not_copied():
    mapping = PYPROJECT["tool"]["setuptools"]["package-dir"]
    assert mapping["reconstruct._bullets_db"] == "bullets_db" and mapping["reconstruct._examples"] == "cases"
    assert not (ROOT / "reconstruct" / "_bullets_db").exists() and not (ROOT / "reconstruct" / "_examples").exists()
    data = PYPROJECT["tool"]["setuptools"]["package-data"]
    assert "*.tcss" in data["reconstruct.tui"] and "*.toml" in data["reconstruct._bullets_db"]


def test_resources_hold_the_database_examples_and_stylesheet():
    db = resources.files("reconstruct._bullets_db")
    assert sorted(p.name for p in db.iterdir() if p.name.endswith(".toml")) == \
        sorted(p.name for p in (ROOT / "bullets_db").glob("*.toml"))
    from reconstruct.inputs.examples import example_files
    assert example_files() == example_files_in_checkout()
    assert any(str(p).startswith("sessions/") and p.suffix == ".csv" for p in example_files())
    assert resources.files("reconstruct.tui").joinpath("app.tcss").is_file()
    from reconstruct.tui import adapters
    assert adapters.cases_dir() == Path(str(resources.files("reconstruct._examples")))
    assert not hasattr(adapters, "project_root")


def test_no_paths_into_the_checkout_in_the_package():
    bad = re.compile(r"parents\[|project_root|Path\(__file__\)[^\n]*\.parent\.parent|\.\./(bullets_db|cases)")
    hits = []
    for p in (ROOT / "reconstruct").rglob("*.py"):
        for n, line in enumerate(p.read_text().splitlines(), 1):
            if bad.search(line):
                hits.append(f"{p.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not hits, hits


# ---- reconstruct examples ------------------------------------------------------------------------------------------

def test_examples_copies_cases_sessions_and_data(tmp_path):
    target = tmp_path / "ex"
    r = runner.invoke(app, ["examples", str(target), "--json"])
    assert r.exit_code == 0, r.output
    written = json.loads(r.stdout)["written"]
    rel = sorted(Path(w).relative_to(target) for w in written)
    assert rel == example_files_in_checkout()
    for f in rel:
        assert (target / f).read_bytes() == (ROOT / "cases" / f).read_bytes()
    assert not (target / "__init__.py").exists()
    # the copied session finds its CSV and runs where it was copied to
    from reconstruct.inputs.observations import load_session
    assert load_session(target / "sessions" / "radar_308_crosswind.toml")


def test_examples_default_folder_and_human_output(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = runner.invoke(app, ["examples"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "reconstruct-examples" / "outdoor-rifle-wall-300m.toml").is_file()
    assert "wrote reconstruct-examples/sessions/boards_308_yards.csv" in r.stdout


def test_examples_refuses_to_overwrite_and_names_the_files(tmp_path):
    target = tmp_path / "ex"
    target.mkdir()
    mine = target / "long-shot-tower.toml"
    mine.write_text("# my edited case\n")
    r = runner.invoke(app, ["examples", str(target)])
    assert r.exit_code == 2
    assert str(mine) in r.stderr and "--force" in r.stderr
    assert mine.read_text() == "# my edited case\n"              # untouched
    assert sorted(p.name for p in target.iterdir()) == ["long-shot-tower.toml"]   # nothing else written
    r = runner.invoke(app, ["examples", str(target), "--force"])
    assert r.exit_code == 0
    assert mine.read_bytes() == (ROOT / "cases" / "long-shot-tower.toml").read_bytes()


def test_examples_into_a_file_is_refused(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    r = runner.invoke(app, ["examples", str(f), "--json"])
    assert r.exit_code == 2 and json.loads(r.stdout)["error"]["source"] == str(f)


# ---- the wheel itself (the full install is exercised by .ci/run and tests/smoke_installed.sh) ------------------------

@pytest.mark.slow
def test_wheel_contains_the_data(tmp_path):
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(tmp_path), str(ROOT)],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    (wheel,) = tmp_path.glob("reconstruct-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for p in (ROOT / "bullets_db").glob("*.toml"):
        assert f"reconstruct/_bullets_db/{p.name}" in names
    for rel in example_files_in_checkout():
        assert f"reconstruct/_examples/{rel.as_posix()}" in names
    assert "reconstruct/tui/app.tcss" in names and "reconstruct/data/drag_G7.csv" in names
    assert not any(n.startswith(("bullets_db/", "cases/")) for n in names)   # only inside the package
    # the script that wrote the real-data sessions is a checkout tool, not an example a user copies out
    assert not any(n.startswith("reconstruct/_examples/sessions/") and n.endswith(".py") for n in names)
    shutil.rmtree(tmp_path, ignore_errors=True)
