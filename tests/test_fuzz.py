"""Property-based fuzzing of every input edge (issues 15 and 16).

Strategies mutate the shipped example files (SHOT.toml, CASE.toml, SESSION.toml and observation CSVs): a leaf
replaced by garbage (wrong types, NaN/inf, huge and tiny numbers, random units, lists, tables), a key deleted, an
unknown key added; and whole files of random text. Properties:

- parsers: a loader either returns or raises InputError — never another exception;
- whole runs (bounded): the exit code is in the documented set {0, 2, 3}, never 70 (a bug) or a traceback; on an
  error no output file (and no temporary) is left; input files are unchanged (SHA-256);
- out-of-range physics (a table of absurd values written here, independently of reconstruct.limits): exit 2, or at
  least a warning — never a quiet, confident answer.

A few hundred examples per strategy in the normal run; ten times more with --run-slow.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import io
import os
import shutil
import signal
import sys
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from reconstruct import cli
from reconstruct.errors import InputError
from reconstruct.inputs.observations import read_observations_csv, session_from_dict
from reconstruct.inputs.scene import case_from_dict
from reconstruct.inputs.shot import shot_from_dict

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"
# Example counts are fixed when the module is imported, before fixtures exist: read the flag from the command line.
SLOW = "--run-slow" in sys.argv or os.environ.get("RECONSTRUCT_FUZZ_SLOW") == "1"


def _n(normal: int) -> int:
    return normal * 10 if SLOW else normal


COMMON = dict(deadline=None, database=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                     HealthCheck.filter_too_much, HealthCheck.data_too_large])


def _load(name: str) -> dict:
    with open(CASES / name, "rb") as fh:
        return tomllib.load(fh)


SHOT = _load("shot_308_175gr.toml")
CASES_DOCS = {n: _load(n) for n in ("outdoor-rifle-wall-300m.toml", "indoor-pistol-two-perforations.toml",
                                    "roof-shooter-into-ground.toml", "long-shot-tower.toml")}
SESSIONS = {n: _load(f"sessions/{n}") for n in ("boards_308_yards.toml", "radar_308_crosswind.toml")}

UNITS = ["m", "ft", "in", "gr", "kg", "m/s", "ft/s", "deg", "rad", "mrad", "MOA", "s", "ms", "hPa", "degC", "K",
         "m/s^2", "lb", "furlong", "parsec", "", "%", "kg/m^3", "banana"]

garbage = st.one_of(
    st.none().map(lambda _: ""),
    st.text(max_size=20),
    st.integers(min_value=-10**30, max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.builds(lambda x, u: f"{x} {u}".strip(), st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(UNITS)),
    st.builds(lambda e, u: f"1e{e} {u}", st.integers(-320, 320), st.sampled_from(UNITS)),
    st.lists(st.one_of(st.integers(-5, 5), st.text(max_size=5), st.floats()), max_size=4),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
    st.lists(st.dictionaries(st.sampled_from(["bc", "min_velocity", "from", "speed", "x"]),
                             st.one_of(st.floats(), st.text(max_size=6)), max_size=3), max_size=3),
)


def _leaves(doc, prefix=()):
    """(path, value) of every leaf and every table/list of a TOML document."""
    out = []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.append((prefix + (k,), v))
            out.extend(_leaves(v, prefix + (k,)))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out.append((prefix + (i,), v))
            out.extend(_leaves(v, prefix + (i,)))
    return out


def _set(doc, path, value, delete=False):
    cur = doc
    for p in path[:-1]:
        cur = cur[p]
    if delete:
        del cur[path[-1]]
    else:
        cur[path[-1]] = value


@st.composite
def mutated(draw, base: dict, max_mutations: int = 3):
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, max_mutations))):
        leaves = _leaves(doc)
        if not leaves:
            break
        path, _ = draw(st.sampled_from(leaves))
        kind = draw(st.sampled_from(["replace", "replace", "replace", "delete", "unknown"]))
        try:
            if kind == "replace":
                _set(doc, path, draw(garbage))
            elif kind == "delete":
                _set(doc, path, None, delete=True)
            else:
                parent = doc
                for p in path[:-1]:
                    parent = parent[p]
                if isinstance(parent, dict):
                    parent[draw(st.sampled_from(["colour", "muzle_velocity", "x", "Launch"]))] = draw(garbage)
        except (KeyError, IndexError, TypeError):
            pass
    return doc


@st.composite
def perturbed(draw, base: dict):
    """A valid-looking document: "<number> <unit>" leaves scaled by a factor between 0.8 and 1.25 (azimuths, beyond
    90 deg, moved by up to half a degree instead)."""
    doc = copy.deepcopy(base)
    for path, value in _leaves(doc):
        if isinstance(value, str):
            head, _, unit = value.partition(" ")
            try:
                number = float(head)
            except ValueError:
                continue
            if not unit or number == 0 or not draw(st.booleans()):
                continue
            if unit == "deg" and abs(number) > 90:   # an azimuth is moved, not scaled: 357.5 deg x 1.25 is no azimuth
                _set(doc, path, f"{number + draw(st.floats(-0.5, 0.5)):.6g} {unit}")
            else:
                _set(doc, path, f"{number * draw(st.floats(0.8, 1.25)):.6g} {unit}")
    return doc


def _dump_toml(doc: dict) -> str:
    """The fuzzed document as TOML, written by the TUI's own writer (which must cope with any parsed document)."""
    from reconstruct.tui.adapters import dumps_toml
    return dumps_toml(doc)


