"""Drag: standard drag functions, Mach/Cd tables, ballistic coefficients, BC bands, form factors.

Every drag description ends up as one object, :class:`DragCurve`, holding Cd against Mach on a
fine uniform grid. The grid is built once (monotone PCHIP through the source points, or the exact
piecewise product for BC bands), so the integrator's hot path is a cheap index-and-lerp.

A ballistic coefficient is in lb/in^2 and always refers to a reference function (G1, G7, ...).
It becomes a form factor i = SD / BC, and Cd(M) = i * Cd_ref(M). To express a G1-referenced
bullet against G7, the G7 form factor is Mach-dependent: i7(M) = i1 * Cd_G1(M) / Cd_G7(M).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources

import numpy as np

from reconstruct.units import FT, INCH, LB

# Fine grid shared by all curves: 0.001 Mach resolves every kink of the BRL tables.
GRID_STEP = 0.001
GRID_MAX = 8.0
_GRID = np.arange(0.0, GRID_MAX + GRID_STEP / 2, GRID_STEP)

# Speed of sound at the Army Standard Metro conditions that Sierra's velocity bands were
# measured under (sierrabullets.com, 5.1); used to place a velocity band edge on the Mach axis.
METRO_SOUND_SPEED = 1120.27 * FT

STANDARD_FUNCTIONS = ("G1", "G2", "G5", "G6", "G7", "G8", "GS", "RA4")


def _read_table(name: str) -> tuple[np.ndarray, np.ndarray, str]:
    text = resources.files("reconstruct.data").joinpath(f"drag_{name}.csv").read_text()
    rows, comments = [], []
    for line in text.splitlines():
        if line.startswith("#"):
            comments.append(line[1:].strip())
        elif line.strip() and not line.startswith("mach"):
            m, cd = line.split(",")
            rows.append((float(m), float(cd)))
    arr = np.array(rows)
    return arr[:, 0], arr[:, 1], " ".join(c for c in comments if c.startswith("Source"))


@dataclass(frozen=True)
class DragCurve:
    """Cd against Mach, tabulated on the shared fine grid.

    ``label`` says where it came from ("G7 BC 0.243", "Mach/Cd table", ...);
    ``cd_alpha2`` is the yaw-drag coefficient of CD = CD0 + CDa2 * alpha^2 (alpha in rad).
    """

    grid_cd: np.ndarray
    label: str
    cd_alpha2: float = 0.0
    source_mach: np.ndarray | None = field(default=None, compare=False)
    source_cd: np.ndarray | None = field(default=None, compare=False)

    def cd(self, mach, alpha2=None) -> np.ndarray:
        """Cd at Mach numbers ``mach`` (any shape); beyond the grid the last value holds."""
        m = np.asarray(mach, dtype=float)
        u = np.clip(m, 0.0, GRID_MAX - GRID_STEP) / GRID_STEP
        i = u.astype(np.intp)
        f = u - i
        g = self.grid_cd
        out = g[i] + f * (g[i + 1] - g[i])
        if alpha2 is not None and self.cd_alpha2:
            out = out + self.cd_alpha2 * alpha2
        return out

    def scaled(self, factor: float, label: str | None = None) -> "DragCurve":
        return DragCurve(self.grid_cd * factor, label or f"{factor:g} x ({self.label})", self.cd_alpha2)

    def form_factor(self, reference: str, mach) -> np.ndarray:
        """i_ref(M) = Cd(M) / Cd_ref(M) against a standard function."""
        return self.cd(mach) / standard(reference).cd(mach)

    def average_cd(self, mach_max: float = 4.0, mach_min: float = 0.0) -> float:
        """Mean of Cd over [mach_min, mach_max] on the fine grid (trapezoid rule)."""
        m = _GRID[(_GRID >= mach_min) & (_GRID <= mach_max + 1e-12)]
        return float(np.trapezoid(self.cd(m), m) / (m[-1] - m[0]))


def from_table(mach, cd, label: str = "Mach/Cd table", interpolation: str = "pchip",
               cd_alpha2: float = 0.0) -> DragCurve:
    """A Mach/Cd table with monotone (PCHIP) or linear interpolation; constant beyond its ends."""
    mach = np.asarray(mach, float)
    cd = np.asarray(cd, float)
    if mach.ndim != 1 or mach.shape != cd.shape or mach.size < 2:
        raise ValueError("a Mach/Cd table needs two equal-length columns of at least two rows")
    if np.any(np.diff(mach) <= 0):
        raise ValueError("Mach numbers of a Cd table must be strictly increasing")
    if np.any(~np.isfinite(cd)) or np.any(cd <= 0):
        raise ValueError("Cd values must be finite and positive")
    inside = np.clip(_GRID, mach[0], mach[-1])
    if interpolation == "pchip":
        grid = pchip(mach, cd, inside)
    elif interpolation == "linear":
        grid = np.interp(inside, mach, cd)
    else:
        raise ValueError(f"unknown interpolation {interpolation!r} (pchip | linear)")
    return DragCurve(grid, label, cd_alpha2, mach, cd)


def pchip(x: np.ndarray, y: np.ndarray, xq: np.ndarray) -> np.ndarray:
    """Monotone piecewise cubic Hermite interpolation (Fritsch-Carlson), at ``xq`` inside [x[0], x[-1]]: the
    algorithm of scipy.interpolate.PchipInterpolator step for step (its derivatives, end conditions, polynomial
    coefficients and order of evaluation), written out because importing scipy.interpolate costs 0.36 s of every
    command that reads a drag table; tests/test_drag.py holds it to scipy's result bit for bit."""
    x, y, xq = (np.asarray(a, float) for a in (x, y, xq))
    h = np.diff(x)
    m = np.diff(y) / h
    if x.size == 2:
        d = np.array([m[0], m[0]])
    else:
        sm = np.sign(m)
        flat = (sm[1:] != sm[:-1]) | (m[1:] == 0) | (m[:-1] == 0)
        w1, w2 = 2 * h[1:] + h[:-1], h[1:] + 2 * h[:-1]
        with np.errstate(divide="ignore", invalid="ignore"):
            whmean = (w1 / m[:-1] + w2 / m[1:]) / (w1 + w2)
        d = np.zeros_like(y)
        d[1:-1] = np.where(flat, 0.0, 1.0 / np.where(flat, 1.0, whmean))
        d[0] = _pchip_end(h[0], h[1], m[0], m[1])
        d[-1] = _pchip_end(h[-1], h[-2], m[-1], m[-2])
    t = (d[:-1] + d[1:] - 2 * m) / h
    c0, c1, c2, c3 = t / h, (m - d[:-1]) / h - t, d[:-1], y[:-1]
    i = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, x.size - 2)
    s = xq - x[i]
    z = s
    out = c3[i] + c2[i] * z     # scipy's PPoly order: sum of c_k z_k, z the running power of s
    z = z * s
    out = out + c1[i] * z
    z = z * s
    return out + c0[i] * z


