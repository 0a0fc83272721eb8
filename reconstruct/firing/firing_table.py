"""Firing tables: for a range of quadrant elevations, the trajectory elements and the unit corrections.

For each elevation: range (to the level point, the launcher's height), time of flight, drift, apex, angle of fall,
remaining velocity; and the changes of range and drift per unit change of the firing conditions that firing
tables carry:
    +1 m/s muzzle (launch) velocity, +1 m/s range wind (tailwind), +1 m/s crosswind (toward +z, from the left),
    +1 % air density (at every height), +1 degC air temperature.
The temperature correction follows firing-table practice: it is the effect of the speed of sound only
(a scaled by sqrt((T0 + 1 K)/T0) at every height, T0 = the muzzle temperature); the density effect of a
temperature change is in the density correction. All corrections are central finite differences (+/- one unit)
and every trajectory of the table -- nominal and the ten perturbed ones per elevation -- is in ONE batched
integrator call (a rocket: one call for the burn and one for the coast, each for the whole table); a table of more
than ELEVATIONS_PER_BLOCK elevations flies in blocks of that many, one call each (on Dask: one task each).

Solvers: point-mass for ordinary projectiles; the rocket 6-DOF (reconstruct/flight/solvers/six_dof.py) for a
bullets_db rocket (kind = "rocket"). Seed 000's fitting factors (F_b, F_l, K as quadratics in elevation)
are applied when the input gives them ([fitting_factors]); for a projectile without a motor only K (a drag
factor) applies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from reconstruct.errors import InputError
from reconstruct.inputs import shot as shotmod
from reconstruct.firing.fitting_factors import FactorPolynomials, polynomials_from_table
from reconstruct.units import to_si
from reconstruct.projectiles.bullets import rocket_for_projectile
from reconstruct import limits
from reconstruct.flight.integrate import Event, integrate
from reconstruct.projectiles.rocket import Factors
from reconstruct.flight.solvers.point_mass import PointMass
from reconstruct.physics.environment import Environment
import csv
import io

FT_KEYS = {"elevations", "qe_from", "qe_to", "qe_step"}
# perturbation order inside a block of 11 trajectories per elevation
PERTURBATIONS = ("muzzle_velocity", "range_wind", "crosswind", "air_density", "air_temperature")
UNITS = {"muzzle_velocity": "per +1 m/s", "range_wind": "per +1 m/s tailwind", "crosswind": "per +1 m/s from the left",
         "air_density": "per +1 %", "air_temperature": "per +1 degC"}
MAX_ROWS = 2000


@dataclass
class FiringTableSpec:
    elevations: np.ndarray                      # rad
    factors: FactorPolynomials | None = None
    elevations_source: str = "[firing_table]"   # or "default" (no [firing_table] in the input)
    note: str | None = None                     # says which default set was used


# Elevations used when the input has no [firing_table]: flat fire to the maximum-range elevation (about 30-35 deg for
# a bullet, 45-55 deg for a shell or a rocket) and a little beyond, in steps a table of that kind is read in.
DEFAULT_ELEVATIONS_DEG = {
    "small arms": (tuple(0.5 * k for k in range(1, 11)) + tuple(range(10, 50, 5)),
                   "0.5 to 5 deg by 0.5 deg, then 10 to 45 deg by 5 deg"),
    "artillery or rocket": (tuple(range(5, 65, 5)), "5 to 60 deg by 5 deg"),
}
ARTILLERY_CALIBRE_M = 0.020   # 20 mm and more: a shell (artillery, cannon), not small arms


def default_spec(shot, source, ff: dict | None = None) -> FiringTableSpec:
    """The default elevations for the shot's projectile (a rocket or a calibre of 20 mm and more: artillery)."""
    big = rocket_for_projectile(shot.projectile) is not None or shot.projectile.diameter >= ARTILLERY_CALIBRE_M
    kind = "artillery or rocket" if big else "small arms"
    deg, text = DEFAULT_ELEVATIONS_DEG[kind]
    factors = polynomials_from_table(ff, source) if ff is not None else None
    note = (f"no [firing_table] in the input: default elevations for {kind}, {text} "
            "(give [firing_table] elevations or qe_from/qe_to/qe_step for others)")
    return FiringTableSpec(np.radians(np.array(deg, float)), factors, "default", note)