def _only_input_errors(fn, *args, **kw):
    try:
        fn(*args, **kw)
    except InputError:
        pass


# ---------------------------------------------------------------- parsers ---------------------------------------

@settings(max_examples=_n(300), **COMMON)
@given(doc=mutated(SHOT))
def test_shot_parser_raises_only_input_errors(doc):
    _only_input_errors(shot_from_dict, doc, "fuzz.toml", CASES)


@settings(max_examples=_n(300), **COMMON)
@given(data=st.data())
def test_case_parser_raises_only_input_errors(data):
    name = data.draw(st.sampled_from(sorted(CASES_DOCS)))
    doc = data.draw(mutated(CASES_DOCS[name]))
    _only_input_errors(case_from_dict, doc, "fuzz.toml", CASES)


@settings(max_examples=_n(200), **COMMON)
@given(data=st.data())
def test_session_parser_raises_only_input_errors(data):
    name = data.draw(st.sampled_from(sorted(SESSIONS)))
    doc = data.draw(mutated(SESSIONS[name]))
    _only_input_errors(session_from_dict, doc, str(CASES / "sessions" / "fuzz.toml"), CASES / "sessions")


CSV_CELLS = st.one_of(st.sampled_from(["", "nan", "inf", "-inf", "1e300", "-0", "x", "t", "1,5", "0x10", " 3 "]),
                      st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=6))


@settings(max_examples=_n(200), **COMMON)
@given(data=st.data())
def test_observation_csv_reader_raises_only_input_errors(data, tmp_path_factory):
    src = (CASES / "sessions" / "boards_308_yards.csv").read_text().splitlines()
    rows = [line.split(",") for line in src if line and not line.startswith("#")]
    for _ in range(data.draw(st.integers(1, 4))):
        r = data.draw(st.integers(0, len(rows) - 1))
        c = data.draw(st.integers(0, len(rows[r]) - 1))
        action = data.draw(st.sampled_from(["cell", "cell", "drop_cell", "dup_row", "extra_col"]))
        if action == "cell":
            rows[r][c] = data.draw(CSV_CELLS)
        elif action == "drop_cell":
            del rows[r][c]
        elif action == "dup_row":
            rows.insert(r, list(rows[r]))
        else:
            rows[r].append(data.draw(CSV_CELLS))
    path = tmp_path_factory.mktemp("csv") / "obs.csv"
    path.write_text("\n".join(",".join(map(str, r)) for r in rows) + "\n")
    _only_input_errors(read_observations_csv, path, ["1", "2", "3", "4", "5"])


