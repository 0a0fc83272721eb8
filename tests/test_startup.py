"""Commands that feel instant (issue 14, item 1): what a command loads, numba's disk caches, pint's registry, the exit.

Wall times are measured by benchmarks/bench_startup.py, not here; these tests hold the causes: the modules a command
imports (in a fresh interpreter each), `cache=True` on every numba kernel, the notice when one is compiled, a pint
registry built from pint's disk cache that converts exactly as a plain one does, and the console script's exit.
"""

from __future__ import annotations

import ast
import importlib
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "reconstruct"
SHOT = str(ROOT / "cases" / "shot_308_175gr.toml")
HEAVY = ("numpy", "scipy", "numba", "llvmlite", "pint", "dask", "rich", "pydantic", "rerun", "textual", "matplotlib")


def _loaded_by(args: list[str]) -> tuple[int, set[str], str]:
    """(exit code, heavy top-level packages imported, stdout) of `reconstruct ARGS` run through main() in a fresh
    interpreter."""
    code = textwrap.dedent(f"""
        import contextlib, io, json, sys
        from reconstruct.cli import main
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            rc = main({args!r})
        heavy = sorted({{m.split(".")[0] for m in sys.modules}} & set({HEAVY!r}))
        print(json.dumps({{"rc": rc, "heavy": heavy, "stdout": buf.getvalue()}}))
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300,
                       env=dict(os.environ, CI="true"))
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout.strip().splitlines()[-1])
    return d["rc"], set(d["heavy"]), d["stdout"]


def test_help_loads_no_library_beyond_typer():
    rc, heavy, stdout = _loaded_by(["--help"])
    assert rc == 0 and "simulate" in stdout and "solve" in stdout
    assert heavy == set(), f"`reconstruct --help` imported {sorted(heavy)}"


@pytest.mark.parametrize("command", ["simulate", "solve", "diagnose", "firing-table", "validate", "bullets", "tui",
                                     "examples"])
def test_a_command_s_help_loads_no_library_beyond_typer(command):
    rc, heavy, stdout = _loaded_by([command, "--help"])
    assert rc == 0 and "Usage" in stdout
    # pydantic is typer's own: it coerces the main options' values (parsed before a command's --help)
    assert heavy - {"pydantic"} == set(), f"`reconstruct {command} --help` imported {sorted(heavy)}"


def test_a_bad_argument_loads_no_library():
    rc, heavy, _ = _loaded_by(["simulate", "--no-such-flag"])
    assert rc == 2
    assert heavy & {"scipy", "numba", "pint", "numpy"} == set(), sorted(heavy)


def test_simulate_json_loads_no_recording_tui_or_plotting_library():
    rc, heavy, stdout = _loaded_by(["simulate", SHOT, "--json"])
    assert rc == 0 and "summary" in json.loads(stdout)
    assert heavy & {"rerun", "textual", "matplotlib"} == set(), sorted(heavy)
    assert "dask" not in heavy, "pint loaded dask (units._import_pint hides it while pint loads)"
    assert "rich" not in heavy, "the --json output needs no Rich console"


def test_the_diagnosis_loads_no_scipy_stats():
    """chi2.sf and norm.cdf come from scipy.special (the same routines): scipy.stats is 0.3-0.5 s of import."""
    code = ("import sys, reconstruct.diagnosis.diagnose, reconstruct.diagnosis.unexplained, "
            "reconstruct.diagnosis.stability; print('scipy.stats' in sys.modules)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "False"


def test_bullets_db_flag_still_reaches_the_database(tmp_path):
    # the main callback configures the bullet library only when it is given a folder or is loaded already
    rc, _, _ = _loaded_by(["--bullets-db", str(tmp_path / "missing"), "bullets", "list", "--json"])
    assert rc == 2


# ---- numba: every kernel cached ---------------------------------------------------------------------------------

JIT_NAMES = {"njit", "jit", "vectorize", "guvectorize", "cfunc", "stencil"}


def _jit_calls(tree):
    """Every call of numba's compilers in a module's source: njit(...), _nb.njit(...), numba.jit(...), @njit(...)."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else None
            if name in JIT_NAMES and not (node.args and isinstance(node.args[0], ast.Starred)):
                yield node
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for d in node.decorator_list:   # a bare @njit (no call) takes no options: not cached
                if isinstance(d, (ast.Name, ast.Attribute)) and (getattr(d, "id", None) or d.attr) in JIT_NAMES:
                    yield d


def test_every_numba_compile_call_in_the_source_asks_for_the_disk_cache():
    missing, found = [], 0
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        if "numba" not in text:
            continue
        for call in _jit_calls(ast.parse(text)):
            found += 1
            kw = {k.arg: k.value for k in getattr(call, "keywords", [])}
            if None in kw:   # a wrapper forwarding **options: its dispatchers are checked in the test below
                continue
            if not (isinstance(kw.get("cache"), ast.Constant) and kw["cache"].value is True):
                missing.append(f"{path.relative_to(ROOT)}:{call.lineno}")
    assert found >= 20, f"only {found} numba compile calls found: the scan is broken"
    assert not missing, "numba functions without cache=True (they compile in every process): " + ", ".join(missing)


def _numba_modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        if "numba" in path.read_text(encoding="utf-8"):
            rel = path.relative_to(ROOT).with_suffix("")
            yield ".".join(p for p in rel.parts if p != "__init__")


def test_every_numba_dispatcher_in_the_package_has_its_disk_cache_enabled():
    numba = pytest.importorskip("numba")
    from numba.core.caching import FunctionCache
    from numba.core.dispatcher import Dispatcher
    seen, uncached = 0, []
    for name in _numba_modules():
        mod = importlib.import_module(name)
        for attr, obj in vars(mod).items():
            if isinstance(obj, Dispatcher):
                seen += 1
                if not isinstance(obj._cache, FunctionCache):
                    uncached.append(f"{name}.{attr}")
    assert numba and seen >= 20, f"only {seen} dispatchers found: the walk is broken"
    assert not uncached, "numba dispatchers without a disk cache: " + ", ".join(uncached)


def test_a_compile_is_announced_on_stderr_and_a_cache_load_is_not(tmp_path):
    pytest.importorskip("numba")
    (tmp_path / "kern_startup_probe.py").write_text(textwrap.dedent("""
        import numba
        @numba.njit(cache=True)
        def twice(x):
            return 2.0 * x
    """))
    code = ("from reconstruct.cli import common; common.announce_compiles(); common.announce_compiles()\n"
            "import kern_startup_probe as k; print(k.twice(2.5))")
    env = dict(os.environ, PYTHONPATH=f"{tmp_path}{os.pathsep}{ROOT}")
    first = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, env=env,
                           timeout=300)
    second = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, env=env,
                            timeout=300)
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    assert first.stdout.strip() == second.stdout.strip() == "5.0"
    lines = [ln for ln in first.stderr.splitlines() if ln.startswith("compiling")]
    assert lines == [lines[0]] and "kern_startup_probe.twice" in lines[0] and "cached" in lines[0], first.stderr
    assert "compiling" not in second.stderr, second.stderr


