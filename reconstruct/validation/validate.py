"""`reconstruct validate`: reproduce published tables under their own assumptions, and say what misses.

Each group is a `Group` of `Row`s (quantity, paper, ours, unit, diff, diff_pct, status, note); ``status`` is
"reproduced" (within the group's stated tolerance), or "not reproduced" with the size of the miss.
Inputs are never tuned to hit a number: every assumption is written in the group's ``assumptions``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from reconstruct import data as _data
from reconstruct.errors import InputError
from reconstruct.units import FT, GRAIN, INCH, YARD
from reconstruct.validation.group import NOT_REPRODUCED, REPRODUCED, Group
from reconstruct.validation.validation_seed000 import group_seed000
from reconstruct.validation.validation_real_data import group_real_data
import os
import re
from reconstruct.physics.atmosphere import StationAtmosphere
from reconstruct.validation.validation_seed003 import compare
from reconstruct.validation import validation_seeds
from reconstruct.physics import drag
from reconstruct.projectiles.projectile import Projectile
from reconstruct.inputs.shot import Launch, ModelSettings, Shot
from reconstruct.flight.simulate import simulate


def _reference_dir() -> Path:
    """The packaged copy of the public reference data (reconstruct/data/reference), or $RECONSTRUCT_REFERENCE."""
    env = os.environ.get("RECONSTRUCT_REFERENCE")
    if env:
        return Path(env)
    return Path(_data.__file__).resolve().parent / "reference"


# ----------------------------------------------------------------------------------------------------------------
# Peer reference outputs (gehtsoft BallisticCalculator test tables, probably JBM output)
# ----------------------------------------------------------------------------------------------------------------

GEHTSOFT_FORMAT = ("a gehtsoft reference table: 'ammo;', 'rifle;' and 'atmosphere;' header lines, a column "
                   "header, then rows of ';'-separated numbers")


def _parse_gehtsoft(path: Path):
    """(header fields, rows) of a gehtsoft table; a missing, empty or damaged file is an InputError naming it."""
    text = read_reference(path)
    lines = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    head = {ln.split(";")[0]: ln.split(";")[1:] for ln in lines[:5]}
    missing = [k for k in ("ammo", "rifle", "atmosphere") if k not in head]
    if not lines:
        raise InputError(str(path), "(file)", GEHTSOFT_FORMAT, "an empty file")
    if missing:
        raise InputError(str(path), "(file)", GEHTSOFT_FORMAT, f"no '{missing[0]};' line")
    try:
        rows = np.array([list(map(float, ln.split(";"))) for ln in lines[6:]], float)
    except ValueError as exc:
        raise InputError(str(path), "(file)", GEHTSOFT_FORMAT, f"a row that is not numbers ({exc})") from None
    if rows.ndim != 2 or rows.shape[0] < 2 or rows.shape[1] < 9:
        raise InputError(str(path), "(file)", GEHTSOFT_FORMAT, f"{rows.shape[0] if rows.ndim == 2 else 0} "
                         "complete rows (at least 2 of 9 or more columns)")
    return head, rows


def read_reference(path: Path) -> str:
    """The text of a reference file, or an InputError naming it (missing, unreadable, not text)."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        got = "missing"
    except IsADirectoryError:
        got = "a directory"
    except (OSError, UnicodeDecodeError) as exc:
        got = f"unreadable ({exc.strerror if isinstance(exc, OSError) and exc.strerror else exc})"
    raise InputError(str(path), "(file)", "the reference file that validate compares against (packaged under "
                     "reconstruct/data/reference; $RECONSTRUCT_REFERENCE points elsewhere)", got)


def _num(text):
    return float(re.match(r"[-+0-9.]+", text).group(0))