def _pchip_end(h0, h1, m0, m1) -> float:
    """PCHIP's end derivative: the three-point estimate, kept shape-preserving (scipy's _edge_case)."""
    d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(d) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(d) > 3 * abs(m0):
        return 3 * m0
    return d


def constant(cd: float, cd_alpha2: float = 0.0) -> DragCurve:
    return DragCurve(np.full_like(_GRID, float(cd)), f"constant Cd {cd:g}", cd_alpha2)


@lru_cache(maxsize=None)
def standard(name: str) -> DragCurve:
    """A BRL/JBM standard drag function at full resolution (see reconstruct/data/drag_*.csv)."""
    name = name.upper()
    if name not in STANDARD_FUNCTIONS:
        raise KeyError(f"unknown drag function {name!r}; known: {', '.join(STANDARD_FUNCTIONS)}")
    mach, cd, src = _read_table(name)
    curve = from_table(mach, cd, label=f"{name} standard", interpolation="pchip")
    return curve


def sectional_density(mass_kg: float, diameter_m: float) -> float:
    """Sectional density in lb/in^2 (the unit a BC is expressed in)."""
    return (mass_kg / LB) / (diameter_m / INCH) ** 2


@dataclass(frozen=True)
class BCBand:
    bc: float            # lb/in^2
    min_velocity: float  # m/s; the band applies at and above this speed


def from_bc(bc: float, function: str, mass_kg: float, diameter_m: float) -> DragCurve:
    i = sectional_density(mass_kg, diameter_m) / bc
    ref = standard(function)
    return DragCurve(ref.grid_cd * i, f"{function.upper()} BC {bc:g}")


def band_form_factor(bands: list[BCBand], sd: float, mach, sound_speed: float = METRO_SOUND_SPEED):
    """Piecewise-constant form factor i(M) = SD / BC_band(V = M * a)."""
    ordered = sorted(bands, key=lambda b: b.min_velocity)
    v = np.asarray(mach, float) * sound_speed
    i = np.full(v.shape, sd / ordered[0].bc)
    for band in ordered[1:]:
        i = np.where(v >= band.min_velocity, sd / band.bc, i)
    return i


def from_bc_bands(bands: list[BCBand], function: str, mass_kg: float, diameter_m: float,
                  sound_speed: float = METRO_SOUND_SPEED, paper_mode: bool = False) -> DragCurve:
    """Cd(M) from Sierra-style velocity bands.

    Correct conversion: Cd(M) = i_band(M) * Cd_function(M) with the bands' own reference function.
    ``paper_mode`` reproduces seed 002, which applied Sierra's G1 bands to the G7 table
    (Cd = SD/BC_G1 * Cd_G7), i.e. treats a G1 number as if it were a G7 one.
    """
    if not bands or min(b.min_velocity for b in bands) > 0:
        raise ValueError("BC bands must include one band starting at 0 velocity")
    sd = sectional_density(mass_kg, diameter_m)
    ref_name = "G7" if paper_mode else function
    i = band_form_factor(bands, sd, _GRID, sound_speed)
    label = ", ".join(f"{b.bc:g}@{b.min_velocity / FT:.0f}fps" for b in sorted(bands, key=lambda b: -b.min_velocity))
    label = f"{function.upper()} BC bands [{label}]" + (" applied to G7 (seed 002 paper mode)" if paper_mode else "")
    return DragCurve(standard(ref_name).grid_cd * i, label)


def g7_form_factor(curve: DragCurve, mach) -> np.ndarray:
    """i7(M) = Cd(M) / Cd_G7(M): the Mach-dependent G7 form factor of any drag curve."""
    return curve.form_factor("G7", mach)


def read_cd_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """A two-column mach,cd CSV with '#' comments and a header row."""
    rows = []
    with open(path, newline="") as fh:
        for rec in csv.reader(line for line in fh if not line.startswith("#")):
            if not rec or not rec[0].strip():
                continue
            try:
                rows.append((float(rec[0]), float(rec[1])))
            except ValueError:
                continue  # header
    arr = np.array(rows)
    return arr[:, 0], arr[:, 1]


def reference_area(diameter_m: float) -> float:
    return math.pi * diameter_m**2 / 4.0