def spec_from_table(t: dict | None, source, ff: dict | None = None) -> FiringTableSpec:
    if t is None:
        raise InputError(source, "firing_table", "a [firing_table] table with elevations = ['5 deg', ...] or "
                         "qe_from / qe_to / qe_step", None)
    if not isinstance(t, dict):
        raise InputError(source, "firing_table", "a table", t)
    for k in t:
        if k not in FT_KEYS:
            raise InputError(source, f"firing_table.{k}", "one of " + ", ".join(sorted(FT_KEYS)), "unknown field")
    if "elevations" in t:
        if any(k in t for k in ("qe_from", "qe_to", "qe_step")):
            raise InputError(source, "firing_table.elevations", "either elevations or qe_from/qe_to/qe_step, not both", None)
        v = t["elevations"]
        if not isinstance(v, list) or not v:
            raise InputError(source, "firing_table.elevations", "a list of angles such as ['5 deg', '10 deg']", v)
        if len(v) > MAX_ROWS:
            raise InputError(source, "firing_table.elevations", f"at most {MAX_ROWS} elevations (one row each)",
                             f"a list of {len(v)}")
        el = np.array([to_si(x, "angle", field=f"firing_table.elevations[{j}]", source=source) for j, x in enumerate(v)])
        _elevations_in_range(el, [f"firing_table.elevations[{j}]" for j in range(len(v))], v, source)
    else:
        for k in ("qe_from", "qe_to", "qe_step"):
            if k not in t:
                raise InputError(source, f"firing_table.{k}", "an angle such as '5 deg' (or give elevations = [...])", None)
        a = to_si(t["qe_from"], "angle", field="firing_table.qe_from", source=source)
        b = to_si(t["qe_to"], "angle", field="firing_table.qe_to", source=source)
        s = to_si(t["qe_step"], "angle", field="firing_table.qe_step", source=source)
        if not s > 0:
            raise InputError(source, "firing_table.qe_step", "a positive angle step", t["qe_step"])
        # the generating fields are named, never a generated elevation the user did not type
        _elevations_in_range(np.array([a, b]), ["firing_table.qe_from", "firing_table.qe_to"],
                             [t["qe_from"], t["qe_to"]], source)
        if b < a:
            raise InputError(source, "firing_table.qe_to", "an elevation not below qe_from", t["qe_to"])
        n = int(math.floor((b - a) / s + 1e-9)) + 1
        if n > MAX_ROWS:
            raise InputError(source, "firing_table.qe_step", f"a step giving at most {MAX_ROWS} rows", t["qe_step"])
        el = a + s * np.arange(n)
    bad = (el <= 0) | (el >= math.radians(89.0))
    if bad.any():
        j = int(np.nonzero(bad)[0][0])
        raise InputError(source, "firing_table.elevations" if "elevations" in t else "firing_table.qe_from",
                         "elevations between 0 and 89 deg (exclusive)", f"{math.degrees(el[j]):g} deg")
    factors = polynomials_from_table(ff, source) if ff is not None else None
    if factors is not None:
        _factors_in_range(factors, el, source)
    return FiringTableSpec(np.asarray(el, float), factors)


def _elevations_in_range(el, fields, typed, source) -> None:
    for x, f, v in zip(el, fields, typed, strict=True):
        if not 0 < x < math.radians(89.0):
            raise InputError(source, f, "an elevation between 0 and 89 deg (exclusive)", v)


