"""Calibration that could fail (issue 11, item 5): do `solve`'s credible regions cover what they claim on scenes the
solver did not make?

The truths are drawn from priors OTHER than the solver's own sampling (which fixes the arrival direction, muzzle
velocity and muzzle height and solves for the range), flown forward with the independent model of
benchmarks/independent_forward.py (own derivative, own ICAO atmosphere, scipy DOP853 at 1e-10), and the evidence is
the true arrival direction and impact point plus the stated noise. Each scene is written as a case dict (the schema
of cases/*.toml) and solved in-process.

Settings (bullet: litz-308-175-smk-g7, muzzle velocity 790 +- 15 m/s, truth drawn from that normal; the truth's drag
scaled by k ~ N(1, bc_sigma) within 3.5 sigma when the bullet states a bc_sigma, as the solver samples it; muzzle
0.3-1.8 m above flat ground at height 0, uniform; azimuth of fire uniform; impact within +-20 m of the origin):

  a  uniform-range     horizontal range uniform 50-600 m; half walls (vertical plane facing the shooter, impact
                       0.5-2.5 m above the ground), half ground strikes.  (The issue's experiment.)
  b  near-level-long   range uniform 300-900 m; walls only, impact at muzzle height +- 1 m (kept >= 0.2 m above
                       the ground): the flat-fire fold, where near and far roots of the backward solve merge.
  c  walls-and-ground  range uniform 30-1000 m; one third each: ground strikes, low walls (0.5-2.5 m), upper
                       storeys (2.5-8 m, shots climbing to the impact).
  c-log                the same geometry mix with the range log-uniform 30-1000 m.

Matched settings: a, b and c draw the range uniformly within TRUTH_RANGES, so a case stating `[prior] kind =
"uniform-range"` and those limits (--prior uniform-range --truth-limits) states the truths' own prior, and coverage
must then hold (the acceptance test). c-log "differs on purpose": no stated prior matches it (it is a density
proportional to 1/range^2 per plan area), so its runs only show how far coverage moves when the truths' prior differs.

Each setting is run at evidence angle sigma 0.5 deg and 2 deg (position sigma 1 cm); the same truths are used at both
sigmas (paired). The case states exactly those uncertainties, range limits 10-1500 m (with --truth-limits the
truths' own, TRUTH_RANGES).

    .venv/bin/python benchmarks/calibration_independent.py [--n 40] [--samples 20000] [--settings a,b,c,c-log]
                                                           [--sigmas 0.5,2] [--seed 0] [--jobs 1] [--out FILE.md]
                                                           [--workers N | --scheduler ADDRESS]   (on Dask)
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import os
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import independent_forward as fwd

BULLET_ID = "litz-308-175-smk-g7"
BULLET = fwd.SMK_308_175             # its mass, diameter and G7 BC (tests check them against bullets_db)
MV, MV_SIGMA = 790.0, 15.0           # m/s, as the outdoor-rifle case states for this bullet
MUZZLE_BAND = (0.3, 1.8)             # m above the ground
GROUND = 0.0
POSITION_SIGMA = 0.01                # m
MIN_RANGE, MAX_RANGE = 10.0, 1500.0
SETTINGS = {"a": "uniform-range", "b": "near-level-long", "c": "walls-and-ground", "c-log": "walls-and-ground-log"}
TRUTH_RANGES = {"a": (50.0, 600.0), "b": (300.0, 900.0), "c": (30.0, 1000.0),   # the truths' range limits
                "c-log": (30.0, 1000.0)}
MATCHED = ("a", "b", "c")            # range uniform within TRUTH_RANGES: what uniform-range + --truth-limits states
BANDS = {0.95: (0.92, 0.985), 0.50: (0.42, 0.58)}   # the pass bands
DEFAULT_RESULTS = HERE / "calibration_independent_results.md"


@dataclass
class Truth:
    setting: str
    index: int
    kind: str                 # "wall" | "ground"
    muzzle: list              # ENU m
    impact: list              # ENU m (where the independent model's path strikes)
    mv: float                 # m/s
    muzzle_height: float      # m above the ground
    drag_scale: float         # truth drag / nominal (= nominal BC / truth BC), drawn from the bullet's bc_sigma
    range_m: float            # horizontal muzzle -> impact
    qe_deg: float
    azimuth_deg: float        # of fire
    arrival_azimuth_deg: float
    arrival_path_angle_deg: float
    time_of_flight_s: float
    impact_speed_mps: float
    aim_miss_m: float         # |independent impact - chosen impact point|


def _scene_rng(seed: int, setting: str, index: int, stream: int) -> np.random.Generator:
    # one entry per character of the name: a, b and c keep the streams they had with single-letter names
    return np.random.default_rng([seed, *map(ord, setting), index, stream])


def draw_geometry(setting: str, rng: np.random.Generator) -> tuple[str, float, float, float, float, np.ndarray]:
    """(kind, range, azimuth of fire, muzzle height, impact height, impact plan position) for one truth."""
    az = rng.uniform(0.0, 2 * math.pi)
    h = rng.uniform(*MUZZLE_BAND)
    en = rng.uniform(-20.0, 20.0, 2)
    if setting == "a":
        R = rng.uniform(50.0, 600.0)
        kind = "wall" if rng.random() < 0.5 else "ground"
        u = rng.uniform(0.5, 2.5) if kind == "wall" else GROUND
    elif setting == "b":
        R = rng.uniform(300.0, 900.0)
        kind = "wall"
        u = rng.uniform(max(0.2, h - 1.0), h + 1.0)
    elif setting in ("c", "c-log"):
        lo, hi = TRUTH_RANGES[setting]
        R = rng.uniform(lo, hi) if setting == "c" else math.exp(rng.uniform(math.log(lo), math.log(hi)))
        pick = rng.integers(3)
        kind = "ground" if pick == 0 else "wall"
        u = GROUND if pick == 0 else (rng.uniform(0.5, 2.5) if pick == 1 else rng.uniform(2.5, 8.0))
    else:
        raise ValueError(f"unknown setting {setting!r} ({', '.join(SETTINGS)})")
    return kind, R, az, h, u, en


def case_bc_sigma() -> float:
    """The relative BC uncertainty the case states through its bullet (bullets_db ``bc_sigma``; 0 where the
    solver version has none): the truth's BC is drawn from it, as its muzzle velocity is from 790 +- 15 m/s."""
    try:
        from reconstruct.projectiles import bullets
        return float(bullets.bc_sigma_of(bullets.load(BULLET_ID)))
    except (ImportError, AttributeError):
        return 0.0