# ---- pint: a registry from pint's disk cache converts as a plain one -------------------------------------------------

CASES = {
    "length": ["0.308 in", "300 m", "1000 yd", "12.5 ft", "7.62 mm", "1.5 km", "3 cm"],
    "mass": ["175 gr", "10.9 g", "0.5 lb", "2 oz", "1.2 kg"],
    "velocity": ["2600 ft/s", "853 m/s", "3 mph", "10 km/h", "2800 fps", "5 kn"],
    "acceleration": ["9.81 m/s^2", "32 ft/s**2"],
    "angle": ["1 deg", "12 MOA", "3 mrad", "10 NATO_mil", "0.5 rad", "2 arcminute", "30 arcsec"],
    "angular_velocity": ["36 rad/s", "2000 rpm", "10 deg/s"],
    "time": ["1.2 s", "30 ms", "2 min"],
    "temperature": ["15 degC", "59 degF", "288.15 K", "-10 degC"],
    "pressure": ["1013.25 hPa", "29.92 inHg", "14.7 psi", "101325 Pa", "760 mmHg"],
    "density": ["1.225 kg/m^3", "0.0765 lb/ft^3"],
    "inertia": ["0.15 kg*m^2", "2 lb*in^2"],
    "force": ["17600 N", "100 lbf"],
    "bc": ["0.243 lb/in^2", "170 kg/m^2"],
}


def _convert(ureg, text, kind):
    from reconstruct import units
    number, unit = text.split(" ", 1)
    q = ureg.Quantity(float(number), ureg.Unit(unit.replace("^", "**")))
    return float(q.to("radian" if kind == "angle" else units.KINDS[kind][1]).magnitude)


def test_the_cached_registry_converts_exactly_as_a_plain_one(tmp_path):
    from reconstruct import units
    plain = units.build_registry(None)
    first = units.build_registry(tmp_path)     # parses pint's definitions and writes the cache
    assert any(tmp_path.iterdir()), "pint wrote no cache"
    cached = units.build_registry(tmp_path)    # built from the cache
    for kind, texts in CASES.items():
        for text in texts:
            want = _convert(plain, text, kind)
            assert _convert(first, text, kind) == want, text
            assert _convert(cached, text, kind) == want, text
    names = sorted(plain._units)   # and every unit pint knows, to SI base units, to the last bit
    assert len(names) > 900
    for name in names:
        for x in (1.0, 175.0, -3.7):
            try:
                want = plain.Quantity(x, name).to_base_units().magnitude
            except Exception as exc:   # the same error from both
                with pytest.raises(type(exc)):
                    cached.Quantity(x, name).to_base_units()
                continue
            got = cached.Quantity(x, name).to_base_units().magnitude
            assert got == want or (got != got and want != want), name