def _factors_in_range(factors, el, source) -> None:
    """The thrust and drag fitting factors F_b, K at the table's elevations within their stated ranges
    (reconstruct.limits). F_l is a signed lift correction (seed 000 fits values of -30 to 40) and is not bounded."""
    f = factors.at(el)
    for name, vals in (("F_b", f.thrust), ("K", f.drag)):
        for j, x in enumerate(np.atleast_1d(vals)):
            limits.check("form_factor", float(x), source=source, field=f"fitting_factors.{name}",
                         typed=f"{float(x):g} at {math.degrees(el[j]):g} deg")


def load_input(path):
    """(Shot, FiringTableSpec) from a SHOT.toml with an optional [firing_table] table (default elevations without
    one, see default_spec) and optional [fitting_factors]."""
    path = Path(path)
    doc = shotmod.read_toml(path)
    ft = doc.pop("firing_table", None)
    ff = doc.pop("fitting_factors", None)
    src = str(path)
    spec = spec_from_table(ft, src, ff) if ft is not None else None
    launch = doc.get("launch")
    if isinstance(launch, dict) and "quadrant_elevation" not in launch:   # the table gives the elevations
        doc["launch"] = {**launch, "quadrant_elevation": "0 deg"}
    with limits.collecting() as warns:
        s = shotmod.shot_from_dict(doc, src, path.parent, check_numerics=False)
        s.inputs = {src: "shot", **shotmod.referenced_files(doc, path)}
        if spec is None:  # no [firing_table]: a default set that fits the projectile, and the output says so
            spec = default_spec(s, src, ff)
        # the numerics against the longest flight of the table (its highest elevation)
        limits.check_shot_numerics(replace(s, launch=replace(s.launch, quadrant_elevation=float(np.max(spec.elevations)))),
                                   batch=(1 + 2 * len(PERTURBATIONS)) * spec.elevations.size)
    s.warnings = warns
    return s, spec


def _perturbed_inputs(n_el: int, mv: float, T0: float):
    """(dv0, wind offset (N, 3), density scale, sound scale) for blocks of 11: nominal, then +/- each."""
    B = 1 + 2 * len(PERTURBATIONS)
    dv = np.zeros(B)
    wind = np.zeros((B, 3))
    dens = np.ones(B)
    snd = np.ones(B)
    for j, p in enumerate(PERTURBATIONS):
        for s, c in ((+1, 1 + 2 * j), (-1, 2 + 2 * j)):
            if p == "muzzle_velocity":
                dv[c] = s * 1.0
            elif p == "range_wind":
                wind[c, 0] = s * 1.0
            elif p == "crosswind":
                wind[c, 2] = s * 1.0
            elif p == "air_density":
                dens[c] = 1.0 + s * 0.01
            else:
                snd[c] = math.sqrt((T0 + s * 1.0) / T0)
    tile = lambda a: np.tile(a, (n_el,) + (1,) * (a.ndim - 1))  # noqa: E731
    return tile(dv), tile(wind), tile(dens), tile(snd), B


def _station_temperature(atm) -> float:
    try:
        return float(atm.station_state().temperature_K)
    except Exception:  # pragma: no cover
        return 288.15


# elevations (x 11 trajectories) per batched call: one block for a table of up to this many rows; a larger table
# flies block by block, in-process or as one task per block on Dask, so both give the same table
ELEVATIONS_PER_BLOCK = 20