def group_gehtsoft(name: str) -> Group:
    path = _reference_dir() / "reference_outputs" / f"gehtsoft_{name}.txt"
    head, rows = _parse_gehtsoft(path)
    bc_text = head["ammo"][0]
    bc, fn = float(bc_text[:-2]), bc_text[-2:]
    mass = _num(head["ammo"][1]) * GRAIN
    mv = _num(head["ammo"][2]) * FT
    diameter = _num(head["ammo"][3]) * INCH if len(head["ammo"]) > 3 else 0.308 * INCH
    sight = _num(head["rifle"][0]) * INCH
    zero = _num(head["rifle"][1]) * YARD
    t_f, rh, p_inhg = _num(head["atmosphere"][0]), _num(head["atmosphere"][1]), _num(head["atmosphere"][2])
    atm = StationAtmosphere(0.0, p_inhg * 3386.389, (t_f - 32) * 5 / 9 + 273.15, rh)
    # A BC fixes SD/i, not the diameter: any diameter gives the same trajectory.
    p = Projectile(name, mass, diameter, drag.from_bc(bc, fn, mass, diameter))
    g = Group(f"peer-gehtsoft-{name}", f"gehtsoft BallisticCalculator reference table {name} ({bc_text}, {head['ammo'][2]})",
              [f"{bc_text} BC, {head['ammo'][1]}, MV {head['ammo'][2]}, sight height {head['rifle'][0]}, zero {head['rifle'][1]}",
               f"station atmosphere {head['atmosphere'][0]}, {head['atmosphere'][1]} % RH, {head['atmosphere'][2]} (CIPM-2007 density)",
               "point mass, our full-resolution drag table; zero found by secant on the elevation"],
              "0.15 % velocity and 0.1 MOA drop (the tolerances of the peer's own test)")
    ranges = tuple(rows[1:, 0] * YARD)

    def run(qe):
        return simulate(Shot(p, atm, Launch(mv, qe, muzzle_height=1e4), model=ModelSettings(ranges=ranges)))

    def miss(qe):
        tr = run(qe)
        return float(np.interp(zero, tr.pos[:, 0], tr.pos[:, 1]) - sight)

    a, b = 0.0, 0.004
    fa, fb = miss(a), miss(b)
    for _ in range(30):
        c = b - fb * (b - a) / (fb - fa)
        a, fa, b, fb = b, fb, c, miss(c)
        if abs(fb) < 1e-7:
            break
    tr = run(b)
    for i, x_yd in enumerate(rows[1:, 0]):
        drop_in = (tr.pos[i, 1] - sight) / INCH
        x = tr.pos[i, 0]
        moa = math.degrees(math.atan2(tr.pos[i, 1] - sight, x)) * 60
        paper_in = rows[i + 1, 1]
        paper_moa = math.degrees(math.atan2(paper_in * INCH, x)) * 60
        # 0.1 MOA, plus the 0.05 in rounding of the printed table expressed in MOA at this range
        allowance = 0.1 + math.degrees(math.atan2(0.05 * INCH, x)) * 60
        g.add(f"drop at {x_yd:.0f} yd", paper_in, drop_in, "in", note=f"{moa - paper_moa:+.3f} MOA",
              status=REPRODUCED if abs(moa - paper_moa) <= allowance else NOT_REPRODUCED)
        g.add(f"velocity at {x_yd:.0f} yd", rows[i + 1, 5], float(tr.speed[i]) / FT, "ft/s", rel_tol=0.0015)
        g.add(f"time at {x_yd:.0f} yd", rows[i + 1, 8], float(tr.t[i]), "s", abs_tol=0.0015 + 0.0015 * rows[i + 1, 8])
    g.notes.append("the peer table prints drop to 0.1 in, so 0.05 in of rounding is allowed on top of 0.1 MOA")
    return g


def _half_unit(value: float) -> float:
    """Half a unit in the last printed digit of a quoted number (1000 -> 0.5, 2.3 -> 0.05)."""
    text = f"{value:g}"
    if "." in text:
        return 0.5 * 10 ** -len(text.split(".")[1])
    return 0.5


def group_seed003() -> Group:
    g = Group("seed003", "seed 003 (6-DOF 7.62 mm M852): Table 1 data and the quoted variable-coefficient results",
              ["McCoy's .308 168 gr Sierra International / M852 coefficient set (reconstruct/data/aero_mccoy_308_168.toml)",
               "V0 = 793 m/s, 1:12 in twist, ICAO standard atmosphere, QE 1, 7 and 15 deg, no wind",
               "each quoted result compared under our 6-DOF, MPM and point mass (McCoy's CD0)"],
              "half a unit of the paper's last printed digit or 1 %, whichever is larger")
    for r in compare(models=("6dof", "mpm", "point-mass")):
        paper, ours = r.paper, r.ours
        q = r.quantity + (f" [{r.model}]" if r.model not in ("data", "-") else "")
        if isinstance(paper, str) or paper is None or ours is None:
            g.add(q, None, ours if not isinstance(ours, str) else None, r.unit, note=r.note,
                  paper_text=paper if isinstance(paper, str) else None)
            continue
        tol = max(_half_unit(paper), 0.01 * abs(paper))
        g.add(q, paper, ours, r.unit, abs_tol=tol, note=r.note)
    g.notes.append("Table 1 rows compare the paper's stated inputs with McCoy's published values: a miss there is an "
                   "error in the paper's table, not in our model")
    return g