def test_an_unusable_cache_folder_falls_back_to_a_plain_registry(tmp_path):
    from reconstruct import units
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    ureg = units.build_registry(blocker / "pint")   # cannot be made: a file is in the way
    assert _convert(ureg, "175 gr", "mass") == _convert(units.build_registry(None), "175 gr", "mass")
    assert ureg.Quantity(1, "MOA").to("arcminute").magnitude == 1


def test_to_si_is_unchanged_through_the_program_s_registry():
    from reconstruct import units
    plain = units.build_registry(None)
    for kind, texts in CASES.items():
        for text in texts:
            assert units.to_si(text, kind, field="f") == _convert(plain, text, kind), text


def test_the_units_read_without_pint_convert_exactly_as_pint_does():
    from reconstruct import units
    plain = units.build_registry(None)
    rng = np.random.default_rng(7)
    xs = np.concatenate([rng.uniform(-1e4, 1e4, 1500), rng.uniform(0, 10, 1500), np.arange(-300.0, 3000.0, 0.75),
                         [0.0, 1.0, 273.15, 59.0, 2600.0, 0.308, 168.0]])
    for kind, table in units._PINT_EXACT.items():
        target = "radian" if kind == "angle" else units.KINDS[kind][1]
        for unit in table:
            for x in map(float, xs):
                text = f"{x!r} {unit}"
                assert units.to_si(text, kind, field="f") == float(plain.Quantity(float(x), unit).to(target).magnitude), text
    # the spelling with ^ is the same unit; a wrong kind or a bad number still goes to pint and its errors
    assert units.to_si("0.15 kg*m^2", "inertia", field="f") == 0.15
    for text, kind in (("3 m", "mass"), ("1e999 m", "length"), ("deg", "angle")):
        with pytest.raises(units.InputError):
            units.to_si(text, kind, field="f")


def test_simulate_of_the_example_shot_loads_no_pint():
    rc, heavy, stdout = _loaded_by(["simulate", SHOT, "--json"])
    assert rc == 0 and "summary" in json.loads(stdout)
    assert "pint" not in heavy, "every unit of cases/shot_308_175gr.toml and its bullet is in units._PINT_EXACT"


def test_pint_loads_on_first_unit_without_dask_and_dask_still_imports():
    code = textwrap.dedent("""
        import sys
        from reconstruct import units
        assert "pint" not in sys.modules
        assert units.bare(0.243, field="bc") == 0.243 and "pint" not in sys.modules   # no unit, no pint
        assert units.to_si("2600 ft/s", "velocity", field="mv") == 2600 * 0.30479999999999996
        assert "pint" not in sys.modules                    # a unit of _PINT_EXACT: read without pint
        v = units.to_si("1773 mph", "velocity", field="mv")
        assert "pint" in sys.modules and "dask" not in sys.modules, sorted(m for m in sys.modules if "dask" in m)
        import dask   # hidden only while pint loaded
        print(repr(v), dask.__name__)
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    if "No module named 'dask'" in p.stderr:
        pytest.skip("dask is not installed")
    assert p.returncode == 0, p.stderr
    value, name = p.stdout.split()
    assert abs(float(value) - 1773 * 0.44704) < 1e-9 and name == "dask"


# ---- the console script's exit --------------------------------------------------------------------------------------

def test_exit_without_teardown_flushes_joins_threads_and_runs_atexit(tmp_path):
    marker = tmp_path / "thread-done"
    code = textwrap.dedent(f"""
        import atexit, sys, threading, time
        from reconstruct.cli import exit_without_teardown
        atexit.register(lambda: print("atexit ran"))
        def late():
            time.sleep(0.3)
            open({str(marker)!r}, "w").write("done")
        threading.Thread(target=late).start()
        sys.stdout.write("buffered, no newline; ")
        sys.stderr.write("to stderr")
        exit_without_teardown(3)
        print("never")
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 3
    assert p.stdout == "buffered, no newline; atexit ran\n"
    assert p.stderr == "to stderr"
    assert marker.read_text() == "done"


def test_the_console_script_exits_with_main_s_code_and_complete_output(tmp_path):
    ok = subprocess.run([sys.executable, "-m", "reconstruct.cli", "simulate", SHOT, "--json"], capture_output=True,
                        text=True, cwd=tmp_path, timeout=300, env=dict(os.environ, CI="true"))
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["summary"]["tof_s"] > 0
    bad = subprocess.run([sys.executable, "-m", "reconstruct.cli", "simulate", "no-such.toml", "--json"],
                         capture_output=True, text=True, cwd=tmp_path, timeout=300, env=dict(os.environ, CI="true"))
    assert bad.returncode == 2
    assert json.loads(bad.stdout)["error"]["field"] == "(file)"
    assert "no-such.toml" in bad.stderr
