"""Commands as a user waits for them: whole processes, side by side with the peer (issue 14, item 1).

Measures, as separate processes started from a shell would be:
  * `reconstruct --help`                                        (target < 0.15 s)
  * `reconstruct simulate cases/shot_308_175gr.toml --json`     (target < 0.35 s, after the first run)
  * the peer's equivalent: a Python script that imports py-ballisticcalc (cython+rk4), flies one shot of the .308
    175 gr G7 to 1000 m (1 deg, 2 m/s crosswind) and prints its points as JSON.
Each command runs once unmeasured first (numba's and pint's disk caches are built there, so the figures are the
"after the first run" ones), then N times, the commands interleaved so that a change in the machine's load affects
them alike. Printed: median and min of the wall time and median CPU time (user + sys) per command, the ratio to the
peer, and the load average before and after (the machine has 2 cores shared with other work: read the CPU column
when the load is high).

Run:  .venv/bin/python benchmarks/bench_startup.py [--runs 7] [--exe .venv/bin/reconstruct] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHOT = "cases/shot_308_175gr.toml"

PEER_SCRIPT = """
import json, logging, warnings
warnings.simplefilter("ignore")
logging.getLogger("py_balcalc").setLevel(logging.WARNING)
from py_ballisticcalc import (Ammo, Angular, Atmo, Calculator, Distance, DragModel, Shot, TableG7, Velocity, Weapon,
                              Weight, Wind)
dm = DragModel(0.243, TableG7, Weight.Grain(175), Distance.Inch(0.308), Distance.Inch(1.24))
shot = Shot(ammo=Ammo(dm, Velocity.FPS(2600)), atmo=Atmo.icao(), weapon=Weapon(sight_height=Distance.Meter(0)),
            relative_angle=Angular.Degree(1.0), winds=[Wind(Velocity.MPS(2.0), Angular.Degree(90))])
res = Calculator(engine="cython+rk4").fire(shot, Distance.Meter(1000), Distance.Meter(100))
print(json.dumps({"points": [{"t_s": p.time, "x_m": p.distance >> Distance.Meter, "y_m": p.height >> Distance.Meter,
                              "z_m": p.windage >> Distance.Meter, "v_mps": p.velocity >> Velocity.MPS,
                              "mach": p.mach} for p in res.records]}))
"""

TARGETS = {"help": 0.15, "simulate": 0.35}


def load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "?"


def run_once(cmd: list[str], env: dict) -> tuple[float, float, str]:
    """(wall s, CPU s of the child, stdout) of one run; the command must exit 0."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    p = subprocess.run(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} exited {p.returncode}: {p.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, p.stdout


def commands(exe: str, with_peer: bool) -> dict[str, list[str]]:
    cmds = {"help": [exe, "--help"], "simulate": [exe, "simulate", SHOT, "--json"]}
    if with_peer:
        cmds["peer"] = [sys.executable, "-c", PEER_SCRIPT]
    return cmds


def peer_available() -> bool:
    r = subprocess.run([sys.executable, "-c", "import py_ballisticcalc"], capture_output=True)
    return r.returncode == 0


def measure(runs: int, exe: str) -> dict:
    env = dict(os.environ, CI="true")   # rerun quiet, as in CI
    with_peer = peer_available()
    cmds = commands(exe, with_peer)
    for name, cmd in cmds.items():   # the first run builds the caches: not measured
        _, _, stdout = run_once(cmd, env)
        if name != "help":
            json.loads(stdout)   # both print one JSON object
    load_before = load()
    times: dict[str, list[tuple[float, float]]] = {n: [] for n in cmds}
    for _ in range(runs):
        for name, cmd in cmds.items():
            wall, cpu, _ = run_once(cmd, env)
            times[name].append((wall, cpu))
    out = {"runs": runs, "load_before": load_before, "load_after": load(), "exe": exe, "results": {}}
    for name, rows in times.items():
        walls = [w for w, _ in rows]
        cpus = [c for _, c in rows]
        out["results"][name] = {"median_s": statistics.median(walls), "min_s": min(walls),
                                "median_cpu_s": statistics.median(cpus), "command": " ".join(cmds[name][:4])}
    return out


def report(res: dict) -> str:
    r = res["results"]
    peer = r.get("peer")
    lines = [f"whole processes, {res['runs']} runs each (after one unmeasured run), load average "
             f"{res['load_before']} -> {res['load_after']} (2 cores)",
             f"{'command':58s} {'median':>8s} {'min':>8s} {'CPU':>8s} {'target':>7s} {'vs peer':>8s}"]
    labels = {"help": "reconstruct --help", "simulate": f"reconstruct simulate {SHOT} --json",
              "peer": "peer: py-ballisticcalc script (import, one shot, JSON)"}
    for name, m in r.items():
        target = f"{TARGETS[name]:.2f}" if name in TARGETS else ""
        ratio = f"{m['median_s'] / peer['median_s']:.2f}x" if peer and name != "peer" else ""
        lines.append(f"{labels[name]:58s} {m['median_s']:7.3f}s {m['min_s']:7.3f}s {m['median_cpu_s']:7.3f}s "
                     f"{target:>7s} {ratio:>8s}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    default_exe = Path(sys.executable).with_name("reconstruct")
    ap.add_argument("--exe", default=str(default_exe) if default_exe.exists() else shutil.which("reconstruct"))
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    a = ap.parse_args(argv)
    if not a.exe:
        raise SystemExit("no reconstruct executable: pass --exe")
    res = measure(a.runs, a.exe)
    print(json.dumps(res, indent=2) if a.json else report(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
