"""The projectile: mass, geometry and drag. Its 6-DOF coefficients (aero.py) and a rocket's motor (rocket.py) are
looked up from its bullets_db entry by id."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from reconstruct.physics.drag import DragCurve, reference_area, sectional_density
from dataclasses import replace


@dataclass(frozen=True)
class Projectile:
    name: str
    mass: float              # kg
    diameter: float          # m
    drag: DragCurve
    length: float | None = None   # m
    twist: float | None = None    # m per turn; negative = left-hand
    bc: float | None = None       # lb/in^2 as published (single value), for display
    drag_function: str | None = None
    bc_bands: tuple = ()          # tuple[BCBand, ...] as published
    id: str | None = None
    calibre: str | None = None
    sources: tuple = field(default=(), compare=False)
    notes: str = ""

    @property
    def area(self) -> float:
        return reference_area(self.diameter)

    @property
    def sectional_density(self) -> float:
        """lb/in^2"""
        return sectional_density(self.mass, self.diameter)

    def with_drag(self, drag: DragCurve) -> "Projectile":
        return replace(self, drag=drag)

    def spin_rate(self, muzzle_velocity: float) -> float:
        """Initial spin p0 = 2 pi V0 / twist (rad/s), sign = handedness."""
        if not self.twist:
            return 0.0
        return 2.0 * math.pi * muzzle_velocity / self.twist
