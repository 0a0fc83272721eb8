"""A hostile-but-fair sweep: many mutated inputs through whole commands, and the reliability table of the results.

Uses the strategies of tests/test_fuzz.py (a leaf replaced by garbage, deleted, an unknown key added; values
scaled into plausible ranges) and counts, per command: exit codes, internal errors (exit 70, i.e. a traceback
hidden behind the top-level handler), files left behind after an error, inputs modified, asked-for outputs
missing after success, and hangs (a run over the time limit).

    .venv/bin/python benchmarks/hostile_sweep.py [--simulate 400] [--solve 120] [--diagnose 30] [--firing-table 60]
"""

from __future__ import annotations

import argparse
import collections
import copy
import hashlib
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
os.environ.setdefault("CI", "true")

import test_fuzz as tf  # noqa: E402  (the strategies live with the tests)
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def one_run(command: str, doc: dict, extra: dict, outputs: list[str], stats: collections.Counter):
    tmp = Path(tempfile.mkdtemp(prefix="sweep-"))
    try:
        for name, src in extra.items():
            shutil.copy(src, tmp / name)
        infile = tmp / "input.toml"
        infile.write_text(tf._dump_toml(doc))
        inputs = [infile] + [tmp / n for n in extra]
        before = {p: _sha(p) for p in inputs}
        listing = set(os.listdir(tmp))
        args = [command, str(infile), "--json"]
        outs = {f: tmp / f"out{f.replace('-', '_')}" for f in outputs}
        for f, p in outs.items():
            args += [f, str(p)]
        if command == "solve":
            args += ["--samples", "500"]
        if command == "diagnose":
            args += ["--no-held-out", "--effects", "crosswind,drag_scale"]
        stats["runs"] += 1
        try:
            code, stdout, stderr = tf._run(args, seconds=60)
        except BaseException as exc:  # pytest.fail from the time limit
            if "did not finish" in str(exc):
                stats["hangs (over 60 s)"] += 1
                return
            raise
        stats[f"exit {code}"] += 1
        if code == 70 or "Traceback" in stderr:
            stats["internal errors / tracebacks"] += 1
            print(f"[{command}] exit {code}: {stderr.strip()[-300:]}", file=sys.stderr)
        if any(_sha(p) != h for p, h in before.items()):
            stats["inputs modified"] += 1
        now = set(os.listdir(tmp))
        if code not in (0, 3) and now != listing:
            stats["files left after an error"] += 1
        if code in (0, 3):
            if any(not p.exists() for p in outs.values()):
                stats["asked-for outputs missing"] += 1
            if now - listing - {p.name for p in outs.values()}:
                stats["temporaries left after success"] += 1
        if code == 2 and '"error"' not in stdout:
            stats["--json failure without an error object"] += 1
        if "warning" in stderr.lower():
            stats["runs with a warning"] += 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def sweep(command: str, n: int, base: dict, extra: dict, outputs: list[str]) -> collections.Counter:
    stats: collections.Counter = collections.Counter()

    @settings(max_examples=n, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    @given(data=st.data())
    def run(data):
        doc = data.draw(st.one_of(tf.mutated(base, max_mutations=2), tf.perturbed(base)))
        if command == "diagnose" and isinstance(doc.get("observations"), str):
            doc["observations"] = base["observations"]
        one_run(command, doc, extra, outputs, stats)

    run()
    return stats


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--simulate", type=int, default=400)
    ap.add_argument("--solve", type=int, default=120)
    ap.add_argument("--diagnose", type=int, default=30)
    ap.add_argument("--firing-table", type=int, default=60)
    a = ap.parse_args()
    radar = "radar_308_crosswind.toml"
    csv_name = tf.SESSIONS[radar]["observations"]
    plan = [("simulate", a.simulate, tf.SHOT, {}, ["--csv", "--rrd"]),
            ("firing-table", a.firing_table, tf.SHOT, {}, ["--csv"]),
            ("solve", a.solve, tf.CASES_DOCS["outdoor-rifle-wall-300m.toml"], {}, ["--report", "--samples-out"]),
            ("diagnose", a.diagnose, tf.SESSIONS[radar], {csv_name: tf.CASES / "sessions" / csv_name},
             ["--report", "--model-file-out"])]
    rows = {}
    for command, n, base, extra, outputs in plan:
        if n <= 0:
            continue
        t0 = time.perf_counter()
        rows[command] = sweep(command, n, copy.deepcopy(base), extra, outputs)
        print(f"{command}: {dict(rows[command])} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    keys = sorted({k for r in rows.values() for k in r}, key=lambda k: (not k.startswith("runs"), k))
    print("| | " + " | ".join(rows) + " |\n|---|" + "---|" * len(rows))
    for k in keys:
        print(f"| {k} | " + " | ".join(str(rows[c].get(k, 0)) for c in rows) + " |")


if __name__ == "__main__":
    main()