def make_truth(setting: str, index: int, seed: int = 0, bc_sigma: float | None = None) -> Truth:
    """One truth, flown forward with the independent model (QE: the lower root that strikes the chosen point)."""
    rng = _scene_rng(seed, setting, index, 0)
    kind, R, az, h, u, en = draw_geometry(setting, rng)
    mv = float(rng.normal(MV, MV_SIGMA))
    # drag factor k ~ N(1, bc_sigma) within 3.5 sigma, as the solver samples it; its own stream keeps the geometry
    sig = case_bc_sigma() if bc_sigma is None else bc_sigma
    k = 1.0 + sig * float(np.clip(_scene_rng(seed, setting, index, 999).standard_normal(), -3.5, 3.5))
    bullet = fwd.Bullet(BULLET.mass_kg, BULLET.diameter_m, BULLET.bc_g7 / k)
    impact = np.array([en[0], en[1], u])
    muzzle = np.array([en[0] - R * math.sin(az), en[1] - R * math.cos(az), GROUND + h])
    qe, az_fire, hit = fwd.aim(muzzle, impact, mv, bullet, kind, ground_height=GROUND)
    if hit.kind != kind:
        raise RuntimeError(f"scene {setting}{index}: the path struck the {hit.kind}, not the {kind}")
    return Truth(setting, index, kind, muzzle.tolist(), hit.position.tolist(), mv, h, k,
                 math.hypot(*(hit.position[:2] - muzzle[:2])), math.degrees(qe), math.degrees(az_fire),
                 math.degrees(hit.azimuth), math.degrees(hit.path_angle), hit.time, hit.speed,
                 float(np.linalg.norm(hit.position - impact)))


