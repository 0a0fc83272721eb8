"""Flat-fire approximation (seed 002): |v| is replaced by the downrange component vx.

Numerical form (state as point-mass, (N, 6)):
    dvx/dt = -k vx (vx - wx),  dvy/dt = -k vx (vy - wy) - g,  dvz/dt = -k vx (vz - wz)
with k = rho S Cd(M) / 2m, M = vx / a. Seed 002 prints dVy/dt = -C'D Vx Vy without gravity;
that is a typo (a flat-fire trajectory must still fall), and we keep -g.

Analytic form for constant Cd and constant density (McCoy ch. 5, seed 002), with r = vx0/vx = e^{kX}:
    t = X (r - 1) / (vx0 ln r)
    tan(phi) = tan(phi0) - (g t / vx0) (1 + r) / 2
    Y = X tan(phi0) - (g t^2 / 2) [1/2 + 1/(r - 1) - ln(r) / (r - 1)^2]
    Z = Wz (t - X / vx0)          (crosswind lag, Didion)
Seed 002 prints the t formula as "X (r-1)/vx0 . ln(r)" (the log belongs in the denominator) and
runs the Y formula into the tan(phi) line; both are corrected here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reconstruct.projectiles.projectile import Projectile
from reconstruct.physics.wind import Wind
from reconstruct.flight.solvers.point_mass import G0


@dataclass
class FlatFire:
    projectile: Projectile
    atmosphere: object
    wind: Wind | None = None
    gravity: float = G0

    def __post_init__(self):
        self._k0 = self.projectile.area / (2.0 * self.projectile.mass)

    def __call__(self, t, y, idx):
        w = self.wind.velocity(y[:, 0:3]) if self.wind is not None else np.zeros((y.shape[0], 3))
        u = y[:, 3:6] - w
        rho, a = self.atmosphere.density_and_sound_speed(self.atmosphere.altitude_m + y[:, 1])
        vx = y[:, 3]
        cd = self.projectile.drag.cd(np.abs(u[:, 0]) / a)
        k = self._k0 * rho * cd * vx
        d = np.empty_like(y)
        d[:, 0:3] = y[:, 3:6]
        d[:, 3:6] = -k[:, None] * u
        d[:, 4] -= self.gravity
        return d


@dataclass(frozen=True)
class FlatFireAnalytic:
    """Closed-form flat fire with constant k = rho S Cd / 2m."""

    k: float              # 1/m
    vx0: float            # m/s
    tan_phi0: float
    gravity: float = G0
    crosswind: float = 0.0

    @classmethod
    def for_shot(cls, projectile: Projectile, density: float, cd: float, muzzle_velocity: float,
                 elevation: float, gravity: float = G0, crosswind: float = 0.0):
        k = density * projectile.area * cd / (2.0 * projectile.mass)
        return cls(k, muzzle_velocity * np.cos(elevation), np.tan(elevation), gravity, crosswind)

    def at(self, X):
        """(t, y, z, vx, tan_phi) at downrange distance X (array)."""
        X = np.asarray(X, float)
        kx = self.k * X
        r = np.exp(kx)
        with np.errstate(invalid="ignore", divide="ignore"):
            # (r-1)/ln r -> 1 as X -> 0; expm1 keeps precision at short range
            lag_ratio = np.where(kx > 1e-12, np.expm1(kx) / np.where(kx > 0, kx, 1.0), 1.0 + kx / 2)
            t = X * lag_ratio / self.vx0
            rm1 = np.expm1(kx)
            bracket = np.where(kx > 1e-5, 0.5 + 1.0 / rm1 - kx / rm1**2, 1.0 - kx / 3.0)
        y = X * self.tan_phi0 - 0.5 * self.gravity * t**2 * bracket
        tan_phi = self.tan_phi0 - self.gravity * t / self.vx0 * 0.5 * (1.0 + r)
        z = self.crosswind * (t - X / self.vx0)
        return t, y, z, self.vx0 / r, tan_phi

    def level_range(self) -> float:
        """Downrange distance where the path returns to the muzzle's height."""
        from scipy.optimize import brentq  # deferred: heavy (scipy)
        if self.tan_phi0 <= 0:
            return 0.0
        hi = 1.0
        while self.at(hi)[1] > 0:
            hi *= 2.0
            if hi > 1e7:
                raise ValueError("flat-fire path never returns to muzzle height")
        return brentq(lambda x: float(self.at(x)[1]), hi / 2 if hi > 1 else 1e-9, hi, xtol=1e-9)