@settings(max_examples=_n(150), **COMMON)
@given(text=st.one_of(st.text(max_size=200), st.binary(max_size=200).map(lambda b: b.decode("latin-1"))))
def test_garbage_files_are_input_errors(text, tmp_path_factory):
    from reconstruct.inputs.scene import load_case
    from reconstruct.inputs.shot import load_shot
    path = tmp_path_factory.mktemp("garbage") / "x.toml"
    path.write_text(text, encoding="utf-8", errors="surrogateescape")
    _only_input_errors(load_shot, path)
    _only_input_errors(load_case, path)


# ------------------------------------------------------------- whole runs ---------------------------------------

def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


class _Timeout(Exception):
    pass


def _run(args: list[str], seconds: int = 60) -> tuple[int, str, str]:
    """cli.main in-process with captured stdout/stderr and a time limit (a hang is a failure)."""
    def on_alarm(signum, frame):
        raise _Timeout()
    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(seconds)
    o, e = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(o), contextlib.redirect_stderr(e):
            code = cli.main(args)
    except _Timeout:
        pytest.fail(f"`reconstruct {' '.join(args)}` did not finish within {seconds} s")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return code, o.getvalue(), e.getvalue()


def _whole_run(tmp: Path, command: str, doc: dict, extra_inputs: dict[str, Path], outputs: list[str]):
    for name, src in extra_inputs.items():
        shutil.copy(src, tmp / name)
    infile = tmp / "input.toml"
    infile.write_text(_dump_toml(doc))
    inputs = [infile] + [tmp / n for n in extra_inputs]
    before = {p: _sha(p) for p in inputs}
    listing = set(os.listdir(tmp))
    args = [command, str(infile), "--json"]
    outs = {}
    for flag in outputs:
        p = tmp / f"out{flag.replace('-', '_')}"
        outs[flag] = p
        args += [flag, str(p)]
    if command == "solve":
        args += ["--samples", "500"]
    if command == "diagnose":
        args += ["--no-held-out", "--effects", "crosswind,drag_scale"]
    code, stdout, stderr = _run(args)
    assert "Traceback" not in stderr and "Traceback" not in stdout
    assert code in (0, 2, 3), f"exit {code}: {stderr[-800:]}"
    for p, h in before.items():
        assert _sha(p) == h, f"input {p.name} was modified"
    if code == 2:
        assert set(os.listdir(tmp)) == listing, f"files left after an error: {set(os.listdir(tmp)) - listing}"
        assert '"error"' in stdout, "with --json a failure prints an error object on stdout"
    if code in (0, 3):
        for flag, p in outs.items():
            assert p.exists() and p.stat().st_size > 0, f"{flag} was asked for but not written (exit {code})"
        # `solve --report F` also writes its figures into F_figures/ beside it (issue 11, item 6)
        figs = {f"{p.stem}_figures" for f, p in outs.items() if command == "solve" and f == "--report"}
        assert all((tmp / f / "plan.svg").is_file() for f in figs), "solve --report wrote no figures"
        extra = set(os.listdir(tmp)) - listing - {p.name for p in outs.values()} - figs
        assert not extra, f"temporary files left: {extra}"
    return code, stdout, stderr


@settings(max_examples=_n(10), **COMMON)
@given(doc=perturbed(SHOT))
def test_simulate_plausible_runs_write_every_output(doc, tmp_path_factory):
    code, _, stderr = _whole_run(tmp_path_factory.mktemp("simok"), "simulate", doc, {}, ["--csv", "--rrd"])
    assert code == 0, stderr[-500:]


@settings(max_examples=_n(6), **COMMON)
@given(doc=perturbed(CASES_DOCS["outdoor-rifle-wall-300m.toml"]))
def test_solve_plausible_runs_write_every_output(doc, tmp_path_factory):
    code, _, stderr = _whole_run(tmp_path_factory.mktemp("solveok"), "solve", doc, {}, ["--report", "--samples-out"])
    assert code in (0, 3), stderr[-500:]


@settings(max_examples=_n(25), **COMMON)
@given(doc=mutated(SHOT, max_mutations=2))
def test_simulate_whole_runs(doc, tmp_path_factory):
    _whole_run(tmp_path_factory.mktemp("sim"), "simulate", doc, {}, ["--csv"])