def compute(shot, spec: FiringTableSpec, progress=None, workers: int | None = None,
            scheduler: str | None = None) -> dict:
    """The firing table: {"solver", "rows": [...], "notes", "perturbations"}; rows in SI with units in key names.

    The trajectories fly in blocks of ELEVATIONS_PER_BLOCK elevations, one batched integrator call each: one after
    the other in-process, or with ``workers`` (a local Dask cluster) or ``scheduler`` (an existing one) one task per
    block (reconstruct.scaleout). The blocks are the same either way, so the table is too: the adaptive
    integrator's last bits depend on a trajectory's place in its batch (measured: 3e-4 m on one perturbed range of
    60 elevations in one call against blocks of 20)."""
    el = spec.elevations
    n_el = el.size
    T0 = _station_temperature(shot.atmosphere)
    mv = shot.launch.muzzle_velocity
    dv, wind, dens, snd, B = _perturbed_inputs(n_el, mv, T0)
    qe = np.repeat(el, B)
    N = qe.size
    notes = [spec.note] if spec.note else []
    f = spec.factors.at(qe) if spec.factors is not None else Factors(np.ones(N), np.ones(N), np.ones(N))
    if rocket_for_projectile(shot.projectile) is None:   # checked once here, not in every block (task)
        if shot.model.solver != "point-mass":
            raise InputError(shot.source, "model.solver", "point-mass for a firing table of a projectile without a "
                             "motor (rockets from bullets_db use the rocket 6-DOF)", shot.model.solver)
        if spec.factors is not None and (spec.factors.thrust is not None or spec.factors.lift is not None):
            raise InputError(shot.source, "fitting_factors.F_b" if spec.factors.thrust is not None else "fitting_factors.F_l",
                             "only K (a drag factor) for a projectile without a motor", "given")
    step = ELEVATIONS_PER_BLOCK * B
    blocks = [slice(a, min(a + step, N)) for a in range(0, N, step)]
    tasks = [(shot, spec, qe[b], dv[b], wind[b], dens[b], snd[b],
              Factors(*(np.asarray(v, float)[b] for v in (f.thrust, f.lift, f.drag)))) for b in blocks]
    if workers is None and scheduler is None:
        parts = [_fly(*task, progress=None if progress is None else
                      (lambda x, j=j: progress((j + x) / len(tasks))))
                 for j, task in enumerate(tasks)]
    else:
        from reconstruct.scaleout import map_tasks
        report = None if progress is None else (lambda k, total: progress(k / total))
        parts = map_tasks(_fly_task, tasks, workers=workers, scheduler=scheduler, progress=report)
    solver = parts[0][0]
    lt, ly, ay = (np.concatenate([p[j] for p in parts]) for j in (1, 2, 3))
    vel = ly[:, 3:6]
    X = ly[:, 0].reshape(n_el, B)
    Z = ly[:, 2].reshape(n_el, B)
    TT = lt.reshape(n_el, B)
    V = np.linalg.norm(vel, axis=1).reshape(n_el, B)
    fall = -np.degrees(np.arctan2(vel[:, 1], np.hypot(vel[:, 0], vel[:, 2]))).reshape(n_el, B)
    apex = ay[:, 1].reshape(n_el, B)
    rows = []
    for i in range(n_el):
        # qe_deg rounded: 1.5, not 1.5000000000000002
        r = {"qe_deg": round(math.degrees(el[i]), 9), "range_m": X[i, 0], "tof_s": TT[i, 0], "drift_m": Z[i, 0],
             "apex_m": apex[i, 0], "angle_of_fall_deg": fall[i, 0], "remaining_velocity_mps": V[i, 0]}
        if spec.factors is not None:
            r.update(F_b=float(np.atleast_1d(f.thrust)[i * B]), F_l=float(np.atleast_1d(f.lift)[i * B]),
                     K=float(np.atleast_1d(f.drag)[i * B]))
        for j, p in enumerate(PERTURBATIONS):
            cp, cm = 1 + 2 * j, 2 + 2 * j
            r[f"dX_{p}_m"] = (X[i, cp] - X[i, cm]) / 2.0
            r[f"dZ_{p}_m"] = (Z[i, cp] - Z[i, cm]) / 2.0
            r[f"dT_{p}_s"] = (TT[i, cp] - TT[i, cm]) / 2.0
        if not np.all(np.isfinite(X[i])):
            notes.append(f"QE {math.degrees(el[i]):g} deg: the path did not return to the launcher's height "
                         f"within max_time {shot.model.max_time:g} s")
        rows.append(r)
    if (spec.elevations_source == "default" and n_el > 1 and np.isfinite(X[:, 0]).all()
            and int(np.argmax(X[:, 0])) == n_el - 1):
        notes.append(f"the range still grows at the last default elevation ({math.degrees(el[-1]):g} deg): the "
                     "maximum range lies higher; give [firing_table] elevations up to it")
    return {"solver": solver, "elevations_source": spec.elevations_source, "rows": rows, "notes": notes,
            "perturbations": {p: UNITS[p] for p in PERTURBATIONS},
            "conventions": {"range": "to the level point (the launcher's height)", "drift": "+z, right of the line of fire",
                            "angle_of_fall": "below the horizontal, positive",
                            "air_temperature": f"speed of sound scaled by sqrt((T0 + 1 K)/T0), T0 = {T0:.2f} K; density unchanged",
                            "differences": "central, +/- one unit, all trajectories in one batched integrator call"
                            if len(blocks) == 1 else "central, +/- one unit, the trajectories in batched integrator "
                            f"calls of {ELEVATIONS_PER_BLOCK} elevations each"}}


