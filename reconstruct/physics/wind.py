"""Wind fields in the shot frame (x downrange, y up, z right), in m/s.

``tail`` blows downrange (+x), ``vertical`` upward (+y), ``cross`` toward +z (from the left).
A layered wind is piecewise constant by downrange distance or by height above the muzzle.

These are wind *fields* the solvers fly through (via reconstruct.physics.environment.Environment). A case's stated
wind with its uncertainty, which the inverse solver samples, is a different thing: reconstruct.inputs.scene.WindPrior.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class Wind:
    def velocity(self, pos: np.ndarray) -> np.ndarray:
        """Wind vector (n, 3) at positions ``pos`` (n, 3) in the shot frame."""
        raise NotImplementedError

    def describe(self) -> str:
        raise NotImplementedError


@dataclass(frozen=True)
class ConstantWind(Wind):
    tail: float = 0.0
    vertical: float = 0.0
    cross: float = 0.0

    def velocity(self, pos):
        out = np.empty((pos.shape[0], 3))
        out[:, 0] = self.tail
        out[:, 1] = self.vertical
        out[:, 2] = self.cross
        return out

    @property
    def is_calm(self) -> bool:
        return self.tail == 0 and self.vertical == 0 and self.cross == 0

    def describe(self):
        if self.is_calm:
            return "no wind"
        return f"constant wind tail {self.tail:.2f} m/s, cross {self.cross:.2f} m/s, vertical {self.vertical:.2f} m/s"


@dataclass(frozen=True)
class LayeredWind(Wind):
    """Layers by ``by`` ("range" or "height"): layer j applies from starts[j] (m) to starts[j+1]."""

    by: str
    starts: tuple
    vectors: tuple  # ((tail, vertical, cross), ...)

    def __post_init__(self):
        if self.by not in ("range", "height"):
            raise ValueError("layered wind is by 'range' or 'height'")
        if list(self.starts) != sorted(self.starts) or len(self.starts) != len(self.vectors):
            raise ValueError("wind layers need increasing starts, one vector each")

    def velocity(self, pos):
        coord = pos[:, 0] if self.by == "range" else pos[:, 1]
        j = np.clip(np.searchsorted(np.asarray(self.starts), coord, side="right") - 1, 0, len(self.starts) - 1)
        return np.asarray(self.vectors, float)[j]

    def describe(self):
        return f"{len(self.starts)} wind layers by {self.by}"


def from_speed_direction(speed: float, from_deg: float, azimuth_of_fire_deg: float) -> ConstantWind:
    """A meteorological wind (speed, direction it blows FROM, clockwise from north) in the shot frame."""
    to_dir = math.radians(from_deg + 180.0 - azimuth_of_fire_deg)  # direction it blows toward, relative to fire
    return ConstantWind(tail=speed * math.cos(to_dir), vertical=0.0, cross=speed * math.sin(to_dir))


@dataclass(frozen=True)
class ProfileWind(Wind):
    """A wind measured against height (radiosonde): linear in height between levels, held beyond the ends.

    ``heights`` are metres above the muzzle; vectors are in the shot frame (tail, vertical, cross).
    """

    heights: tuple
    vectors: tuple

    def velocity(self, pos):
        h = np.asarray(self.heights, float)
        v = np.asarray(self.vectors, float)
        out = np.empty((pos.shape[0], 3))
        for c in range(3):
            out[:, c] = np.interp(pos[:, 1], h, v[:, c])
        return out

    def describe(self):
        return f"measured wind profile ({len(self.heights)} levels)"


def from_profile(height_asl, speed, from_deg, azimuth_of_fire_rad: float, station_altitude: float) -> ProfileWind:
    """Radiosonde wind (speed, direction it blows FROM, clockwise from north) as a shot-frame profile."""
    az = math.degrees(azimuth_of_fire_rad)
    vecs = []
    for s, d in zip(speed, from_deg, strict=True):
        w = from_speed_direction(float(s), float(d), az)
        vecs.append((w.tail, 0.0, w.cross))
    return ProfileWind(tuple(float(h) - station_altitude for h in height_asl), tuple(vecs))
