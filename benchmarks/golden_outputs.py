"""Golden outputs: proof that a restructuring moved nothing but the code (issue 10, item 7).

    python benchmarks/golden_outputs.py record benchmarks/golden [--skip-validate] [--exe PATH]
    python benchmarks/golden_outputs.py compare benchmarks/golden [--rtol R] [--atol A] [--only GLOB] [--skip-validate]

`record` runs every example of the project with fixed seeds, each as a subprocess of the `reconstruct` on PATH (or
`--exe`), from the repository root with relative paths, and stores each `--json` stdout as DIR/<name>.json (gzip-
compressed, DIR/<name>.json.gz, when larger than 2 MB) plus DIR/manifest.json (command lines, exit codes, git commit,
date). `compare` re-runs the commands stored in the manifest and compares each JSON with the stored one recursively:
every difference is printed as a JSON path with its old and new value; exit 1 if there is any, 0 if none, 2 on bad use.

What is compared: every member, exactly (numbers to the last digit by default; `--rtol`/`--atol` loosen that as
|new - old| <= atol + rtol*|old|, for a stated tolerance where a summation order changes), the type of each value
(an int that became a float changes the printed JSON, so it is reported), list lengths, keys present on one side only,
and the exit code. NaN equals NaN. Key order is not compared (JSON objects are unordered).

What is not compared (volatile, in one place: VOLATILE and normalise() below):
  * provenance.time_utc, provenance.command, provenance.python (anywhere in the document, validate's groups too);
  * elapsed/wall-clock times: any member named elapsed_s, elapsed, wall_s, wall_time_s, runtime_s, duration_s
    (none of today's outputs has one; listed so a later one does not break the proof);
  * absolute paths: in every string and every key, an absolute path is reduced to its file name (the checkout's
    location, or the bullet database's folder if it moves, is not an output);
  * provenance.inputs_sha256: keyed by file name only, so a file whose path differs only by directory is matched to
    its old self; its hash is still compared (a changed input file is a real difference: the numbers then prove
    nothing). A deliberate input change (e.g. a session migrated to a new schema) is passed over with
    `--ignore '*.inputs_sha256'`, said so in the comparison's output.
Extra patterns (fnmatch on the printed path, e.g. '$.provenance.version') are given with --ignore.

Determinism: the baseline in benchmarks/golden was recorded and compared once more immediately (same machine, same
build) with rtol = atol = 0 and no difference (see benchmarks/README.md). The compiled point-mass kernel is a numba
`parallel=True, fastmath=True` loop over independent trajectories (no reduction across threads), so its results do not
depend on the thread schedule; fastmath may still differ between CPUs or numba versions, so compare on the machine that
recorded the baseline, or record a new baseline there from the commit before the change.

The rocket firing table reads benchmarks/golden/inputs/rocket_122mm.toml (the 122 mm rocket of
tests/test_firing_table.py). `diagnose` runs with the leave-one-shot-out gain (each session < 60 s here).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import fnmatch
import gzip
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GZIP_ABOVE_BYTES = 2_000_000
MANIFEST = "manifest.json"
ROCKET_FT = "benchmarks/golden/inputs/rocket_122mm.toml"

# Members that differ from run to run or from checkout to checkout, by JSON path (fnmatch; '*' also spans dots).
VOLATILE = (
    "*.provenance.time_utc",
    "*.provenance.command",
    "*.provenance.python",
    "*.elapsed_s", "*.elapsed", "*.wall_s", "*.wall_time_s", "*.runtime_s", "*.duration_s",
)
# An absolute POSIX path inside a string or key: reduced to its last component (see normalise).
_ABS_PATH = re.compile(r"(?<![\w.~])/(?:[^\s'\"/(),:;]+/)+(?=[^\s'\"/(),:;]+)")

_308 = "cases/shot_308_175gr.toml"
_M852 = ["--bullet", "mccoy-308-168-m852-6dof", "--mv", "2600 ft/s", "--qe", "1 deg", "--azimuth", "90 deg",
         "--crosswind", "2 m/s", "--max-range", "1000 m", "--step", "100 m"]
_CASES = ("indoor-pistol-two-perforations", "long-shot-tower", "outdoor-rifle-wall-300m", "roof-shooter-into-ground")
_SESSIONS = ("boards_308_yards", "radar_308_crosswind", "seed000_table4", "tracking_50bmg_coriolis")


@dataclass(frozen=True)
class Example:
    name: str
    args: tuple[str, ...]          # after the executable


def examples() -> list[Example]:
    """Every example, fixed seeds. The .308 shot has no aerodynamic table, so its mpm/6dof runs are the documented
    refusal (exit 2, one {"error": ...} object); the same models run on McCoy's M852 with an [aero] set."""
    ex = [Example("simulate-308", ("simulate", _308, "--json"))]
    for m in ("mpm", "6dof", "flat-fire", "point-mass-2d"):
        ex.append(Example(f"simulate-308-{m}", ("simulate", _308, "--model", m, "--json")))
    for m in ("mpm", "6dof"):
        ex.append(Example(f"simulate-m852-{m}", ("simulate", *_M852, "--model", m, "--json")))
    ex.append(Example("simulate-rocket-122mm-6dof", ("simulate", "--bullet", "rocket-122mm-cargo", "--mv", "26.7 m/s",
                                                     "--qe", "30 deg", "--model", "rocket-6dof", "--json")))
    ex.append(Example("firing-table-308", ("firing-table", _308, "--json")))
    ex.append(Example("firing-table-rocket-122mm", ("firing-table", ROCKET_FT, "--json")))
    for c in _CASES:
        ex.append(Example(f"solve-{c}", ("solve", f"cases/{c}.toml", "--json", "--seed", "1", "--samples", "5000")))
    for s in _SESSIONS:
        ex.append(Example(f"diagnose-{s}", ("diagnose", f"cases/sessions/{s}.toml", "--json")))
    ex.append(Example("validate", ("validate", "--json")))
    return ex


