"""Point-mass (3-DOF) trajectory: drag along the air-relative velocity, gravity, wind, Coriolis.

State (N, 6): x, y, z, vx, vy, vz in the shot frame (x downrange, y up, z right), SI.
    dv/dt = -(rho S Cd(M) / 2m) |v - w| (v - w) + g - 2 Omega x v
with M = |v - w| / a(h). Seed 001 model B and seed 002 use exactly this (without Coriolis).

Also seed 001's 2-D model A in (V, theta) form: state (N, 4) = x, y, V, theta.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from reconstruct.constants import G0, OMEGA_EARTH
from reconstruct.projectiles.projectile import Projectile
from reconstruct.physics.wind import ConstantWind, Wind



def earth_rotation_shot_frame(latitude: float, azimuth: float) -> np.ndarray:
    """Earth's angular velocity in the shot frame for a shot fired at ``azimuth`` (rad, from north)."""
    c = math.cos(latitude)
    return OMEGA_EARTH * np.array([c * math.cos(azimuth), math.sin(latitude), -c * math.sin(azimuth)])


@dataclass
class PointMass:
    """Derivative function of the 3-DOF point-mass model for a batch.

    Per-trajectory arrays (shape (N,)) are allowed for ``drag_scale`` and ``density_scale``
    and for the constant wind ``wind_offset`` (N, 3): the inverse solver and the diagnosis
    perturb them trajectory by trajectory.
    """

    projectile: Projectile
    atmosphere: object
    wind: Wind | None = None
    gravity: float = G0
    latitude: float | None = None   # rad
    azimuth: float = 0.0            # rad, direction of fire from north
    drag_scale: np.ndarray | float = 1.0
    density_scale: np.ndarray | float = 1.0
    wind_offset: np.ndarray | None = None
    yaw2: float = 0.0               # mean yaw^2 (rad^2) for CD = CD0 + CDa2 alpha^2
    omega: np.ndarray = field(init=False)

    def __post_init__(self):
        self.omega = (earth_rotation_shot_frame(self.latitude, self.azimuth)
                      if self.latitude is not None else np.zeros(3))
        self._k0 = self.projectile.area / (2.0 * self.projectile.mass)
        self._calm = self.wind is None or (isinstance(self.wind, ConstantWind) and self.wind.is_calm)

    def air_velocity(self, y, idx):
        u = y[:, 3:6].copy()
        if not self._calm:
            u -= self.wind.velocity(y[:, 0:3])
        if self.wind_offset is not None:
            u -= self.wind_offset[idx]
        return u

    def mach(self, y, idx):
        u = self.air_velocity(y, idx)
        _, a = self.atmosphere.density_and_sound_speed(self.atmosphere.altitude_m + y[:, 1])
        return np.sqrt(np.einsum("ij,ij->i", u, u)) / a

    def __call__(self, t, y, idx):
        u = self.air_velocity(y, idx)
        speed = np.sqrt(u[:, 0] ** 2 + u[:, 1] ** 2 + u[:, 2] ** 2)
        rho, a = self.atmosphere.density_and_sound_speed(self.atmosphere.altitude_m + y[:, 1])
        cd = self.projectile.drag.cd(speed / a, self.yaw2 if self.yaw2 else None)
        k = self._k0 * rho * cd * speed
        if not np.isscalar(self.drag_scale) or self.drag_scale != 1.0:
            k = k * (self.drag_scale[idx] if np.ndim(self.drag_scale) else self.drag_scale)
        if not np.isscalar(self.density_scale) or self.density_scale != 1.0:
            k = k * (self.density_scale[idx] if np.ndim(self.density_scale) else self.density_scale)
        d = np.empty_like(y)
        d[:, 0:3] = y[:, 3:6]
        d[:, 3:6] = -k[:, None] * u
        d[:, 4] -= self.gravity
        if self.latitude is not None:
            d[:, 3:6] -= 2.0 * np.cross(self.omega, y[:, 3:6])
        return d


@dataclass
class PointMass2D:
    """Seed 001 model A: planar motion in (V, theta), no wind.

    dV/dt = -D/m - g sin(theta), dtheta/dt = -g cos(theta)/V, dx/dt = V cos(theta), dy/dt = V sin(theta)
    State (N, 4): x, y, V, theta.
    """

    projectile: Projectile
    atmosphere: object
    gravity: float = G0

    def __post_init__(self):
        self._k0 = self.projectile.area / (2.0 * self.projectile.mass)

    def __call__(self, t, y, idx):
        V, th = y[:, 2], y[:, 3]
        rho, a = self.atmosphere.density_and_sound_speed(self.atmosphere.altitude_m + y[:, 1])
        cd = self.projectile.drag.cd(V / a)
        d = np.empty_like(y)
        d[:, 0] = V * np.cos(th)
        d[:, 1] = V * np.sin(th)
        d[:, 2] = -self._k0 * rho * cd * V * V - self.gravity * np.sin(th)
        d[:, 3] = -self.gravity * np.cos(th) / V
        return d