def noisy_direction(azimuth: float, path_angle: float, sigma: float, rng: np.random.Generator) -> tuple[float, float]:
    """The direction (azimuth, path angle; rad) scattered by a circular normal error of ``sigma`` rad per axis on the
    sphere: the exponential map of a 2-D Gaussian in the tangent plane."""
    d = np.array([math.sin(azimuth) * math.cos(path_angle), math.cos(azimuth) * math.cos(path_angle),
                  math.sin(path_angle)])
    e1 = np.cross(d, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(e1, d)
    xi = rng.standard_normal(2) * sigma
    ang = math.hypot(*xi)
    if ang > 0:
        d = math.cos(ang) * d + math.sin(ang) * (xi[0] * e1 + xi[1] * e2) / ang
    return math.atan2(d[0], d[1]) % (2 * math.pi), math.asin(max(-1.0, min(1.0, d[2])))


def case_dict(truth: Truth, sigma_deg: float, *, samples: int, seed: int, noise: bool = True,
              noise_seed: int = 0, prior: str | None = None, truth_limits: bool = False) -> dict:
    """The scene as a case (schema of cases/outdoor-rifle-wall-300m.toml), evidence = truth + stated noise."""
    rng = _scene_rng(noise_seed, truth.setting, truth.index, 1 + round(100 * sigma_deg))
    az, pa = math.radians(truth.arrival_azimuth_deg), math.radians(truth.arrival_path_angle_deg)
    pos = np.asarray(truth.impact, float)
    if noise:
        pos = pos + rng.standard_normal(3) * POSITION_SIGMA
        az, pa = noisy_direction(az, pa, math.radians(sigma_deg), rng)
    doc = {
        "bullet": BULLET_ID,
        "case": {"id": f"independent-{SETTINGS[truth.setting]}-{truth.index}",
                 "title": f"Independent calibration scene {truth.setting}{truth.index} ({truth.kind})",
                 "description": "truth flown forward by benchmarks/independent_forward.py"},
        "launch": {"muzzle_velocity": f"{MV:g} m/s", "muzzle_velocity_sigma": f"{MV_SIGMA:g} m/s"},
        "evidence": [{"id": "impact", "description": f"strike on the {truth.kind}",
                      "position": [f"{x:.6f} m" for x in pos], "position_sigma": f"{100 * POSITION_SIGMA:g} cm",
                      "azimuth": f"{math.degrees(az):.9f} deg", "path_angle": f"{math.degrees(pa):.9f} deg",
                      "angle_sigma": f"{sigma_deg:g} deg"}],
        "constraints": {"ground_height": f"{GROUND:g} m", "muzzle_height": [f"{MUZZLE_BAND[0]:g} m",
                                                                              f"{MUZZLE_BAND[1]:g} m"],
                        "min_range": f"{(TRUTH_RANGES[truth.setting][0] if truth_limits else MIN_RANGE):g} m",
                        "max_range": f"{(TRUTH_RANGES[truth.setting][1] if truth_limits else MAX_RANGE):g} m"},
        "solver": {"samples": samples, "seed": seed},
    }
    if prior:
        doc["prior"] = {"kind": prior}
    return doc


def _area(region: dict) -> float:
    if "area_m2" in region and not region.get("parts"):
        return float(region["area_m2"])
    return float(sum(p.get("area_m2", 0.0) for p in region.get("parts", [])))


def solve_scene(truth: Truth, sigma_deg: float, *, samples: int, seed: int, noise: bool = True,
                prior: str | None = None, truth_limits: bool = False) -> dict:
    """Solve the scene with reconstruct and score it against the truth."""
    from reconstruct.inverse import in_region, solve
    from reconstruct.inputs.scene import case_from_dict
    doc = case_dict(truth, sigma_deg, samples=samples, seed=1000 + truth.index, noise=noise, noise_seed=seed,
                    prior=prior, truth_limits=truth_limits)
    case = case_from_dict(doc, f"<independent scene {truth.setting}{truth.index}>")
    t = time.perf_counter()
    res = solve(case)
    out = {"setting": truth.setting, "index": truth.index, "sigma_deg": sigma_deg, "kind": truth.kind,
           "range_m": truth.range_m, "qe_deg": truth.qe_deg, "drag_scale": truth.drag_scale, "status": res.status,
           "case_bc_sigma": (res.summary.get("projectile") or {}).get("bc_sigma"),
           "prior": (prior or "uniform-area") + (" (truth's range limits)" if truth_limits else ""),
           "samples": samples,
           "seconds": time.perf_counter() - t}
    sh = res.summary.get("shooter") if res.status == "ok" else None
    if sh is None:
        out.update(in95=False, in50=False, range95=False, range50=False, error_m=math.nan, area95=math.nan,
                   area50=math.nan, branches=0, main_mass=math.nan)
        return out
    en = truth.muzzle[:2]
    r95, r50 = sh["intervals"]["range_m"]["95"], sh["intervals"]["range_m"]["50"]
    out.update(
        in95=bool(in_region(sh["region"], en)), in50=bool(in_region(sh["region_50"], en)),
        range95=bool(r95[0] <= truth.range_m <= r95[1]), range50=bool(r50[0] <= truth.range_m <= r50[1]),
        error_m=float(math.hypot(sh["position_m"][0] - en[0], sh["position_m"][1] - en[1])),
        area95=_area(sh["region"]), area50=_area(sh["region_50"]), headline_range_m=float(sh["range_m"]),
        branches=len(sh.get("branches", [])),
        main_mass=max((b["mass"] for b in sh.get("branches", [])), default=math.nan),
        pareto_k=res.numerics.get("pareto_k"), effective=res.numerics.get("effective_samples"))
    return out


def _job(args):
    setting, index, seed, sigmas, samples, bc_sigma, prior, truth_limits = args
    truth = make_truth(setting, index, seed, bc_sigma)
    return truth, [solve_scene(truth, s, samples=samples, seed=seed, prior=prior, truth_limits=truth_limits)
                   for s in sigmas]


def run(settings, sigmas, n, samples, seed, jobs=1, log=None, prior=None, truth_limits=False, workers=None,
        scheduler=None):
    """All scenes: {(setting, sigma): [record, ...]} and the truths. ``workers`` / ``scheduler``: the scenes as
    Dask tasks (reconstruct.scaleout), the same records in the same order (each scene's seeds come from its index)."""
    bc_sigma = case_bc_sigma()
    tasks = [(s, k, seed, tuple(sigmas), samples, bc_sigma, prior, truth_limits) for s in settings for k in range(n)]
    records = {(s, sg): [] for s in settings for sg in sigmas}
    truths = []
    t0 = time.perf_counter()
    if workers is not None or scheduler is not None:
        from reconstruct.scaleout import iter_tasks
        it = iter_tasks(_job, tasks, workers=workers, scheduler=scheduler, progress=None)
        results = _collect(it, tasks, records, truths, t0, log)
    elif jobs > 1:
        import multiprocessing as mp
        with mp.get_context("fork").Pool(jobs) as pool:
            it = pool.imap(_job, tasks)
            results = _collect(it, tasks, records, truths, t0, log)
    else:
        results = _collect(map(_job, tasks), tasks, records, truths, t0, log)
    return results, truths


def _collect(it, tasks, records, truths, t0, log):
    for j, (truth, recs) in enumerate(it, 1):
        truths.append(truth)
        for r in recs:
            records[(r["setting"], r["sigma_deg"])].append(r)
        if log:
            marks = " ".join(f"s{r['sigma_deg']:g}:{'9' if r['in95'] else '-'}{'5' if r['in50'] else '-'}"
                             f"{'R' if r['range95'] else '-'} err {r['error_m']:.0f} m" for r in recs)
            log(f"[{j}/{len(tasks)} {time.perf_counter() - t0:5.0f} s] {truth.setting}{truth.index} {truth.kind:6s} "
                f"R {truth.range_m:6.1f} m QE {truth.qe_deg:+.3f} deg  {marks}")
    return records


# ----------------------------------------------------------------------------------------------------------------
# summary
# ----------------------------------------------------------------------------------------------------------------
def coverage(recs, key) -> tuple[int, int, float, float]:
    n = len(recs)
    k = sum(bool(r[key]) for r in recs)
    p = k / n if n else math.nan
    return k, n, p, math.sqrt(p * (1 - p) / n) if n else math.nan


def in_band(p: float, level: float) -> bool:
    lo, hi = BANDS[level]
    return lo <= p <= hi


def summarize(recs) -> dict:
    out = {}
    for key, level in (("in95", 0.95), ("in50", 0.50), ("range95", 0.95), ("range50", 0.50)):
        k, n, p, se = coverage(recs, key)
        out[key] = {"k": k, "n": n, "p": p, "se": se, "level": level, "pass": in_band(p, level)}
    err = np.array([r["error_m"] for r in recs], float)
    out["median_error_m"] = float(np.nanmedian(err)) if np.isfinite(err).any() else math.nan
    out["median_area95_m2"] = float(np.nanmedian([r["area95"] for r in recs]))
    out["median_area50_m2"] = float(np.nanmedian([r["area50"] for r in recs]))
    out["contradictions"] = sum(r["status"] != "ok" for r in recs)
    out["median_seconds"] = float(np.median([r["seconds"] for r in recs]))
    out["heavy_tail"] = sum(1 for r in recs if (r.get("pareto_k") or -1.0) > 0.7)
    return out


def _cell(s: dict) -> str:
    band = BANDS[s["level"]]
    verdict = "pass" if s["pass"] else "**FAIL**"
    return (f"{s['k']}/{s['n']} = {100 * s['p']:.1f} % ± {100 * s['se']:.1f} "
            f"({verdict}, band {100 * band[0]:g}–{100 * band[1]:g} %)")


def solver_version() -> str:
    """HEAD and whether the solver's sources differ from it (the tree is shared; taken when a run starts)."""
    def git(*a):
        return subprocess.run(["git", "-C", str(ROOT), *a], check=False, capture_output=True, text=True,
                              timeout=10).stdout.strip()
    try:
        head = git("rev-parse", "--short", "HEAD")
        dirty = git("status", "--short", "--", "reconstruct", "bullets_db")   # the solver imports most of the package
    except Exception:   # noqa: BLE001 - the version is only informative
        return "?"
    return head + (" (with uncommitted changes to " + ", ".join(ln.split()[-1] for ln in dirty.splitlines()) + ")"
                   if dirty else "")


def markdown(records: dict, command: str, samples: int, seed: int, elapsed: float, commit: str | None = None,
             bc_sigma: float | None = None) -> str:
    commit = commit or solver_version()
    bc = "" if bc_sigma is None else f", BC uncertainty {100 * bc_sigma:g} % (case and truth)"
    lines = ["# Independent calibration of `solve` (issue 11, item 5)", "",
             f"Command: `{command}`  ",
             (f"Commit: {commit}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
              f"{samples} samples per solve, seed {seed}{bc}, {elapsed / 60:.1f} min."), "",
             ("Truths flown forward by `benchmarks/independent_forward.py` (own point-mass derivative, ICAO "
             "troposphere, G7 table, scipy DOP853 rtol = atol = 1e-10), drawn from priors other than the solver's "
             "(see the header of `benchmarks/calibration_independent.py`); bullet litz-308-175-smk-g7, "
             "muzzle velocity 790 ± 15 m/s (truth drawn from it), muzzle 0.3–1.8 m, position σ 1 cm, "
             "range limits 10–1500 m (the truths' own where the prior column says so). Coverage ± binomial standard error; pass bands of the issue: "
             "95 %: 92–98.5 %, 50 %: 42–58 %."), "",
             ("| setting | case's prior | angle σ | n | 95 % region | 50 % region | 95 % range interval | "
              "50 % range interval | median headline error | median area 95 % / 50 % | contradictions | "
              "Pareto k̂ > 0.7 |"),
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for key, recs in records.items():
        if not recs:
            continue
        setting, sigma = key[0], key[1]
        prior = key[2] if len(key) > 2 else (recs[0].get("prior") or "uniform-area")
        s = summarize(recs)
        lines.append(f"| {setting} {SETTINGS[setting]} | {prior} | {sigma:g}° | {len(recs)} | {_cell(s['in95'])} | "
                     f"{_cell(s['in50'])} | {_cell(s['range95'])} | {_cell(s['range50'])} | "
                     f"{s['median_error_m']:.1f} m | {s['median_area95_m2']:.0f} / {s['median_area50_m2']:.0f} m² | "
                     f"{s['contradictions']} | {s['heavy_tail']} |")
    lines += ["", ("Issue 11's table (40 scenes uniform in range 50–600 m, another program): 95 % region 35/40 and "
              "33/40, 50 % region 15/40 and 9/40, 95 % range interval 30/40 and 24/40, median headline error 77 m "
              "and 162 m at σ 0.5° / 2°."), ""]
    return "\n".join(lines)


def write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def read_records(path: Path) -> dict:
    """A run's --json output, plain or gzipped as kept in benchmarks/calibration_records/."""
    raw = path.read_bytes()
    return json.loads(gzip.decompress(raw) if raw[:2] == b"\x1f\x8b" else raw)


def add_scaleout_options(ap) -> None:
    """--workers N / --scheduler ADDRESS: the scenes as Dask tasks (reconstruct.scaleout, docs/scale_out.md)."""
    ap.add_argument("--workers", type=int, default=None, metavar="N", help="run the scenes on a local Dask cluster "
                    "of N worker processes (the same records as in-process)")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run the scenes on the running Dask "
                    "cluster at ADDRESS, e.g. tcp://HOST:8786")


def check_scaleout_options(ap, a) -> None:
    """argparse's error for a bad --workers / --scheduler, dask missing, or --jobs beside them."""
    from reconstruct.errors import InputError
    from reconstruct.scaleout import check_options
    if a.jobs > 1 and (a.workers is not None or a.scheduler is not None):
        ap.error("--jobs (fork processes) or --workers / --scheduler (Dask), not both")
    try:
        check_options(a.workers, a.scheduler)
    except InputError as exc:
        ap.error(str(exc))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=40, help="scenes per setting (default 40)")
    ap.add_argument("--samples", type=int, default=20000, help="solver samples per scene (default 20000)")
    ap.add_argument("--settings", default="a,b,c", help="comma list of a (uniform-range), b (near-level-long), "
                    "c (walls-and-ground), c-log (walls-and-ground, range log-uniform: matches no stated prior)")
    ap.add_argument("--sigmas", default="0.5,2", help="evidence angle sigmas, deg (default 0.5,2)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1, help="processes (default 1: the machine is shared)")
    add_scaleout_options(ap)
    ap.add_argument("--out", type=Path, default=DEFAULT_RESULTS, help="Markdown results (default %(default)s)")
    ap.add_argument("--json", type=Path, default=None, help="also write every scene's record here")
    ap.add_argument("--prior", default=None, help="the case's [prior] kind (default: none stated, the solver's "
                    "default uniform-area); uniform-range matches the truths of settings a, b and c")
    ap.add_argument("--truth-limits", action="store_true", help="the case states the truths' own range limits "
                    "(a 50-600 m, b 300-900 m, c and c-log 30-1000 m) instead of 10-1500 m: with --prior "
                    "uniform-range the case's prior is then exactly the truths' for a, b and c")
    ap.add_argument("--merge", type=Path, nargs="+", default=None, help="combine the --json records of earlier "
                    "runs (grouped by setting, angle sigma and the case's prior) into one table (--out); no solving")
    a = ap.parse_args(argv)
    if a.merge:
        recs = [r for f in a.merge for r in read_records(f)["records"]]
        groups: dict = {}
        for r in sorted(recs, key=lambda r: (r["setting"], r.get("prior") or "", r["sigma_deg"])):
            groups.setdefault((r["setting"], r["sigma_deg"], r.get("prior") or "uniform-area"), []).append(r)
        command = "python benchmarks/calibration_independent.py --merge " + " ".join(f.name for f in a.merge)
        text = markdown(groups, command, int(np.median([r.get("samples", a.samples) for r in recs])), a.seed,
                        sum(r["seconds"] for r in recs), bc_sigma=case_bc_sigma())
        print(text)
        write_atomic(a.out, text)
        return 0
    settings = [s.strip() for s in a.settings.split(",") if s.strip()]
    bad = [s for s in settings if s not in SETTINGS]
    if bad or a.n < 1:
        ap.error(f"settings must be among {', '.join(SETTINGS)}; --n >= 1")
    sigmas = [float(x) for x in a.sigmas.split(",")]
    check_scaleout_options(ap, a)
    command = "python benchmarks/calibration_independent.py " + " ".join(argv if argv is not None else sys.argv[1:])
    t0 = time.perf_counter()
    commit, bc_sigma = solver_version(), case_bc_sigma()
    records, truths = run(settings, sigmas, a.n, a.samples, a.seed, a.jobs,
                          log=lambda m: print(m, file=sys.stderr, flush=True), prior=a.prior,
                          truth_limits=a.truth_limits, workers=a.workers, scheduler=a.scheduler)
    text = markdown(records, command.strip(), a.samples, a.seed, time.perf_counter() - t0, commit, bc_sigma)
    print(text)
    write_atomic(a.out, text)
    if a.json:
        write_atomic(a.json, json.dumps({"truths": [asdict(t) for t in truths],
                                         "records": [r for recs in records.values() for r in recs]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
