"""Point-mass (3-DOF) trajectory: drag along the air-relative velocity, gravity, wind, Coriolis.

State (N, 6): x, y, z, vx, vy, vz in the shot frame (x downrange, y up, z right), SI.
    dv/dt = -(rho S Cd(M) / 2m) |v - w| (v - w) + g - 2 Omega x v
with M = |v - w| / a(h). Seed 001 model B and seed 002 use exactly this (without Coriolis).

This is the one point-mass derivative: the inverse solver's candidates, the diagnosis's extended models
(reconstruct.diagnosis.effects.ExtendedPointMass) and the firing table's perturbed trajectories are all this
:class:`PointMass` with per-trajectory parameters as arrays (drag scale, density and sound-speed scales, a wind
offset, a Mach tilt of the drag curve, Earth's rotation per trajectory). The compiled engine
(point_mass_fast) is the same physics for a constant wind without Coriolis; tests/test_one_derivative.py holds
it against this one.

Also seed 001's 2-D model A in (V, theta) form: state (N, 4) = x, y, V, theta.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from reconstruct.constants import G0, OMEGA_EARTH  # noqa: F401 -- OMEGA_EARTH: re-exported (tests, older imports)
from reconstruct.physics.environment import Environment, earth_rotation_shot_frame  # noqa: F401 -- re-exported
from reconstruct.projectiles.projectile import Projectile
from reconstruct.physics.wind import Wind

CD_TILT_FLOOR = 0.05   # a Mach-tilted drag curve never falls below 5 % of itself, whatever slope a fit tries
MACH_IF_INFINITE = 8.0  # a diverging trial path reads the drag table's top instead of indexing past it


def _per(x, idx):
    """A per-trajectory parameter: an (N,) array read at the rows ``idx``, or one number for all."""
    return x[idx] if np.ndim(x) else x


def _is_one(x) -> bool:
    return np.isscalar(x) and x == 1.0


@dataclass
class PointMass:
    """Derivative function of the 3-DOF point-mass model for a batch: ``model(t, y, idx)``.

    The environment (atmosphere, wind field, gravity, latitude and azimuth of fire) is ``self.env``; give it with
    :meth:`in_environment` or by its parts. Per-trajectory parameters (arrays of shape (N,), or one number):
    ``drag_scale`` (multiplies the drag), ``density_scale`` and ``sound_scale`` (multiply the air's density and
    speed of sound at every height), ``wind_offset`` (N, 3) (a constant wind added to the field),
    ``mach_tilt`` (Cd x max(1 + c1 (M - mach_ref), 0.05)), ``earth_rotation`` (N, 3) (Earth's angular velocity
    in each trajectory's shot frame, instead of the environment's one). ``yaw2``: mean yaw^2 (rad^2) for
    CD = CD0 + CDa2 alpha^2.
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
    yaw2: float = 0.0
    sound_scale: np.ndarray | float = 1.0
    mach_tilt: np.ndarray | None = None
    mach_ref: float = 0.0
    earth_rotation: np.ndarray | None = None
    env: Environment = field(init=False, repr=False)
    omega: np.ndarray = field(init=False, repr=False)

    @classmethod
    def in_environment(cls, projectile: Projectile, env: Environment, **params) -> "PointMass":
        return cls(projectile, env.atmosphere, env.wind, env.gravity, env.latitude, env.azimuth, **params)

    def __post_init__(self):
        self.env = Environment(self.atmosphere, self.wind, self.gravity, self.latitude, self.azimuth)
        self.omega = self.env.omega
        self._k0 = self.projectile.area / (2.0 * self.projectile.mass)
        self._rotating_rows = self.earth_rotation is not None and bool(np.any(self.earth_rotation != 0))

    # ---- the pieces of the derivative (ExtendedPointMass composes them with its rocket and spin terms) ----------
    def air_velocity(self, y, idx):
        return self.env.air_velocity(y, None if self.wind_offset is None else self.wind_offset[idx])

    def air(self, y, idx):
        """(density, speed of sound) along the states, with the per-trajectory scales."""
        rho, a = self.env.air(y[:, 1])
        if not _is_one(self.density_scale):
            rho = rho * _per(self.density_scale, idx)
        if not _is_one(self.sound_scale):
            a = a * _per(self.sound_scale, idx)
        return rho, a

    @staticmethod
    def mach_number(speed, a):
        mach = speed / a
        if not np.isfinite(mach).all():
            mach = np.nan_to_num(mach, nan=0.0, posinf=MACH_IF_INFINITE)
        return mach

    def drag_coefficient(self, mach, idx):
        cd = self.projectile.drag.cd(mach, self.yaw2 if self.yaw2 else None)
        if self.mach_tilt is not None:
            cd = cd * np.maximum(1.0 + self.mach_tilt[idx] * (mach - self.mach_ref), CD_TILT_FLOOR)
        return cd

    def drag_factor(self, rho, cd, speed, idx):
        """k in a_drag = -k (v - w): rho S Cd |v - w| / 2m, times the drag scale."""
        k = self._k0 * rho * cd * speed
        if not _is_one(self.drag_scale):
            k = k * _per(self.drag_scale, idx)
        return k

    def derivative(self, y, idx, k, u):
        """dy/dt from the drag factor k (n,) and the air-relative velocity u: drag, gravity, Coriolis."""
        d = np.empty_like(y)
        d[:, 0:3] = y[:, 3:6]
        d[:, 3:6] = -k[:, None] * u
        d[:, 4] -= self.env.gravity
        if self.earth_rotation is not None:
            if self._rotating_rows:
                d[:, 3:6] -= 2.0 * np.cross(self.earth_rotation[idx], y[:, 3:6])
        elif self.env.coriolis:
            d[:, 3:6] -= 2.0 * np.cross(self.omega, y[:, 3:6])
        return d

    def drag_terms(self, y, idx):
        """(u = v - wind, |u|, density, Mach, Cd) along the states ``y`` of the trajectories ``idx``."""
        u = self.air_velocity(y, idx)
        speed = np.sqrt(u[:, 0] ** 2 + u[:, 1] ** 2 + u[:, 2] ** 2)
        rho, a = self.air(y, idx)
        mach = self.mach_number(speed, a)
        return u, speed, rho, mach, self.drag_coefficient(mach, idx)

    def __call__(self, t, y, idx):
        u, speed, rho, _, cd = self.drag_terms(y, idx)
        return self.derivative(y, idx, self.drag_factor(rho, cd, speed, idx), u)

    def mach(self, y, idx):
        """Mach number of the states (for outputs; the speed summed as the recorded outputs always were)."""
        u = self.air_velocity(y, idx)
        _, a = self.air(y, idx)
        return np.sqrt(np.einsum("ij,ij->i", u, u)) / a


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