def _seed_groups(which):
    fn = validation_seeds.seed002_groups if which == "002" else validation_seeds.seed001_groups
    return {g.name: g for g in fn()}


_CACHE: dict = {}


def _lazy(which, name):
    def make():
        if which not in _CACHE:
            _CACHE[which] = _seed_groups(which)
        return _CACHE[which][name]
    return make


GROUPS = {
    **{n: _lazy("002", n) for n in ("seed002-table3", "seed002-table4", "seed002-table5", "seed002-program-output",
                                    "seed002-table6", "seed002-table7", "seed002-table8", "seed002-table9")},
    **{n: _lazy("001", n) for n in ("seed001-table2", "seed001-table4", "seed001-table5")},
    "seed003": group_seed003,
    "seed000": group_seed000,
    "peer-gehtsoft-g1_nowind": lambda: group_gehtsoft("g1_nowind"),
    "peer-gehtsoft-g7_nowind": lambda: group_gehtsoft("g7_nowind"),
    "real-data": group_real_data,
}


def check_group(only: str | None) -> list[str]:
    """The groups to run: all for None, else the one named; an empty or unknown name is an InputError that lists
    the valid ones (an empty --only never means "every group")."""
    if only is None:
        return list(GROUPS)
    valid = "one of " + ", ".join(GROUPS) + " (leave --only out to run every group)"
    if not only.strip():
        raise InputError("command line", "--only", "a validation group name: " + valid, only)
    if only not in GROUPS:
        raise InputError("command line", "--only", valid, only)
    return [only]


def run_all(only: str | None = None, progress=None, diagnose: bool = True, workers: int | None = None,
            scheduler: str | None = None) -> list[Group]:
    """Every group (or one); a group with rows it cannot reproduce goes to the diagnosis, which names the cause
    (``Group.diagnosis``). `Group.to_json()` gives the documented `validate --json` objects.

    The groups are independent: in-process one after the other by default, on Dask with ``workers`` (a local
    cluster) or ``scheduler`` (an existing one), in the same order and with the same results (reconstruct.scaleout).

    Raises InputError for an unknown group and for a missing or damaged reference file (naming the file)."""
    from reconstruct.scaleout import map_tasks  # the in-process path imports no dask
    names = check_group(only)
    if workers is None and scheduler is None:
        return map_tasks(functools.partial(run_group, progress=progress, diagnose=diagnose), names, progress=None)
    done = None if progress is None else (
        lambda k, total: progress.print(f"[dim]validated {k}/{total} groups …[/]", highlight=False))
    # a console does not travel to a worker: the workers run quietly, this process counts the groups done
    return map_tasks(functools.partial(run_group, diagnose=diagnose), names, workers=workers, scheduler=scheduler,
                     progress=done)


def run_group(name: str, progress=None, diagnose: bool = True) -> Group:
    """One group (a name of GROUPS), diagnosed when it has rows it cannot reproduce (see run_all)."""
    if progress is not None:
        progress.print(f"[dim]validating {name} …[/]", highlight=False)
    try:
        g = GROUPS[name]()
    except OSError as exc:  # a data file a group reads, other than those read through read_reference
        raise InputError(exc.filename or f"reference data of group {name}", "(file)", "a readable reference file",
                         exc.strerror or str(exc)) from None
    diagnosis = None
    if diagnose and g.reproduced < g.compared:
        if progress is not None:
            progress.print(f"[dim]  {g.compared - g.reproduced} rows not reproduced: diagnosing …[/]", highlight=False)
        diagnosis = validation_seeds.diagnose_group(name)
    return replace(g, diagnosis=diagnosis)  # a copy: the seed groups are cached across calls
