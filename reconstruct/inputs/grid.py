"""Rectilinear grids over the scene's plan (east, north) read from CSV: the terrain and the prior map.

One line per grid node ``e_m,n_m,<value>`` after a header, in any order; the nodes form a complete rectilinear grid
(every distinct E with every distinct N exactly once, at least 2 x 2); lines starting with ``#`` and blank lines are
skipped. Values are bilinear between nodes and NaN outside the grid.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from reconstruct.errors import InputError

# how the header's value column is described in error messages
COLUMN_MEANING = {"u_m": "east, north, height in metres, scene frame",
                  "density": "east and north in metres, scene frame, and a relative prior density"}


@dataclass
class Grid:
    """Values ``u`` (nE, nN) at the nodes of the grid ``e`` x ``n`` (increasing, metres, scene frame)."""
    e: np.ndarray
    n: np.ndarray
    u: np.ndarray
    path: str = ""

    def value(self, E, N):
        """Bilinear value at (E, N); NaN outside the grid."""
        E = np.asarray(E, float)
        N = np.asarray(N, float)
        ge, gn = self.e, self.n
        inside = (E >= ge[0]) & (E <= ge[-1]) & (N >= gn[0]) & (N <= gn[-1])
        Ec = np.clip(np.nan_to_num(E, nan=ge[0]), ge[0], ge[-1])
        Nc = np.clip(np.nan_to_num(N, nan=gn[0]), gn[0], gn[-1])
        i = np.clip(np.searchsorted(ge, Ec, side="right") - 1, 0, ge.size - 2)
        j = np.clip(np.searchsorted(gn, Nc, side="right") - 1, 0, gn.size - 2)
        fx = (Ec - ge[i]) / (ge[i + 1] - ge[i])
        fy = (Nc - gn[j]) / (gn[j + 1] - gn[j])
        u = self.u
        h = ((1 - fx) * (1 - fy) * u[i, j] + fx * (1 - fy) * u[i + 1, j] + (1 - fx) * fy * u[i, j + 1]
             + fx * fy * u[i + 1, j + 1])
        return np.where(inside, h, np.nan)

    @property
    def spacing(self) -> float:
        return float(min(np.diff(self.e).min(), np.diff(self.n).min()))


def read_grid_csv(path, columns: tuple[str, str, str], source=None, field_name="file", cls=Grid):
    """Read a grid CSV with the header ``columns`` (e.g. ``("e_m", "n_m", "u_m")``) into ``cls(e, n, u, path)``."""
    path = Path(path)
    head = ",".join(columns)
    meaning = COLUMN_MEANING.get(columns[2], "")
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        what = "terrain" if columns[2] == "u_m" else "grid"
        raise InputError(source, field_name, f"an existing {what} CSV file ({head})", str(path)) from None
    except (IsADirectoryError, UnicodeDecodeError, PermissionError) as exc:
        raise InputError(str(path), "(file)", f"a readable UTF-8 CSV file ({type(exc).__name__})", None) from None
    rows = []
    header = None
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        if not row or not "".join(row).strip() or row[0].lstrip().startswith("#"):
            continue
        if header is None:
            header = tuple(c.strip() for c in row)
            if header != tuple(columns):
                raise InputError(str(path), f"line {lineno}", f"the header {head} ({meaning})", ",".join(row))
            continue
        if len(row) != 3:
            raise InputError(str(path), f"line {lineno}", f"three numbers {head}", ",".join(row))
        try:
            vals = [float(c) for c in row]
        except ValueError:
            raise InputError(str(path), f"line {lineno}", f"three numbers {head}", ",".join(row)) from None
        if not all(math.isfinite(v) for v in vals):
            raise InputError(str(path), f"line {lineno}", "finite numbers", ",".join(row))
        rows.append(vals)
    if header is None or not rows:
        raise InputError(str(path), "(file)", f"a header {head} and one line per grid node", "empty")
    a = np.array(rows)
    ge, gn = np.unique(a[:, 0]), np.unique(a[:, 1])
    if ge.size < 2 or gn.size < 2:
        raise InputError(str(path), "(file)", "a grid with at least two distinct E and two distinct N values",
                         f"{ge.size} x {gn.size}")
    if a.shape[0] != ge.size * gn.size:
        raise InputError(str(path), "(file)", f"a complete rectilinear grid: {ge.size} E values x {gn.size} N values "
                         f"= {ge.size * gn.size} nodes, each once", f"{a.shape[0]} lines")
    i = np.searchsorted(ge, a[:, 0])
    j = np.searchsorted(gn, a[:, 1])
    u = np.full((ge.size, gn.size), np.nan)
    seen = np.zeros((ge.size, gn.size), bool)
    for k in range(a.shape[0]):
        if seen[i[k], j[k]]:
            raise InputError(str(path), "(file)", "each grid node once", f"E {a[k, 0]:g}, N {a[k, 1]:g} twice")
        seen[i[k], j[k]] = True
        u[i[k], j[k]] = a[k, 2]
    return cls(ge, gn, u, str(path))
