"""An independent forward model for checking `reconstruct solve` (issue 11, item 5).

Shares no code with `reconstruct` (do not import it here): its own point-mass derivative, its own ICAO troposphere,
its own reading of the G7 table, and scipy's DOP853 at rtol = atol = 1e-10 with an event on the target surface.
The G7 table is physical data (BRL/JBM tabulation); it is read from /work/shared/reference/drag_G7.csv (which names
its source) with the csv module here, falling back to the project's copy (identical, point for point).

Physics, from first principles, in the scene frame ENU (east, north, up), metres, seconds:

    dr/dt = v
    dv/dt = -(rho(h) S Cd(M) / (2 m)) |v| v + (0, 0, -g),      g = 9.80665 m/s^2, S = pi d^2 / 4,
    M = |v| / a(h),  Cd(M) = i Cd_G7(M),  i = SD / BC,  SD = (m / 1 lb) / (d / 1 in)^2 (lb/in^2).

Calm air, flat Earth, no Coriolis: the path stays in the vertical plane of the azimuth of fire. The height h used
in the atmosphere is the ENU up coordinate (the scene origin at sea level, as a case without [atmosphere]).

ICAO standard atmosphere, troposphere (h < 11 km), geometric height used as geopotential (they differ by h^2 / r_E,
1.6 mm at 100 m, far below anything that matters here):
    T = 288.15 - 0.0065 h,  p = 101325 (T / 288.15)^(g / (R L)),  rho = p / (R T),  a = sqrt(gamma R T),
    R = 287.05287 J/(kg K), gamma = 1.4, L = 0.0065 K/m.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq

G = 9.80665              # m/s^2, standard gravity
R_AIR = 287.05287        # J/(kg K), ICAO specific gas constant of dry air
GAMMA = 1.4
T0 = 288.15              # K
P0 = 101325.0            # Pa
LAPSE = 0.0065           # K/m, troposphere
BARO_EXP = G / (R_AIR * LAPSE)

LB = 0.45359237          # kg
INCH = 0.0254            # m
GRAIN = LB / 7000.0      # kg

RTOL = ATOL = 1e-10

_TABLE_PATHS = (Path("/work/shared/reference/drag_G7.csv"),
                Path(__file__).resolve().parent.parent / "reconstruct" / "data" / "drag_G7.csv")


# ---------------------------------------------------------------------------------------------------------------
# atmosphere and drag
# ---------------------------------------------------------------------------------------------------------------
def icao(h: float) -> tuple[float, float]:
    """(density kg/m^3, speed of sound m/s) at height h m in the ICAO troposphere."""
    T = T0 - LAPSE * h
    p = P0 * (T / T0) ** BARO_EXP
    return p / (R_AIR * T), math.sqrt(GAMMA * R_AIR * T)


def read_g7_table() -> tuple[np.ndarray, np.ndarray, str]:
    """(mach, cd, path) of the G7 standard drag function; '#' lines are comments, the first data row the header."""
    for path in _TABLE_PATHS:
        if path.is_file():
            rows = []
            with open(path, newline="") as fh:
                for rec in csv.reader(line for line in fh if not line.lstrip().startswith("#")):
                    if len(rec) < 2:
                        continue
                    try:
                        rows.append((float(rec[0]), float(rec[1])))
                    except ValueError:
                        continue   # the header "mach,cd"
            arr = np.array(rows)
            return arr[:, 0], arr[:, 1], str(path)
    raise FileNotFoundError("no G7 drag table in " + ", ".join(map(str, _TABLE_PATHS)))


_MACH, _CD, G7_SOURCE = read_g7_table()
# Monotone cubic through the tabulated points (no overshoot at the transonic rise); constant beyond the table.
_G7 = PchipInterpolator(_MACH, _CD)


def cd_g7(mach: float) -> float:
    return float(_G7(min(max(mach, _MACH[0]), _MACH[-1])))


@dataclass(frozen=True)
class Bullet:
    mass_kg: float
    diameter_m: float
    bc_g7: float          # lb/in^2

    @property
    def form_factor(self) -> float:
        sd = (self.mass_kg / LB) / (self.diameter_m / INCH) ** 2
        return sd / self.bc_g7

    @property
    def area_m2(self) -> float:
        return math.pi * self.diameter_m ** 2 / 4.0


# The benchmark bullet of the calibration (bullets_db/litz-308-175-smk-g7.toml: 175 gr, 0.308 in, G7 0.243).
SMK_308_175 = Bullet(175 * GRAIN, 0.308 * INCH, 0.243)


def derivative(bullet: Bullet, drag: bool = True, gravity: float = G):
    """f(t, y) for y = (e, n, u, ve, vn, vu)."""
    c = bullet.area_m2 * bullet.form_factor / (2.0 * bullet.mass_kg)

    def f(t, y):
        ve, vn, vu = y[3], y[4], y[5]
        if drag:
            speed = math.sqrt(ve * ve + vn * vn + vu * vu)
            rho, a = icao(y[2])
            k = c * rho * cd_g7(speed / a) * speed
        else:
            k = 0.0
        return [ve, vn, vu, -k * ve, -k * vn, -k * vu - gravity]
    return f


# ---------------------------------------------------------------------------------------------------------------
# targets and flights
# ---------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Plane:
    """A target surface: the points x with (x - point) . normal = 0; ``normal`` points toward the side the bullet
    comes from (a wall facing the shooter: horizontal, toward the shooter; the ground: up)."""
    point: tuple
    normal: tuple
    kind: str = "wall"


def ground(height: float = 0.0) -> Plane:
    return Plane((0.0, 0.0, height), (0.0, 0.0, 1.0), "ground")


def wall_facing(point, muzzle) -> Plane:
    """The vertical plane through ``point`` facing the muzzle (normal horizontal, toward the muzzle)."""
    d = np.asarray(muzzle, float)[:2] - np.asarray(point, float)[:2]
    d /= np.linalg.norm(d)
    return Plane(tuple(map(float, point)), (float(d[0]), float(d[1]), 0.0), "wall")


@dataclass
class Impact:
    kind: str                 # which surface was struck: the target's kind, or "ground" when it came first
    position: np.ndarray      # ENU m
    velocity: np.ndarray      # ENU m/s
    time: float               # s
    apex_u: float             # highest ENU up of the path (the muzzle's if it never climbs)

    @property
    def speed(self) -> float:
        return float(np.linalg.norm(self.velocity))

    @property
    def azimuth(self) -> float:
        """Azimuth of travel at the impact, rad, clockwise from north, [0, 2 pi)."""
        return math.atan2(self.velocity[0], self.velocity[1]) % (2 * math.pi)

    @property
    def path_angle(self) -> float:
        """Angle of travel above the horizontal at the impact, rad (negative: descending)."""
        v = self.velocity
        return math.atan2(v[2], math.hypot(v[0], v[1]))


def launch_velocity(mv: float, qe: float, azimuth: float) -> np.ndarray:
    return mv * np.array([math.cos(qe) * math.sin(azimuth), math.cos(qe) * math.cos(azimuth), math.sin(qe)])


def fly(muzzle_enu, mv: float, qe: float, azimuth: float, bullet: Bullet, target: Plane, *,
        ground_height: float | None = 0.0, drag: bool = True, gravity: float = G, t_max: float = 60.0) -> Impact:
    """Fire from ``muzzle_enu`` (m) at speed ``mv`` (m/s), quadrant elevation ``qe`` and azimuth ``azimuth``
    (rad, clockwise from north) and stop where the path crosses ``target`` from its front side. With a wall target
    and ``ground_height`` not None, a path that meets that ground first stops there (kind "ground")."""
    p0 = np.asarray(muzzle_enu, float)
    tp, tn = np.asarray(target.point, float), np.asarray(target.normal, float)

    def hit_target(t, y):
        return (y[0] - tp[0]) * tn[0] + (y[1] - tp[1]) * tn[1] + (y[2] - tp[2]) * tn[2]
    hit_target.terminal, hit_target.direction = True, -1

    def apex(t, y):
        return y[5]
    apex.direction = -1

    events = [hit_target, apex]
    if ground_height is not None and target.kind != "ground":
        def hit_ground(t, y):
            return y[2] - ground_height
        hit_ground.terminal, hit_ground.direction = True, -1
        events.append(hit_ground)
    y0 = np.r_[p0, launch_velocity(mv, qe, azimuth)]
    sol = solve_ivp(derivative(bullet, drag, gravity), (0.0, t_max), y0, method="DOP853", rtol=RTOL, atol=ATOL,
                    events=events)
    apex_u = float(sol.y_events[1][0][2]) if len(sol.t_events[1]) else float(p0[2])
    for j, kind in ((0, target.kind), (2, "ground")):
        if j < len(events) and len(sol.t_events[j]):
            y = sol.y_events[j][0]
            return Impact(kind, y[:3].copy(), y[3:].copy(), float(sol.t_events[j][0]), apex_u)
    raise RuntimeError(f"no impact within {t_max} s (status {sol.status}: {sol.message})")


def bearing(src, dst) -> float:
    """Azimuth (rad, clockwise from north) of the horizontal direction src -> dst."""
    return math.atan2(dst[0] - src[0], dst[1] - src[1]) % (2 * math.pi)


def aim(muzzle_enu, impact_enu, mv: float, bullet: Bullet, kind: str = "wall", *, ground_height: float = 0.0,
        xtol: float = 1e-13) -> tuple[float, float, Impact]:
    """(QE, azimuth, impact): the lower (direct-fire) QE whose path strikes ``impact_enu``.

    ``kind`` "wall": the vertical plane through the point facing the muzzle; "ground": the point lies on the ground
    (its up coordinate is the ground height) and the path must come down onto it. Calm air keeps the path in the
    vertical plane of fire, so the azimuth is the bearing muzzle -> impact and only QE is searched (Brent, bracket
    from the straight line minus 6 deg to plus 12 deg, on which the miss is monotone for these ranges).
    """
    m = np.asarray(muzzle_enu, float)
    p = np.asarray(impact_enu, float)
    az = bearing(m, p)
    R = math.hypot(*(p[:2] - m[:2]))
    los = math.atan2(p[2] - m[2], R)
    if kind == "wall":
        target = wall_facing(p, m)

        def miss(qe):   # height above the point where the path crosses the wall (the ground ignored while aiming)
            return fly(m, mv, qe, az, bullet, target, ground_height=None).position[2] - p[2]
    elif kind == "ground":
        target = ground(ground_height)

        def miss(qe):   # how far beyond the point the path comes down
            return math.hypot(*(fly(m, mv, qe, az, bullet, target).position[:2] - m[:2])) - R
    else:
        raise ValueError(f"kind must be 'wall' or 'ground', not {kind!r}")
    qe = brentq(miss, los - math.radians(6.0), los + math.radians(12.0), xtol=xtol, rtol=1e-15, maxiter=200)
    hit = fly(m, mv, qe, az, bullet, target, ground_height=ground_height)
    return qe, az, hit
