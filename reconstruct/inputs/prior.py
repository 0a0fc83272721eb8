"""The prior on where the shooter was: the case's ``[prior]`` table (issue 11).

A prior is a density over the shooter's plan position (east, north), per unit plan area, within the admissible set
(the region limits and the muzzle-height band of ``[constraints]``; the muzzle height stays uniform in its band):

* ``uniform-area`` (the default): every admissible square metre is equally likely a priori. Along a measured line of
  fire the plan area in a thin wedge grows with the range, so this prior favours far ranges in proportion to the range.
* ``uniform-range``: every range along the line of fire (and every bearing) equally likely: density per plan area
  proportional to 1/range from the first impact.
* ``map``: a raster CSV ``e_m,n_m,density`` on a complete rectilinear grid (the format of the terrain grid) with
  non-negative relative densities, bilinear between nodes, zero outside the grid: accessible areas (1 inside, 0
  outside), or an acoustic gunshot-location estimate with its uncertainty written out as a density.

The solver's samples are weighted to implement the prior (inverse/weights.py); every output states which prior was
used and how the answer moves under the alternative (prior sensitivity).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from reconstruct.errors import InputError
from reconstruct.inputs.grid import Grid, read_grid_csv

PRIOR_KEYS = {"kind", "file", "note"}
KINDS = ("uniform-area", "uniform-range", "map")
MAP_COLUMNS = ("e_m", "n_m", "density")

MEANING = {
    "uniform-area": "uniform over the admissible plan area (every square metre inside the limits equally likely), "
                    "muzzle height uniform in its band",
    "uniform-range": "uniform in range along the line of fire from the first impact (density per plan area "
                     "proportional to 1/range), muzzle height uniform in its band",
    "map": "the relative density of the prior map {file} per plan area (zero outside its grid), muzzle height "
           "uniform in its band",
}


@dataclass(frozen=True)
class Prior:
    kind: str = "uniform-area"
    grid: Grid | None = None          # the map (kind "map")
    stated: bool = False              # False: the default, the case has no [prior]
    note: str = ""

    def log_density(self, e, n, r) -> np.ndarray:
        """log of the prior density per unit plan area at plan positions (e, n), ``r`` their horizontal distance from
        the first impact (up to a constant; -inf where the prior is zero)."""
        e, n, r = np.broadcast_arrays(np.asarray(e, float), np.asarray(n, float), np.asarray(r, float))
        if self.kind == "uniform-area":
            return np.zeros(e.shape)
        if self.kind == "uniform-range":
            with np.errstate(divide="ignore"):
                return -np.log(np.maximum(r, 1e-9))
        d = self.grid.value(e, n)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(np.isfinite(d) & (d > 0), np.log(np.where(d > 0, d, 1.0)), -np.inf)

    def describe(self) -> str:
        return MEANING[self.kind].format(file=self.grid.path if self.grid is not None else "")

    def to_json(self) -> dict:
        out = {"kind": self.kind, "stated_in_case": self.stated, "meaning": self.describe()}
        if self.grid is not None:
            out["file"] = self.grid.path
        if self.note:
            out["note"] = self.note
        return out

    def alternatives(self) -> list[Prior]:
        """The priors the sensitivity line compares against: the other uniform one (and, for a map, both)."""
        if self.kind == "uniform-area":
            return [Prior("uniform-range")]
        if self.kind == "uniform-range":
            return [Prior("uniform-area")]
        return [Prior("uniform-area"), Prior("uniform-range")]


def parse_prior(t: dict | None, source, base_dir: Path | None, check_keys) -> Prior:
    """The ``[prior]`` table (None: the default)."""
    if t is None:
        return Prior()
    if not isinstance(t, dict):
        raise InputError(source, "prior", "a [prior] table with kind = \"uniform-area\", \"uniform-range\" or \"map\"",
                         t)
    check_keys(t, PRIOR_KEYS, "prior", source)
    kind = t.get("kind", "uniform-area")
    if kind not in KINDS:
        raise InputError(source, "prior.kind", "one of " + ", ".join(f'"{k}"' for k in KINDS), kind)
    note = t.get("note", "")
    if not isinstance(note, str):
        raise InputError(source, "prior.note", "a string", note)
    if kind != "map":
        if "file" in t:
            raise InputError(source, "prior.file", "a file only with kind = \"map\"", t["file"])
        return Prior(kind, stated=True, note=note)
    f = t.get("file")
    if not isinstance(f, str) or not f.strip():
        raise InputError(source, "prior.file", "the path of a prior map CSV (e_m,n_m,density), relative to the case "
                         "file", f)
    p = Path(f)
    if not p.is_absolute() and base_dir is not None:
        p = base_dir / p
    grid = read_grid_csv(p, MAP_COLUMNS, source, "prior.file")
    if not (grid.u >= 0).all():
        raise InputError(str(p), "density", "non-negative relative densities", float(grid.u.min()))
    if not (grid.u > 0).any():
        raise InputError(str(p), "density", "at least one node with a positive density", "all zero")
    return Prior("map", grid=grid, stated=True, note=note)