# ---------------------------------------------------------------------------------------------------- comparison

def normalise(obj):
    """The document with absolute paths reduced to file names (keys and strings) and inputs_sha256 keyed by file
    name; everything else untouched."""
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            key = _ABS_PATH.sub("", k) if isinstance(k, str) else k
            if key == "inputs_sha256" and isinstance(v, dict):
                out[key] = {Path(p).name: h for p, h in v.items()}
            else:
                out[key] = normalise(v)
        return out
    if isinstance(obj, list):
        return [normalise(v) for v in obj]
    if isinstance(obj, str):
        return _ABS_PATH.sub("", obj)
    return obj


def _kind(x) -> str:
    if x is None:
        return "null"
    if isinstance(x, bool):
        return "bool"
    if isinstance(x, int):
        return "int"
    if isinstance(x, float):
        return "float"
    if isinstance(x, str):
        return "string"
    if isinstance(x, list):
        return "array"
    if isinstance(x, dict):
        return "object"
    return type(x).__name__


def _child(path: str, key) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", key):
        return f"{path}.{key}"
    return f"{path}[{json.dumps(key)}]"


def _numbers_equal(a: float, b: float, rtol: float, atol: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if a == b:                               # also equal infinities
        return True
    if math.isinf(a) or math.isinf(b):
        return False
    return abs(b - a) <= atol + rtol * abs(a)


def diff(old, new, rtol: float = 0.0, atol: float = 0.0, ignore: tuple[str, ...] = VOLATILE,
         path: str = "$") -> list[tuple[str, object, object]]:
    """Every difference between two JSON documents as (path, old, new); '<absent>' marks a missing member.
    Paths matching an `ignore` pattern are skipped. Documents are compared as given (call normalise first)."""
    if any(fnmatch.fnmatchcase(path, p) for p in ignore):
        return []
    ko, kn = _kind(old), _kind(new)
    if ko != kn:
        return [(path, old, new)]
    if ko == "object":
        out = []
        for k in list(old) + [k for k in new if k not in old]:
            sub = _child(path, k)
            if k not in new:
                if not any(fnmatch.fnmatchcase(sub, p) for p in ignore):
                    out.append((sub, old[k], "<absent>"))
            elif k not in old:
                if not any(fnmatch.fnmatchcase(sub, p) for p in ignore):
                    out.append((sub, "<absent>", new[k]))
            else:
                out += diff(old[k], new[k], rtol, atol, ignore, sub)
        return out
    if ko == "array":
        out = []
        for i, (a, b) in enumerate(zip(old, new, strict=False)):
            out += diff(a, b, rtol, atol, ignore, _child(path, i))
        if len(old) != len(new):
            out.append((f"{path}.length", len(old), len(new)))
        return out
    if ko in ("int", "float"):
        return [] if _numbers_equal(float(old), float(new), rtol, atol) else [(path, old, new)]
    return [] if old == new else [(path, old, new)]


# ---------------------------------------------------------------------------------------------------- running

def _run(exe: list[str], args: list[str]) -> tuple[int, object, float, str]:
    env = dict(os.environ, CI="true")        # rerun stays quiet
    t0 = time.perf_counter()
    p = subprocess.run(exe + args, cwd=ROOT, env=env, capture_output=True, text=True)
    elapsed = time.perf_counter() - t0
    try:
        doc = json.loads(p.stdout)
    except json.JSONDecodeError:
        raise SystemExit(f"error: `{' '.join(exe + args)}` printed no JSON on stdout (exit {p.returncode}); "
                         f"stderr ends: {p.stderr[-600:]}") from None
    return p.returncode, doc, elapsed, p.stderr


def _exe(arg: str | None) -> list[str]:
    exe = arg or shutil.which("reconstruct")
    if not exe:
        raise SystemExit("error: no `reconstruct` on PATH; give --exe PATH")
    return [str(Path(exe).resolve()) if Path(exe).exists() else exe]


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _libraries(exe: list[str]) -> dict:
    """numpy/scipy/numba versions of the interpreter behind `exe` (its shebang): fastmath results may change with
    them, so a difference after an upgrade is told apart from one after a code change."""
    try:
        first = Path(exe[0]).read_text(errors="replace").splitlines()[0]
        python = first[2:].strip().split()[0] if first.startswith("#!") else sys.executable
        code = "import json, sys, numpy, scipy, numba; print(json.dumps({'python': sys.version.split()[0], " \
               "'numpy': numpy.__version__, 'scipy': scipy.__version__, 'numba': numba.__version__}))"
        return json.loads(subprocess.run([python, "-c", code], capture_output=True, text=True, check=True).stdout)
    except (OSError, IndexError, ValueError, subprocess.CalledProcessError):
        return {"unknown": "could not ask the interpreter of " + exe[0]}


def _write_doc(directory: Path, name: str, doc) -> str:
    text = json.dumps(doc, indent=1, allow_nan=True) + "\n"
    for stale in (directory / f"{name}.json", directory / f"{name}.json.gz"):
        stale.unlink(missing_ok=True)
    if len(text.encode()) > GZIP_ABOVE_BYTES:
        target = directory / f"{name}.json.gz"
        with open(target, "wb") as fh, gzip.GzipFile(filename="", mode="wb", fileobj=fh, mtime=0) as gz:
            gz.write(text.encode())          # mtime 0: the same output gives the same bytes
    else:
        target = directory / f"{name}.json"
        target.write_text(text)
    return target.name


def read_doc(directory: Path, file: str):
    path = directory / file
    if path.suffix == ".gz":
        with gzip.open(path, "rt") as fh:
            return json.load(fh)
    return json.loads(path.read_text())


def _selected(names: list[str], only: list[str] | None, skip_validate: bool) -> list[str]:
    out = [n for n in names if not only or any(fnmatch.fnmatchcase(n, p) for p in only)]
    return [n for n in out if not (skip_validate and n == "validate")]


def record(directory: Path, exe: list[str], only: list[str] | None, skip_validate: bool) -> int:
    directory.mkdir(parents=True, exist_ok=True)
    old = {}
    if (directory / MANIFEST).exists():      # re-recording a subset keeps the other entries
        old = {e["name"]: e for e in json.loads((directory / MANIFEST).read_text())["examples"]}
    chosen = {e.name: e for e in examples() if e.name in _selected([x.name for x in examples()], only, skip_validate)}
    entries = dict(old)
    for name, ex in chosen.items():
        print(f"recording {name} …", file=sys.stderr, flush=True)
        code, doc, elapsed, _ = _run(exe, list(ex.args))
        entries[name] = {"name": name, "argv": ["reconstruct", *ex.args], "exit_code": code,
                         "file": _write_doc(directory, name, doc), "elapsed_s": round(elapsed, 2)}
        print(f"  exit {code}, {elapsed:.1f} s -> {entries[name]['file']}", file=sys.stderr, flush=True)
    order = [e.name for e in examples()]
    manifest = {
        "purpose": "golden outputs of issue 10 item 7: `python benchmarks/golden_outputs.py compare DIR`",
        "git_commit": _git("rev-parse", "HEAD"),
        # `diff --name-only`: plain paths (the porcelain status lines lost their first character to the strip)
        "git_dirty_files": _git("diff", "--name-only", "HEAD").splitlines()
        if _git("rev-parse", "HEAD") != "unknown" else "unknown",
        "date_utc": _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat(),
        "cwd": "repository root",
        "env": {"CI": "true"},
        "libraries": _libraries(exe),
        "volatile": list(VOLATILE),
        "examples": sorted(entries.values(), key=lambda e: order.index(e["name"]) if e["name"] in order else 99),
    }
    (directory / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
    return 0


def _show(v) -> str:
    s = v if isinstance(v, str) and v == "<absent>" else json.dumps(v)
    return s if len(s) <= 200 else s[:197] + "..."


def compare(directory: Path, exe: list[str], only: list[str] | None, skip_validate: bool, rtol: float, atol: float,
            extra_ignore: list[str], save_new: Path | None) -> int:
    manifest_path = directory / MANIFEST
    if not manifest_path.exists():
        print(f"error: {manifest_path}: no manifest (run `record {directory}` first)", file=sys.stderr)
        return 2
    entries = json.loads(manifest_path.read_text())["examples"]
    names = _selected([e["name"] for e in entries], only, skip_validate)
    if not names:
        print(f"error: --only {only}: matches none of {[e['name'] for e in entries]}", file=sys.stderr)
        return 2
    ignore = VOLATILE + tuple(extra_ignore)
    if extra_ignore:
        print(f"also ignored (--ignore): {', '.join(extra_ignore)}")
    if save_new:
        save_new.mkdir(parents=True, exist_ok=True)
    total = 0
    for e in (e for e in entries if e["name"] in names):
        code, new, elapsed, _ = _run(exe, e["argv"][1:])
        if save_new:
            _write_doc(save_new, e["name"], new)
        found = diff(normalise(read_doc(directory, e["file"])), normalise(new), rtol, atol, ignore)
        if code != e["exit_code"]:
            found.insert(0, ("<exit code>", e["exit_code"], code))
        total += len(found)
        print(f"{e['name']}: {'no differences' if not found else f'{len(found)} differences'} ({elapsed:.1f} s)",
              flush=True)
        for path, a, b in found:
            print(f"  {path}: {_show(a)} -> {_show(b)}")
    tol = "exact" if rtol == 0 and atol == 0 else f"rtol {rtol:g}, atol {atol:g}"
    print(f"{len(names)} outputs compared ({tol}): {total} differences")
    return 1 if total else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("record", "compare"):
        p = sub.add_parser(name)
        p.add_argument("dir", type=Path)
        p.add_argument("--exe", help="the reconstruct executable (default: the one on PATH)")
        p.add_argument("--only", action="append", metavar="GLOB", help="only the examples matching (repeatable)")
        p.add_argument("--skip-validate", action="store_true", help="leave out `validate --json` (minutes)")
        if name == "compare":
            p.add_argument("--rtol", type=float, default=0.0, help="relative tolerance on numbers (default 0)")
            p.add_argument("--atol", type=float, default=0.0, help="absolute tolerance on numbers (default 0)")
            p.add_argument("--ignore", action="append", default=[], metavar="GLOB",
                           help="also ignore the JSON paths matching (repeatable), e.g. '*.inputs_sha256'")
            p.add_argument("--save-new", type=Path, metavar="DIR", help="write the new outputs there too")
    a = ap.parse_args(argv)
    exe = _exe(a.exe)
    if a.cmd == "record":
        return record(a.dir, exe, a.only, a.skip_validate)
    if a.rtol < 0 or a.atol < 0:
        ap.error("--rtol and --atol must be >= 0")
    return compare(a.dir, exe, a.only, a.skip_validate, a.rtol, a.atol, a.ignore, a.save_new)


if __name__ == "__main__":
    sys.exit(main())