@settings(max_examples=_n(12), **COMMON)
@given(doc=mutated(CASES_DOCS["outdoor-rifle-wall-300m.toml"], max_mutations=2))
def test_solve_whole_runs(doc, tmp_path_factory):
    _whole_run(tmp_path_factory.mktemp("solve"), "solve", doc, {}, ["--report", "--samples-out"])


@settings(max_examples=_n(8), **COMMON)
@given(doc=mutated(SESSIONS["radar_308_crosswind.toml"], max_mutations=1))
def test_diagnose_whole_runs(doc, tmp_path_factory):
    csv_name = SESSIONS["radar_308_crosswind.toml"]["observations"]
    if isinstance(doc.get("observations"), str):
        doc["observations"] = csv_name
    _whole_run(tmp_path_factory.mktemp("diag"), "diagnose", doc, {csv_name: CASES / "sessions" / csv_name},
               ["--report"])


# ------------------------------------------- no confident answer from nonsense ----------------------------------

# Values no real shot has, chosen here without looking at reconstruct.limits (an independent statement of physics).
ABSURD_SHOT = [
    (("launch", "muzzle_velocity"), ["1e9 m/s", "1e300 m/s", "0.001 m/s", "nan m/s"]),
    (("projectile", "mass"), ["1e6 kg", "1e-30 kg"]),
    (("projectile", "diameter"), ["1e6 m", "1e-9 m"]),
    (("projectile", "bc"), [1e6, 1e-12]),
    (("launch", "muzzle_height"), ["1e9 m"]),
    (("launch", "quadrant_elevation"), ["400 deg", "-95 deg"]),
    (("wind", "cross"), ["1e6 m/s"]),
    (("model", "step"), ["1e-9 m", "1e-12 s"]),
    (("model", "max_range"), ["1e12 m"]),
]


@pytest.mark.parametrize("path,value", [(p, v) for p, vs in ABSURD_SHOT for v in vs],
                         ids=lambda x: "/".join(map(str, x)) if isinstance(x, tuple) else str(x))
def test_absurd_shot_values_get_no_confident_answer(path, value, tmp_path):
    doc = copy.deepcopy(SHOT)
    doc.setdefault(path[0], {})[path[1]] = value
    code, stdout, stderr = _whole_run(tmp_path, "simulate", doc, {}, [])
    assert code == 2 or "warning" in stderr.lower(), (
        f"{'.'.join(path)} = {value!r} was accepted without a word (exit {code})")


ABSURD_ATMOS = [
    {"model": "station", "altitude": "0 m", "pressure": "1e9 hPa", "temperature": "15 degC", "humidity": 50},
    {"model": "station", "altitude": "0 m", "pressure": "1013 hPa", "temperature": "5000 degC", "humidity": 50},
    {"model": "station", "altitude": "0 m", "pressure": "1013 hPa", "temperature": "15 degC", "humidity": 500},
]


@pytest.mark.parametrize("atmos", ABSURD_ATMOS, ids=["pressure", "temperature", "humidity"])
def test_absurd_atmosphere_is_refused_or_warned(atmos, tmp_path):
    doc = copy.deepcopy(SHOT)
    doc["atmosphere"] = atmos
    code, _, stderr = _whole_run(tmp_path, "simulate", doc, {}, [])
    assert code == 2 or "warning" in stderr.lower()


@settings(max_examples=_n(40), **COMMON)
@given(exponent=st.integers(5, 300), field=st.sampled_from(["muzzle_velocity", "muzzle_height"]))
def test_huge_launch_values_never_run_quietly(exponent, field, tmp_path_factory):
    unit = "m/s" if field == "muzzle_velocity" else "m"
    doc = copy.deepcopy(SHOT)
    doc["launch"][field] = f"1e{exponent} {unit}"
    code, _, stderr = _whole_run(tmp_path_factory.mktemp("huge"), "simulate", doc, {}, [])
    assert code == 2 or "warning" in stderr.lower()