def _fly(shot, spec, qe, dv, wind, dens, snd, f, progress=None):
    """(solver, level time, level state, apex state) of the trajectories at elevations ``qe`` with the
    perturbations (dv, wind, dens, snd) and fitting factors ``f``, one batched call (inputs checked by compute)."""
    N = qe.size
    mv = shot.launch.muzzle_velocity
    rk = rocket_for_projectile(shot.projectile)
    if rk is not None:
        from reconstruct.flight.solvers.six_dof import rocket_environment, run_rocket_batch  # deferred: heavy (numba, compiled 6-DOF)
        solver = "rocket-6dof"
        res = run_rocket_batch(rk, rocket_environment(shot), qe, factors=f, launch_velocity=mv + dv,
                               wind_offset=wind, density_scale=dens, sound_scale=snd, stop="level",
                               t_max=shot.model.max_time, progress=progress)
        return solver, res["level_t"], res["level"], res["apex"]
    solver = "point-mass"
    y0 = np.zeros((N, 6))
    v0 = mv + dv
    y0[:, 3] = v0 * np.cos(qe)
    y0[:, 4] = v0 * np.sin(qe)
    # the one point-mass derivative, the perturbations as its per-trajectory parameters
    rhs = PointMass.in_environment(shot.projectile, Environment.of_shot(shot), wind_offset=wind, density_scale=dens,
                                   sound_scale=snd, drag_scale=np.asarray(f.drag, float))
    m = shot.model
    events = [Event("apex", lambda t, y, i: y[:, 4], direction=-1),
              Event("level", lambda t, y, i: y[:, 1], terminal=True, direction=-1)]
    sol = integrate(rhs, 0.0, y0, m.max_time, method=m.method, dt=m.dt, rtol=m.rtol, atol=m.atol,
                    max_step=m.max_step, events=events, progress=progress)
    return solver, sol.events["level"].t, sol.events["level"].y, sol.events["apex"].y


def _fly_task(task):
    """One block of elevations of a firing table on Dask (see compute)."""
    return _fly(*task)


CSV_COLUMNS = ("qe_deg", "range_m", "tof_s", "drift_m", "apex_m", "angle_of_fall_deg", "remaining_velocity_mps",
               *(f"d{c}_{p}_{u}" for p in PERTURBATIONS for c, u in (("X", "m"), ("Z", "m"), ("T", "s"))))


def to_csv(table: dict) -> str:
    cols = list(CSV_COLUMNS)
    if table["rows"] and "F_b" in table["rows"][0]:
        cols += ["F_b", "F_l", "K"]
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(cols)
    for r in table["rows"]:
        w.writerow(["" if r.get(c) is None or not np.isfinite(r.get(c)) else f"{r[c]:.6g}" for c in cols])
    return buf.getvalue()
