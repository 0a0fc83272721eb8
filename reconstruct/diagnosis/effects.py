"""The catalogue of named model extensions: the causes a diagnosis may name.

Each effect is a parameterised extension of the nominal point-mass model (or of the point-mass rocket proxy
for seed 000's factors) with physical bounds, the signature it leaves in the residuals, and a sentence that
names the cause in an expert's words. The names are a fixed vocabulary (listed in docs/diagnose.md).

The extended model is one derivative function for a batch, :class:`ExtendedPointMass`, whose per-trajectory
arrays (held in a :class:`Setup`) the effects set: drag and density scales, a Mach tilt of the drag curve, a
mass scale, a constant wind offset, an earth rotation vector (Coriolis at a fitted latitude), a lateral
spin-drift acceleration (the yaw-of-repose law a = A g cos(phi) (V0/V) r(M) exp(-t/30 s), r(M) the Mach
shape of CL_alpha/CM_alpha), and for a rocket the thrust, lift and drag factors. Launch-side
effects change the initial state (muzzle velocity, elevation, azimuth); observation-side effects change how
the measured numbers are read (a clock offset, a length or speed unit slip in the CSV).

Rocket factors (thrust_factor, lift_factor, drag_factor_vs_elevation) apply where the session's projectile
has a [motor]. They are fitted on the point-mass rocket proxy (thrust along the air-relative velocity, mass
burnt at a constant rate, a boost-phase lift normal to the path, drag factor K applied after burn-out), not on
the 6-DOF rocket of issue 3: the factors are therefore "proxy factors", comparable in kind, not in value, to
seed 000's Table 5.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from reconstruct.constants import DEG, G0, MOA, MRAD, NATO_MIL, OMEGA_EARTH
from reconstruct.units import FT, GRAIN, INCH, YARD
from reconstruct.physics.motor import Motor
from reconstruct.physics.wind import LayeredWind
from reconstruct.physics.atmosphere import StationAtmosphere
from reconstruct.projectiles.bullets import load
from reconstruct.flight.integrate import integrate
from reconstruct.flight.solvers.point_mass import PointMass
from reconstruct.physics.wind import ConstantWind as CW
from reconstruct.projectiles.bullets import projectile_from_table
from reconstruct.physics.atmosphere import StandardAtmosphere
from reconstruct.flight.integrate import Event
from reconstruct.physics import aero
from reconstruct.physics.drag import from_table
from reconstruct.physics.drag import GRID_STEP, DragCurve
from dataclasses import replace as _replace
from reconstruct.physics import aero as _aero
from reconstruct.flight.solvers.mpm import ModifiedPointMass

GRAM = 1e-3
SPIN_DECAY_S = 30.0   # e-folding time of the spin in the spin-drift law (small arms: 20-40 s)

_RATIO = None


def lift_moment_ratio(mach) -> np.ndarray:
    """CL_alpha / CM_alpha against Mach for a generic spitzer boat-tail bullet (McCoy's .308 168 gr set).

    The yaw-of-repose lift is a = Ix p g cos(phi) CL_alpha / (m d V CM_alpha): the ratio falls by a factor ~2.5
    from Mach 2.5 to Mach 0.9, which a spin-drift law must carry to fit a long, slowing flight.
    """
    global _RATIO
    if _RATIO is None:
        a = aero.mccoy_308_168()
        m = np.linspace(0.3, 4.0, 371)
        _RATIO = (m, a.coeff("CL_alpha", m) / a.coeff("CM_alpha0", m))
    return np.interp(mach, *_RATIO)


# ------------------------------------------------------------------------------------------------
# the batch: per-trajectory arrays
# ------------------------------------------------------------------------------------------------
@dataclass
class Setup:
    """Per-trajectory parameters of a batch of n trajectories (configs x shots)."""

    n: int
    shot: np.ndarray          # (n,) shot index
    config: np.ndarray        # (n,) config index
    mv: np.ndarray            # muzzle velocity (m/s)
    qe: np.ndarray            # quadrant elevation (rad)
    qe_told: np.ndarray       # as the session states it (for elevation-dependent factors)
    az_bias: np.ndarray       # lateral launch angle (rad, + = right)
    azimuth: np.ndarray       # azimuth of fire (rad from north), for Coriolis
    drag: np.ndarray
    density: np.ndarray
    mach_c1: np.ndarray       # Cd x (1 + c1 (M - mach_ref))
    mach_ref: float
    inv_mass: np.ndarray      # 1 / mass scale
    wind_off: np.ndarray      # (n, 3) tail, vertical, cross
    lat: np.ndarray           # latitude (rad), NaN = no earth rotation
    spin_a: np.ndarray        # spin-drift acceleration at the muzzle over g (yaw-of-repose lift law)
    thrust_f: np.ndarray
    lift_f: np.ndarray
    drag_k: np.ndarray        # rocket: after burn-out; others: whole flight
    t_shift: np.ndarray       # clock offset of the observations (s): t_obs = t + t_shift
    x_scale: np.ndarray       # observed x values x f = true x
    v_scale: np.ndarray       # observed speeds x f = true speed

    @classmethod
    def for_session(cls, session, n_configs: int, mach_ref: float) -> "Setup":
        S = len(session.shots)
        n = n_configs * S
        shot = np.tile(np.arange(S), n_configs)
        mv0 = np.array([s.muzzle_velocity for s in session.shots])[shot]
        qe0 = np.array([s.quadrant_elevation for s in session.shots])[shot]
        az0 = np.array([s.azimuth for s in session.shots])[shot]
        lat = np.full(n, np.nan if session.launch.latitude is None else session.launch.latitude)
        ones, zeros = np.ones(n), np.zeros(n)
        return cls(n, shot, np.repeat(np.arange(n_configs), S), mv0.copy(), qe0.copy(), qe0.copy(), zeros.copy(),
                   az0, ones.copy(), ones.copy(), zeros.copy(), mach_ref, ones.copy(), np.zeros((n, 3)), lat,
                   zeros.copy(), ones.copy(), ones.copy(), ones.copy(), zeros.copy(), ones.copy(), ones.copy())

    def initial_state(self) -> np.ndarray:
        y0 = np.zeros((self.n, 6))
        c = np.cos(self.qe)
        y0[:, 3] = self.mv * c * np.cos(self.az_bias)
        y0[:, 4] = self.mv * np.sin(self.qe)
        y0[:, 5] = self.mv * c * np.sin(self.az_bias)
        return y0

    def omega(self) -> np.ndarray:
        lat = np.nan_to_num(self.lat)
        c = np.cos(lat)
        om = OMEGA_EARTH * np.stack([c * np.cos(self.azimuth), np.sin(lat), -c * np.sin(self.azimuth)], 1)
        om[~np.isfinite(self.lat)] = 0.0
        return om


class ExtendedPointMass:
    """Point mass (drag on the air-relative velocity, gravity, wind) plus every catalogue extension, batched.

    State (n, 6): x, y, z, vx, vy, vz in the shot frame. ``rhs(t, y, idx)``.
    """

    def __init__(self, projectile, atmosphere, wind, gravity: float, setup: Setup, motor=None):
        if motor is not None and motor.constant_thrust is None:   # the proxy burns at a constant rate
            raise ValueError("the point-mass rocket proxy needs a constant-thrust Motor (Motor.from_mean)")
        self.s = setup
        self.motor = motor
        self.area = projectile.area
        self.m0 = projectile.mass
        self.spinning = bool(np.any(setup.spin_a != 0))
        # the one point-mass derivative with this batch's parameters; without a motor its drag scale is the
        # per-trajectory product of the drag, density, elevation-factor and mass scales
        self.core = PointMass(projectile, atmosphere, wind, gravity,
                              drag_scale=setup.drag * setup.density * setup.drag_k * setup.inv_mass,
                              wind_offset=setup.wind_off, earth_rotation=setup.omega(),
                              mach_tilt=setup.mach_c1 if np.any(setup.mach_c1 != 0) else None, mach_ref=setup.mach_ref)
        if motor is not None:
            self.mdot = motor.propellant_mass / motor.burn_time

    def mass(self, t, idx):
        if self.motor is None:
            return self.m0 / self.s.inv_mass[idx]
        return self.m0 - self.mdot * np.minimum(t, self.motor.burn_time)

    def air_velocity(self, y, idx):
        return self.core.air_velocity(y, idx)

    def mach(self, y, idx):
        return self.core.mach(y, idx)

    def __call__(self, t, y, idx):
        core = self.core
        if self.motor is None and not self.spinning:
            return core(t, y, idx)
        s, env = self.s, core.env
        t = np.broadcast_to(np.asarray(t, float), (y.shape[0],))
        u, speed, rho, mach, cd = core.drag_terms(y, idx)
        if self.motor is None:
            k = core.drag_factor(rho, cd, speed, idx)
        else:   # the rocket proxy: its mass burns down, and K is a drag factor after burn-out only
            mass = self.mass(t, idx)
            cd = cd * np.where(t >= self.motor.burn_time - 1e-7, s.drag_k[idx], 1.0) * s.drag[idx] * s.density[idx]
            k = rho * self.area * cd * speed / (2.0 * mass)
        d = core.derivative(y, idx, k, u)
        if self.spinning:   # lift of the yaw of repose: a = A g cos(phi) (V0 / V) r(M) / r(M0) exp(-t / tau)
            vv = np.sqrt(y[:, 3] ** 2 + y[:, 4] ** 2 + y[:, 5] ** 2)
            cosphi = np.sqrt(y[:, 3] ** 2 + y[:, 5] ** 2) / vv
            a0 = env.air(np.zeros(1))[1][0]
            shape = lift_moment_ratio(mach) / lift_moment_ratio(s.mv[idx] / a0)
            d[:, 5] += (s.spin_a[idx] * env.gravity * cosphi * (s.mv[idx] / vv) * shape * np.exp(-t / SPIN_DECAY_S))
        if self.motor is not None:
            boost = t < self.motor.burn_time - 1e-7   # a step boundary falls on burn-out (see Evaluator.dt)
            mass = self.mass(t, idx)
            if np.any(boost):
                e = u / np.maximum(speed, 1e-9)[:, None]
                thrust = np.where(boost, self.motor.constant_thrust * s.thrust_f[idx], 0.0) / mass
                d[:, 3:6] += thrust[:, None] * e
                if self.motor.boost_lift_coefficient:
                    nrm = -e[:, 1:2] * e
                    nrm[:, 1] += 1.0
                    nrm /= np.maximum(np.linalg.norm(nrm, axis=1), 1e-9)[:, None]
                    lift = np.where(boost, 0.5 * rho * speed**2 * self.area * self.motor.boost_lift_coefficient
                                    * s.lift_f[idx], 0.0) / mass
                    d[:, 3:6] += lift[:, None] * nrm
        return d


# ------------------------------------------------------------------------------------------------
# the catalogue
# ------------------------------------------------------------------------------------------------
@dataclass
class Param:
    name: str
    unit: str            # SI unit of the value ("" = dimensionless)
    lo: float
    hi: float
    step: float          # finite-difference step
    display_unit: str = ""
    display_factor: float = 1.0   # value / factor = display number


@dataclass
class Option:
    label: str           # "the muzzle velocity was in ft/s, written as m/s"
    factor: float
    target: str          # what it scales


@dataclass
class Context:
    """What an effect needs to know about the session (built once per session)."""

    has_motor: bool
    has_time: bool          # time measured or used as an anchor
    has_x: bool
    has_v: bool
    has_lateral: bool       # z measured
    has_twist: bool
    twist_sign: float
    n_elevations: int
    qe_spread: float
    qe_units: set           # units the QEs are written in
    latitude_known: bool
    mach_ref: float
    max_t: float
    max_x: float
    elev_center: float = 0.0
    spin_drift_m: float | None = None   # drift of the fitted spin-drift law at max_t (set by the diagnosis)
    mass_matters: bool = True   # False for a BC-defined drag: the mass cancels out of the point-mass deceleration


@dataclass
class Effect:
    name: str
    title: str
    signature: str
    params: list = field(default_factory=list)
    options: Callable | None = None           # ctx -> list[Option] for discrete effects
    apply: Callable | None = None             # (setup, sel, values, ctx) -> None
    applies: Callable | None = None           # ctx -> (bool, reason)
    sentence: Callable | None = None          # (values, errors, ctx) -> str
    start: Callable | None = None             # ctx -> list of starting vectors (screening grid)
    group: str = "drag"                       # what part of the physics

    @property
    def discrete(self) -> bool:
        return self.options is not None

    def n_params(self, ctx) -> int:
        return 1 if self.discrete else len(self.param_list(ctx))

    def param_list(self, ctx) -> list:
        return self.params(ctx) if callable(self.params) else self.params

    def nominal(self, ctx) -> np.ndarray:
        if self.discrete:
            return np.array([-1.0])
        if self.start is not None:
            return np.asarray(self.start(ctx)[0], float)
        return np.zeros(len(self.param_list(ctx)))

    def ok(self, ctx) -> tuple[bool, str]:
        return self.applies(ctx) if self.applies else (True, "")


def _pm(v, e, unit="", fmt=".2f"):
    """'2.9 ± 0.2 m/s': the standard error with one significant digit (two when it starts with a 1)."""
    if e is None or not np.isfinite(e) or e <= 0:
        return f"{v:{fmt}}{unit}"
    mag = math.floor(math.log10(e))
    lead = int(e / 10**mag)
    dec = max(0, -mag + (1 if lead == 1 else 0))
    dec = min(dec, 8)
    return f"{v:.{dec}f} ± {e:.{dec}f}{unit}"


def _need(flag, reason):
    return (True, "") if flag else (False, reason)


# --- apply functions ---------------------------------------------------------------------------
def _a_drag(s, sel, v, ctx):
    s.drag[sel] *= 1.0 + v[0]


def _a_mach(s, sel, v, ctx):
    s.drag[sel] *= 1.0 + v[0]
    s.mach_c1[sel] += v[1]


def _a_mv(s, sel, v, ctx):
    s.mv[sel] += v[0]


def _a_density(s, sel, v, ctx):
    s.density[sel] *= 1.0 + v[0]


def _a_wind(j):
    def f(s, sel, v, ctx):
        s.wind_off[sel, j] += v[0]
    return f


def _a_coriolis(s, sel, v, ctx):
    s.lat[sel] = v[0]


def _a_spin(s, sel, v, ctx):
    s.spin_a[sel] += v[0]


def _a_qe(s, sel, v, ctx):
    s.qe[sel] += v[0]


def _a_az(s, sel, v, ctx):
    s.az_bias[sel] += v[0]


def _a_time(s, sel, v, ctx):
    s.t_shift[sel] += v[0]


def _a_thrust(s, sel, v, ctx):
    s.thrust_f[sel] *= 1.0 + v[0]


def _a_lift(s, sel, v, ctx):
    s.lift_f[sel] *= 1.0 + v[0]


def _elev_degree(ctx) -> int:
    return int(min(2, max(0, ctx.n_elevations - 1)))


def _a_drag_elev(s, sel, v, ctx):
    th = s.qe_told[sel] - ctx.elev_center
    k = 1.0 + v[0]
    for p in range(1, len(v)):
        k = k + v[p] * th**p
    s.drag_k[sel] *= k


def _a_option(effect_name):
    def f(s, sel, v, ctx):
        i = int(round(v[0]))
        if i < 0:
            return
        opt = CATALOGUE[effect_name].options(ctx)[i]
        if opt.target == "qe":
            s.qe[sel] *= opt.factor
        elif opt.target == "mv":
            s.mv[sel] *= opt.factor
        elif opt.target == "mass":
            s.inv_mass[sel] /= opt.factor
        elif opt.target == "x_obs":
            s.x_scale[sel] *= opt.factor
        elif opt.target == "v_obs":
            s.v_scale[sel] *= opt.factor
        else:  # pragma: no cover
            raise ValueError(opt.target)
    return f


# --- options of the unit slips -------------------------------------------------------------------
# radians included: a script that feeds "0.2" degrees to a trigonometric function takes them as radians
_ANGLE_UNITS = {"deg": DEG, "rad": 1.0, "mrad": MRAD, "MOA": MOA, "mil": NATO_MIL}


def angle_unit_of(text: str) -> str | None:
    m = re.match(r"^\s*[-+]?[\d.eE+-]+\s*(.*?)\s*$", str(text))
    u = (m.group(1) if m else "").strip().lower()
    if u in ("deg", "degree", "degrees", "°"):
        return "deg"
    if u in ("mrad", "milliradian", "milliradians"):
        return "mrad"
    if u in ("rad", "radian", "radians"):
        return "rad"
    if u in ("moa", "arcmin", "arcminute", "arcminutes"):
        return "MOA"
    if u in ("nato_mil", "mil_angle"):
        return "mil"
    return None


def _opt_angle(ctx):
    told = sorted(ctx.qe_units) if ctx.qe_units and None not in ctx.qe_units else list(_ANGLE_UNITS)
    out = []
    for a in told:
        for b in _ANGLE_UNITS:
            if a != b:
                out.append(Option(f"the elevations were in {b}, written as {a}", _ANGLE_UNITS[b] / _ANGLE_UNITS[a], "qe"))
    return out


def _opt_length(ctx):
    return [Option("the target distances were in yards, written as metres", YARD, "x_obs"),
            Option("the target distances were in feet, written as metres", FT, "x_obs"),
            Option("the target distances were in metres, written as yards", 1 / YARD, "x_obs"),
            Option("the target distances were in metres, written as feet", 1 / FT, "x_obs")]


def _opt_velocity(ctx):
    out = [Option("the muzzle velocity was in ft/s, written as m/s", FT, "mv"),
           Option("the muzzle velocity was in m/s, written as ft/s", 1 / FT, "mv")]
    if ctx.has_v:
        out += [Option("the measured speeds were in ft/s, written as m/s", FT, "v_obs"),
                Option("the measured speeds were in m/s, written as ft/s", 1 / FT, "v_obs")]
    return out


def _opt_mass(ctx):
    return [Option("the bullet mass was in grains, written as grams", GRAIN / GRAM, "mass"),
            Option("the bullet mass was in grams, written as grains", GRAM / GRAIN, "mass")]


# --- sentences -----------------------------------------------------------------------------------
def _s_drag(v, e, ctx):
    f = v[0] * 100
    more = "more" if f > 0 else "less"
    bc = (1 / (1 + v[0]) - 1) * 100
    return (f"the bullet has {_pm(abs(f), None if e is None else e[0] * 100, ' %', '.1f')} {more} drag than its stated "
            f"drag curve (a BC {abs(bc):.1f} % {'lower' if bc < 0 else 'higher'} than stated)")


def _s_mach(v, e, ctx):
    lo = max(ctx.mach_ref - 1.0, 0.5)
    at_lo = (v[0] + v[1] * (lo - ctx.mach_ref)) * 100
    return (f"the drag curve has the wrong shape against Mach: {v[0] * 100:+.1f} % at Mach {ctx.mach_ref:.2f}, "
            f"{at_lo:+.1f} % at Mach {lo:.2f} (slope {_pm(v[1] * 100, None if e is None else e[1] * 100, ' % per Mach', '.1f')})")


def _s_mv(v, e, ctx):
    return (f"the muzzle velocity was {_pm(abs(v[0]), None if e is None else e[0], ' m/s', '.1f')} "
            f"{'higher' if v[0] > 0 else 'lower'} than stated")


def _s_density(v, e, ctx):
    return (f"the air was {_pm(abs(v[0]) * 100, None if e is None else e[0] * 100, ' %', '.1f')} "
            f"{'denser' if v[0] > 0 else 'thinner'} than the stated atmosphere")


def _s_range_wind(v, e, ctx):
    w = v[0]
    kind = "tailwind" if w > 0 else "headwind"
    return f"a {kind} of {_pm(abs(w), None if e is None else e[0], ' m/s', '.1f')} along the line of fire"


def _s_cross(v, e, ctx):
    w = v[0]
    side = "from the left" if w > 0 else "from the right"
    return f"a crosswind of {_pm(abs(w), None if e is None else e[0], ' m/s', '.1f')} {side}"


def _s_vert(v, e, ctx):
    w = v[0]
    return f"an {'updraft' if w > 0 else 'downdraft'} of {_pm(abs(w), None if e is None else e[0], ' m/s', '.2f')}"


def _s_coriolis(v, e, ctx):
    lat = math.degrees(v[0])
    err = None if e is None else math.degrees(e[0])
    hemi = "N" if lat >= 0 else "S"
    told = "a latitude different from the one stated" if ctx.latitude_known else "earth rotation, which the model ignored"
    return f"{told}: Coriolis and Eötvös deflections of a shot fired at latitude {_pm(abs(lat), err, '°', '.0f')}{hemi}"


def _s_spin(v, e, ctx):
    A = v[0]
    side = "right" if A > 0 else "left"
    hand = "right-hand" if A > 0 else "left-hand"
    d = ctx.spin_drift_m
    if d is not None and np.isfinite(d):
        de = None if e is None or not A else abs(e[0] / A * d) * 100
        size = f"{_pm(abs(d) * 100, de, ' cm', '.1f')} to the {side} after {ctx.max_t:.2f} s of flight"
    else:
        size = f"lateral acceleration {abs(A) * 100:.3f} % of g to the {side} at the muzzle"
    return (f"spin drift that the model ignores: {size}, as from a {hand} twist (the lift of the yaw of repose)")


def _s_qe(v, e, ctx):
    return (f"the bore pointed {_pm(abs(v[0]) / MRAD, None if e is None else e[0] / MRAD, ' mrad', '.2f')} "
            f"{'higher' if v[0] > 0 else 'lower'} than the stated elevation ({abs(v[0]) / MOA:.1f} MOA)")


def _s_az(v, e, ctx):
    return (f"the shots left {_pm(abs(v[0]) / MRAD, None if e is None else e[0] / MRAD, ' mrad', '.2f')} to the "
            f"{'right' if v[0] > 0 else 'left'} of the stated line of fire")


def _s_time(v, e, ctx):
    ms = v[0] * 1e3
    return (f"the clock of the measurements runs {_pm(abs(ms), None if e is None else e[0] * 1e3, ' ms', '.1f')} "
            f"{'late' if ms > 0 else 'early'} (its zero is not the shot's exit from the muzzle)")


def _s_option(name):
    def f(v, e, ctx):
        i = int(round(v[0]))
        return CATALOGUE[name].options(ctx)[i].label if i >= 0 else "no unit slip"
    return f


def _s_thrust(v, e, ctx):
    return (f"the motor delivered {_pm(abs(v[0]) * 100, None if e is None else e[0] * 100, ' %', '.1f')} "
            f"{'more' if v[0] > 0 else 'less'} thrust than nominal (thrust factor F_b = {1 + v[0]:.4f})")


def _s_lift(v, e, ctx):
    return (f"the boost-phase lift differs from nominal: lift factor F_l = {_pm(1 + v[0], None if e is None else e[0], '', '.2f')} "
            "(point-mass proxy)")


def _s_drag_elev(v, e, ctx):
    terms = [f"{1 + v[0]:.4f}"] + [f"{v[p]:+.4f}·(θ−{ctx.elev_center:.3f})^{p}" for p in range(1, len(v))]
    return ("the drag after burn-out differs from nominal, by an amount that depends on the launch elevation: "
            f"K(θ) = {' '.join(terms)} (θ in rad)")


def _p(name, unit, lo, hi, step, du="", df=1.0):
    return Param(name, unit, lo, hi, step, du, df)


CATALOGUE: dict[str, Effect] = {}


def _register(e: Effect):
    CATALOGUE[e.name] = e


_register(Effect("drag_scale", "drag scale",
                 "speed residuals that grow with time (the bullet slows faster or slower than modelled), drop "
                 "residuals growing faster than linearly with range; nothing lateral",
                 [_p("fraction", "", -0.5, 1.0, 1e-3, "%", 0.01)], apply=_a_drag, sentence=_s_drag))
_register(Effect("drag_mach_shape", "drag curve shape against Mach",
                 "speed residuals whose rate of growth changes with Mach (small near the muzzle, large near the "
                 "transonic range, or the reverse), not explained by one scale factor",
                 [_p("fraction_at_ref", "", -0.5, 1.0, 1e-3, "%", 0.01), _p("slope_per_mach", "1/Mach", -1.0, 1.0, 1e-3, "%/Mach", 0.01)],
                 apply=_a_mach, sentence=_s_mach, group="drag"))
_register(Effect("muzzle_velocity_offset", "muzzle velocity offset",
                 "a speed offset already at the muzzle that shrinks slowly downrange; drop residuals growing as x^2",
                 [_p("dv", "m/s", -150.0, 150.0, 0.1, "m/s")], apply=_a_mv, sentence=_s_mv, group="launch"))
_register(Effect("air_density", "air density",
                 "the same as a drag scale for one projectile: speed residuals growing with time; separable only with "
                 "a second projectile type or a measured atmosphere",
                 [_p("fraction", "", -0.3, 0.3, 1e-3, "%", 0.01)], apply=_a_density, sentence=_s_density, group="air"))
_register(Effect("range_wind", "range wind",
                 "speed residuals growing with range like a small drag change, but with a ground-speed offset; TOF "
                 "residuals; nothing lateral",
                 [_p("tail", "m/s", -20.0, 20.0, 0.05, "m/s")], apply=_a_wind(0), sentence=_s_range_wind, group="wind"))
_register(Effect("crosswind", "crosswind",
                 "lateral residuals growing as the lag time (t - x/V0): about x^2 at short range, faster at long range",
                 [_p("cross", "m/s", -20.0, 20.0, 0.05, "m/s")], apply=_a_wind(2), sentence=_s_cross, group="wind"))
_register(Effect("vertical_wind", "vertical wind",
                 "vertical residuals growing as the lag time, like a crosswind turned upward",
                 [_p("vertical", "m/s", -10.0, 10.0, 0.05, "m/s")], apply=_a_wind(1), sentence=_s_vert, group="wind"))
_register(Effect("coriolis", "earth rotation (Coriolis)",
                 "lateral residuals growing as x·t (to the right in the northern hemisphere) and vertical residuals "
                 "that depend on the azimuth of fire (Eötvös)",
                 [_p("latitude", "rad", -math.pi / 2, math.pi / 2, 0.01, "deg", DEG)], apply=_a_coriolis,
                 sentence=_s_coriolis, group="earth",
                 start=lambda ctx: [np.array([v]) for v in (math.radians(45), math.radians(-45), 0.0,
                                                            math.radians(75), math.radians(-75))]))
_register(Effect("spin_drift", "spin drift",
                 "lateral residuals toward the twist side growing faster than linearly in time (about t^1.8 for "
                 "small arms) as the bullet slows, faster than an azimuth error (x) and with a different shape from a crosswind",
                 [_p("accel_over_g", "", -0.2, 0.2, 2e-4)], apply=_a_spin,
                 sentence=_s_spin, group="spin"))
_register(Effect("launch_angle_bias", "launch angle bias",
                 "vertical residuals proportional to range (a constant angle), the same for every shot",
                 [_p("dqe", "rad", -0.05, 0.05, 2e-5, "mrad", MRAD)], apply=_a_qe, sentence=_s_qe, group="launch"))
_register(Effect("azimuth_bias", "azimuth bias",
                 "lateral residuals proportional to range (a constant angle)",
                 [_p("daz", "rad", -0.15, 0.15, 2e-5, "mrad", MRAD)], apply=_a_az, sentence=_s_az, group="launch"))
_register(Effect("time_offset", "clock offset",
                 "radar speed residuals that look like a shift along the time axis: largest where the speed changes "
                 "fastest, none in range-anchored data",
                 [_p("dt", "s", -1.0, 1.0, 1e-4, "ms", 1e-3)], apply=_a_time, sentence=_s_time, group="clock",
                 applies=lambda ctx: _need(ctx.has_time, "no measured times")))
_register(Effect("angle_unit_slip", "angle unit slip",
                 "everything wrong at once: elevations off by a unit factor (deg/mrad/MOA/mil) give drops off by that "
                 "factor", options=_opt_angle, group="units",
                 applies=lambda ctx: _need(ctx.qe_spread >= 0, "")))
_register(Effect("length_unit_slip", "length unit slip",
                 "drops and TOFs at the boards fit a different set of ranges: the ranges were in another unit",
                 options=_opt_length, group="units", applies=lambda ctx: _need(ctx.has_x, "no measured ranges")))
_register(Effect("velocity_unit_slip", "velocity unit slip",
                 "speeds off by a factor 3.28 (ft/s against m/s) from the muzzle on", options=_opt_velocity,
                 group="units"))
_register(Effect("mass_unit_slip", "mass unit slip",
                 "a deceleration 15 times too large or too small: grains and grams mixed up", options=_opt_mass,
                 group="units", applies=lambda ctx: (_need(not ctx.has_motor, "a rocket's mass changes in flight") if ctx.mass_matters
                                      else (False, "the drag is given as a BC: the mass cancels out of the "
                                            "point-mass deceleration (i = SD/BC)"))))
_register(Effect("thrust_factor", "thrust factor F_b",
                 "burn-out speed off in proportion to the thrust, range off accordingly",
                 [_p("fraction", "", -0.3, 0.3, 1e-3, "%", 0.01)], apply=_a_thrust, sentence=_s_thrust, group="rocket",
                 applies=lambda ctx: _need(ctx.has_motor, "no rocket motor in the session")))
_register(Effect("lift_factor", "lift factor F_l",
                 "burn-out height off with little change of burn-out speed",
                 [_p("fraction", "", -200.0, 200.0, 0.05)], apply=_a_lift, sentence=_s_lift, group="rocket",
                 applies=lambda ctx: _need(ctx.has_motor, "no rocket motor in the session")))


def _drag_elev_params(ctx):
    names = ["k0", "k1_per_rad", "k2_per_rad2"]
    units = ["", "1/rad", "1/rad^2"]
    return [_p(names[p], units[p], -0.5 if p == 0 else -5.0, 1.0 if p == 0 else 5.0, 1e-3) for p in range(_elev_degree(ctx) + 1)]


_register(Effect("drag_factor_vs_elevation", "drag factor K against elevation",
                 "range residuals after burn-out that change with the launch elevation (seed 000's K_i)",
                 _drag_elev_params, apply=_a_drag_elev, sentence=_s_drag_elev, group="rocket",
                 applies=lambda ctx: _need(ctx.has_motor or (ctx.n_elevations >= 3 and ctx.qe_spread > math.radians(5)),
                                           "needs a rocket motor, or three or more elevations spread over 5 deg")))

for _n in ("angle_unit_slip", "length_unit_slip", "velocity_unit_slip", "mass_unit_slip"):
    CATALOGUE[_n].apply = _a_option(_n)
    CATALOGUE[_n].sentence = _s_option(_n)

#: pairs that one bullet on one day cannot separate, with the measurement that would.
SEPARATE_BY = {
    frozenset({"drag_scale", "air_density"}):
        "a measured atmosphere of the day (station pressure, temperature, humidity) or a second, different projectile "
        "fired in the same air: an air-density error moves every projectile alike, a drag error only this one",
    frozenset({"drag_scale", "drag_mach_shape"}):
        "speeds over a wider Mach range (radar further downrange, or shots at a lower muzzle velocity)",
    frozenset({"drag_scale", "range_wind"}):
        "shots fired in the opposite direction, or an anemometer reading along the line of fire",
    frozenset({"air_density", "range_wind"}):
        "shots fired in the opposite direction, or an anemometer reading along the line of fire",
    frozenset({"crosswind", "spin_drift"}):
        "a shot fired in the opposite direction (the wind deflection reverses, spin drift does not), or a wind meter",
    frozenset({"crosswind", "azimuth_bias"}):
        "hits at more ranges, close in as well as far (an aiming error grows as x, wind drift as the lag time)",
    frozenset({"spin_drift", "azimuth_bias"}):
        "hits at more ranges, close in as well as far (an aiming error grows as x, spin drift as t^1.83)",
    frozenset({"coriolis", "crosswind"}):
        "shots fired on another azimuth (Coriolis depends on it, wind drift does not), or a wind meter",
    frozenset({"coriolis", "spin_drift"}):
        "shots fired on another azimuth (the Eötvös effect changes sign east to west, spin drift does not)",
    frozenset({"muzzle_velocity_offset", "drag_scale"}):
        "a chronograph reading at the muzzle, or radar speeds close to the muzzle",
    frozenset({"muzzle_velocity_offset", "launch_angle_bias"}):
        "radar speeds (a launch angle error leaves the speed alone), or hits at more ranges",
    frozenset({"launch_angle_bias", "vertical_wind"}):
        "hits at more ranges (an angle error grows as x, a vertical wind as the lag time)",
    frozenset({"thrust_factor", "muzzle_velocity_offset"}):
        "radar speeds during the boost phase (a launch velocity error is there from the rail, a thrust error grows "
        "with the burn)",
}


def separation_hint(a: str, b: str) -> str | None:
    return SEPARATE_BY.get(frozenset({a, b}))


def names() -> list[str]:
    return list(CATALOGUE)


# ------------------------------------------------------------------------------------------------
# synthetic truth: measured data with a hidden effect (tests, benchmarks, demo sessions)
# ------------------------------------------------------------------------------------------------
#: realistic ranges of magnitude (SI) for the hidden-effect generator: (low, high) of |value|.
MAGNITUDES = {
    "drag_scale": (0.04, 0.15),
    "drag_mach_shape": (0.10, 0.30),          # |slope| per Mach
    "muzzle_velocity_offset": (8.0, 30.0),
    "air_density": (0.04, 0.12),
    "range_wind": (4.0, 10.0),
    "crosswind": (1.0, 6.0),
    "vertical_wind": (1.0, 3.0),
    "coriolis": (math.radians(30), math.radians(65)),
    "spin_drift": (1.0, 1.0),                 # physical: from the twist
    "launch_angle_bias": (0.5e-3, 2.0e-3),
    "azimuth_bias": (0.5e-3, 2.0e-3),
    "time_offset": (0.005, 0.05),
    "angle_unit_slip": (1, 1),
    "length_unit_slip": (1, 1),
    "velocity_unit_slip": (1, 1),
    "mass_unit_slip": (1, 1),
    "thrust_factor": (0.02, 0.08),
    "lift_factor": (20.0, 60.0),
    "drag_factor_vs_elevation": (0.04, 0.12),
}

BULLET_EFFECTS = [n for n in CATALOGUE if CATALOGUE[n].group != "rocket"]
ROCKET_EFFECTS = ["thrust_factor", "lift_factor", "drag_factor_vs_elevation"]


# ------------------------------------------------------------------------------------------------
# the hidden-effect generator
# ------------------------------------------------------------------------------------------------
# The truth is computed by an independent, higher-fidelity path: the core PointMass derivative (not the
# extended one above) integrated by DOPRI5 at rtol 1e-10, with the truth's own atmosphere (station air
# that differs from what the session is told for air_density), range-layered winds around the drawn mean,
# earth rotation from the core model for Coriolis, spin drift from the modified point mass (solvers/mpm.py,
# spin decaying by Clp, not the e^(-t/30 s) of the fitted law), per-shot muzzle-velocity and angular jitter, and
# measurement noise at the stated sigmas. The rocket factors have no 6-DOF truth yet (issue 3): their truth
# is the point-mass rocket proxy itself, integrated by DOPRI5 at tight tolerance, with layered winds.

SCENARIO_OF = {"coriolis": "tracking", "spin_drift": "tracking", "thrust_factor": "rocket",
               "lift_factor": "rocket", "drag_factor_vs_elevation": "rocket"}

# a .308 175 gr Mach/Cd curve (G7 BC 0.243 expressed as a table) for the cd-table (mass-slip) scenario
_CD_308 = [[0.5, 0.1190], [0.8, 0.1213], [0.9, 0.1284], [0.95, 0.1456], [1.0, 0.1860], [1.05, 0.2146],
           [1.1, 0.2226], [1.2, 0.2215], [1.5, 0.2073], [2.0, 0.1833], [2.5, 0.1652], [3.0, 0.1509]]

ROCKET_CD = [[0.0, 0.30], [0.6, 0.30], [0.8, 0.32], [0.95, 0.40], [1.05, 0.48], [1.2, 0.47], [1.5, 0.42],
             [2.0, 0.36], [2.5, 0.31], [3.0, 0.28]]


def _layered_cross(mean, rng, spread=0.2, length=1000.0, vertical=0.0, tail=0.0):
    starts = tuple(float(s) for s in np.arange(0.0, 6.0 * length, length / 4))
    vecs = tuple((tail * (1 + spread * rng.uniform(-1, 1)), vertical * (1 + spread * rng.uniform(-1, 1)),
                  mean * (1 + spread * rng.uniform(-1, 1))) for _ in starts)
    return LayeredWind("range", starts, vecs)


def _draw(rng, lo, hi, signed=True):
    v = rng.uniform(lo, hi)
    return v * (rng.choice([-1.0, 1.0]) if signed else 1.0)


def hidden_effect_case(effect: str | None, rng: np.random.Generator, *, scenario: str | None = None,
                       second: str | None = None) -> dict:
    """A measured-data session with ``effect`` (and optionally ``second``) hidden in it.

    Returns {"session": TOML-like dict, "rows": observation rows, "truth": {...}} where truth holds the effect
    names and their true values in the catalogue's parameterisation (and, for spin drift, the true drift).
    """

    scen = scenario or SCENARIO_OF.get(effect, "range")
    if scen == "rocket":
        return _rocket_case(effect, rng, second)
    hidden = [e for e in (effect, second) if e]
    truth = {"effects": hidden, "scenario": scen, "values": {}}
    if scen == "range":
        bullet = "litz-308-175-smk-g7"
        proj = load(bullet)
        mv_nom = 790.0
        qes = np.radians(rng.uniform(0.05, 0.35, 5))
        boards = np.arange(100.0, 1001.0, 100.0)
        radar_t = np.arange(0.05, 1.5, 0.1)
        sig_pos = None
        n_shots = 5
    else:  # tracking: .50 BMG, tracking radar
        bullet = "m33-50bmg-ball"
        proj = load(bullet)
        mv_nom = 853.0
        n_shots = 4
        qes = np.radians(rng.uniform(4.5, 6.0, n_shots))
        boards = None
        radar_t = np.arange(0.5, 10.01, 0.5)
        sig_pos = 0.3
    use_cd_table = "mass_unit_slip" in hidden
    if use_cd_table:
        proj = proj.with_drag(from_table(np.array(_CD_308)[:, 0], np.array(_CD_308)[:, 1]))
    alt = float(rng.uniform(0, 600))
    T = 288.15 + rng.uniform(-10, 15)
    p = 101325.0 * math.exp(-alt / 8434.0) * (1 + rng.uniform(-0.01, 0.01))
    rh = float(rng.uniform(20, 80))
    told_atm = {"model": "station", "altitude": f"{alt:.1f} m", "pressure": f"{p / 100:.2f} hPa",
                "temperature": f"{T - 273.15:.2f} degC", "humidity": round(rh, 1)}
    p_true = p
    azimuth = float(rng.uniform(0, 360))
    lat_true = None
    wind_true = CW()
    drag_true = proj.drag
    mv_true_mean = mv_nom
    qe_bias = az_bias = 0.0
    t_off = 0.0
    mv_told_text = f"{mv_nom:.1f} m/s"
    mass_text = None
    qe_unit, qe_factor = "deg", 1.0
    x_factor = 1.0
    spin = None
    for e in hidden:
        lo, hi = MAGNITUDES[e]
        if e == "drag_scale":
            f = _draw(rng, lo, hi)
            drag_true = drag_true.scaled(1 + f)
            truth["values"][e] = {"fraction": f}
        elif e == "drag_mach_shape":
            c1 = _draw(rng, lo, hi)
            m = np.arange(drag_true.grid_cd.size) * GRID_STEP
            mref = 2.0
            drag_true = DragCurve(drag_true.grid_cd * np.clip(1 + c1 * (m - mref), 0.3, 3.0), "truth shape")
            truth["values"][e] = {"slope_per_mach": c1}
        elif e == "muzzle_velocity_offset":
            dv = _draw(rng, lo, hi)
            mv_true_mean = mv_nom + dv
            truth["values"][e] = {"dv": dv}
        elif e == "air_density":
            f = _draw(rng, lo, hi)
            p_true = p * (1 + f)
            truth["values"][e] = {"fraction": f}
        elif e in ("range_wind", "crosswind", "vertical_wind"):
            w = _draw(rng, lo, hi)
            kw = {"range_wind": "tail", "crosswind": "mean", "vertical_wind": "vertical"}[e]
            args = {"tail": 0.0, "vertical": 0.0}
            mean = 0.0
            if kw == "mean":
                mean = w
            else:
                args[kw] = w
            wind_true = _layered_cross(mean, rng, **args)
            truth["values"][e] = {{"range_wind": "tail", "crosswind": "cross", "vertical_wind": "vertical"}[e]: w}
        elif e == "coriolis":
            lat_true = _draw(rng, lo, hi)
            azimuth = float(rng.choice([80.0, 100.0, 260.0, 280.0]))
            truth["values"][e] = {"latitude": lat_true}
        elif e == "spin_drift":
            spin = float(rng.uniform(0.7, 1.4))
            truth["values"][e] = {}
        elif e == "launch_angle_bias":
            qe_bias = _draw(rng, lo, hi)
            truth["values"][e] = {"dqe": qe_bias}
        elif e == "azimuth_bias":
            az_bias = _draw(rng, lo, hi)
            truth["values"][e] = {"daz": az_bias}
        elif e == "time_offset":
            t_off = _draw(rng, lo, hi)
            truth["values"][e] = {"dt": t_off}
        elif e == "angle_unit_slip":
            qe_unit, true_unit = ("mrad", "MOA") if rng.random() < 0.5 else ("MOA", "mrad")
            qe_factor = _ANGLE_UNITS[true_unit] / _ANGLE_UNITS[qe_unit]
            truth["values"][e] = {"factor": qe_factor}
        elif e == "length_unit_slip":
            x_factor = YARD
            truth["values"][e] = {"factor": YARD}
        elif e == "velocity_unit_slip":
            mv_told_text = f"{mv_nom:.1f} ft/s"
            truth["values"][e] = {"factor": 1 / FT}
        elif e == "mass_unit_slip":
            mass_text = f"{proj.mass / GRAIN:.1f} g"
            truth["values"][e] = {"factor": GRAIN / GRAM}
        else:
            raise ValueError(f"no generator for {e!r}")
    atm_true = StationAtmosphere(alt, p_true, T, rh)
    S = n_shots
    mv_true = mv_true_mean + rng.normal(0, 3.0, S)          # shot-to-shot spread
    mv_told = mv_true - (mv_true_mean - mv_nom) + rng.normal(0, 0.3, S)   # chronograph, per shot
    jit_v = rng.normal(0, 0.05e-3, S)
    jit_h = rng.normal(0, 0.05e-3, S)
    model = PointMass(proj.with_drag(drag_true), atm_true, wind_true, G0,
                      lat_true, math.radians(azimuth))
    rhs = model
    if spin is not None:
        # A truth of higher fidelity than the fitted law: the project's modified point mass (yaw of repose with
        # Mach-dependent CM_alpha and CL_alpha, spin decaying by Clp along the path, yaw drag, Magnus) with McCoy's
        # .308 168 gr coefficient set scaled to this bullet (nondimensional coefficients, Ix = 0.108 m d^2 as for
        # the 168 gr), the bullet's own drag curve, and the drawn magnitude as STANAG's lift factor. The law takes
        # its Mach shape from the same set, so this tests its other approximations (spin decay, V^-1 scaling).
        a168 = _aero.mccoy_308_168()
        m, d = proj.mass, proj.diameter
        ix = 0.108 * m * d * d
        scaled = _replace(a168, name=f"{a168.name} scaled to {proj.name}", diameter=d, ix=ix,
                          iy=a168.iy / a168.ix * ix, mass=m)
        rhs = ModifiedPointMass(scaled, m, atm_true, wind_true, G0, lat_true, math.radians(azimuth),
                                lift_factor=spin, drag_curve=drag_true)
    qe_true = qes * 1.0 + qe_bias + jit_v
    y0 = np.zeros((S, 6))
    az_t = az_bias + jit_h
    y0[:, 3] = mv_true * np.cos(qe_true) * np.cos(az_t)
    y0[:, 4] = mv_true * np.sin(qe_true)
    y0[:, 5] = mv_true * np.cos(qe_true) * np.sin(az_t)
    t_end = 2.8 if scen == "range" else 10.2
    y_start = np.column_stack([y0, 2 * math.pi * mv_true / proj.twist]) if spin is not None else y0  # + spin
    sol = integrate(rhs, 0.0, y_start, t_end, method="dopri5", rtol=1e-10, atol=1e-10, max_step=0.01, record=True)
    rows = []
    if spin is not None:   # the same shots without the spin term: the true spin drift
        sol0 = integrate(model, 0.0, y0, t_end, method="dopri5", rtol=1e-10, atol=1e-10, max_step=0.01, record=True)
        dz = sol.sample(0, [radar_t[-1]])[0, 2] - sol0.sample(0, [radar_t[-1]])[0, 2]
        truth["values"]["spin_drift"] = {"drift_m": float(dz), "at_t_s": float(radar_t[-1])}
    for i in range(S):
        ts, ys = sol.trajectory(i)
        sid = str(i + 1)
        if boards is not None:
            tb = np.interp(boards, ys[:, 0], ts)
            for _ in range(4):
                st = sol.sample(i, tb)
                tb = tb - (st[:, 0] - boards) / st[:, 3]
            st = sol.sample(i, tb)
            for k, X in enumerate(boards):
                sy = 0.005 + 2e-4 * X
                rows.append({"shot": sid, "x_m": X / x_factor, "y_m": st[k, 1] + rng.normal(0, sy),
                             "z_m": st[k, 2] + rng.normal(0, sy), "t_s": tb[k] + t_off + rng.normal(0, 0.001),
                             "at": "x"})
        st = sol.sample(i, radar_t)
        for k, t in enumerate(radar_t):
            v = float(np.linalg.norm(st[k, 3:6]))
            row = {"shot": sid, "t_s": t + t_off, "v_mps": v + rng.normal(0, 0.3 + 1e-3 * v)}
            if sig_pos is not None:
                row.update({"x_m": st[k, 0] + rng.normal(0, sig_pos), "y_m": st[k, 1] + rng.normal(0, sig_pos),
                            "z_m": st[k, 2] + rng.normal(0, sig_pos), "sigma_x_m": sig_pos, "sigma_y_m": sig_pos,
                            "sigma_z_m": sig_pos})
            rows.append(row)
    shots = []
    for i in range(S):
        q = qes[i] / _ANGLE_UNITS[qe_unit] / qe_factor if qe_unit != "deg" else math.degrees(qes[i])
        if qe_unit != "deg":
            q = qes[i] / qe_factor / _ANGLE_UNITS[qe_unit]
        shots.append({"id": str(i + 1), "quadrant_elevation": f"{q:.5f} {qe_unit}",
                      "muzzle_velocity": (f"{mv_told[i]:.2f} m/s" if "velocity_unit_slip" not in hidden
                                          else f"{mv_told[i]:.2f} ft/s")})
    if qe_unit != "deg":  # the session states what the shooter wrote down: the true angles in the wrong unit
        for i in range(S):
            shots[i]["quadrant_elevation"] = f"{qes[i] / _ANGLE_UNITS[qe_unit] / qe_factor * 1:.5f} {qe_unit}"
    doc = {"title": f"hidden {'+'.join(hidden) or 'nothing'} ({scen})",
           "launch": {"muzzle_velocity": mv_told_text, "azimuth": f"{azimuth:.1f} deg"},
           "atmosphere": told_atm, "shots": shots}
    if use_cd_table or mass_text:
        doc["projectile"] = {"name": proj.name, "mass": mass_text or f"{proj.mass / GRAIN:.1f} gr",
                             "diameter": f"{proj.diameter / INCH:.3f} in", "cd_table": _CD_308,
                             "length": f"{proj.length / INCH:.3f} in", "twist": f"{proj.twist / INCH:.2f} in"}
    else:
        doc["bullet"] = bullet
    truth["qe_true"] = qes.tolist()
    truth["jitter_mean_mrad"] = [float(np.mean(jit_v)) * 1e3, float(np.mean(jit_h)) * 1e3]
    truth["mv_told_error_mean"] = float(np.mean(mv_told - mv_true + (mv_true_mean - mv_nom)))
    return {"session": doc, "rows": rows, "truth": truth}


def _rocket_case(effect, rng, second=None) -> dict:
    """Seed 000's 122 mm rocket on the point-mass proxy: burn-out radar, tracked positions, impact range."""

    hidden = [e for e in (effect, second) if e]
    truth = {"effects": hidden, "scenario": "rocket", "values": {}}
    proj_doc = {"name": "122 mm cargo rocket (point-mass proxy)", "mass": "70 kg", "diameter": "122 mm",
                "cd_table": ROCKET_CD, "length": "3.3 m"}
    proj = projectile_from_table(proj_doc, source="generator")
    motor = Motor.from_mean(17600.0, 2.3, 20.5, boost_lift_coefficient=0.005)
    elev_deg = np.array([25.0, 25.0, 35.0, 35.0, 45.0, 45.0])
    S = elev_deg.size
    qe = np.radians(elev_deg)
    setup_vals = {"thrust_f": 1.0, "lift_f": 1.0}
    kpoly = None
    for e in hidden:
        lo, hi = MAGNITUDES[e]
        if e == "thrust_factor":
            f = _draw(rng, lo, hi)
            setup_vals["thrust_f"] = 1 + f
            truth["values"][e] = {"fraction": f}
        elif e == "lift_factor":
            f = _draw(rng, lo, hi)
            setup_vals["lift_f"] = 1 + f
            truth["values"][e] = {"fraction": f}
        elif e == "drag_factor_vs_elevation":
            k0 = _draw(rng, lo, hi)
            k1 = rng.uniform(-0.3, 0.3)
            kpoly = (k0, k1)
            truth["values"][e] = {"k0": k0, "k1_per_rad": k1}
        else:
            raise ValueError(f"no rocket generator for {e!r}")
    center = float(np.mean(qe))

    st = Setup(S, np.arange(S), np.zeros(S, int), np.full(S, 26.7), qe.copy(), qe.copy(), np.zeros(S),
               np.zeros(S), np.ones(S), np.ones(S), np.zeros(S), 1.0, np.ones(S), np.zeros((S, 3)), np.full(S, np.nan),
               np.zeros(S), np.full(S, setup_vals["thrust_f"]), np.full(S, setup_vals["lift_f"]), np.ones(S),
               np.zeros(S), np.ones(S), np.ones(S))
    if kpoly:
        st.drag_k = 1 + kpoly[0] + kpoly[1] * (qe - center)
    st.thrust_f = st.thrust_f * (1 + rng.normal(0, 0.003, S))
    st.mv = 26.7 + rng.normal(0, 0.3, S)
    wind = _layered_cross(0.0, rng, length=4000.0, tail=0.0)
    model = ExtendedPointMass(proj, StandardAtmosphere(0.0), wind, G0, st, motor)
    y0 = st.initial_state()
    sol = integrate(model, 0.0, y0, 200.0, method="dopri5", rtol=1e-10, atol=1e-9, max_step=0.05, record=True,
                    events=[Event("ground", lambda t, y, i: y[:, 1], terminal=True, direction=-1)])
    rows = []
    for i in range(S):
        sid = str(i + 1)
        tb = np.array([0.5, 1.0, 1.5, 2.0, 2.3])
        s = sol.sample(i, tb)
        for k, t in enumerate(tb):
            v = float(np.linalg.norm(s[k, 3:6]))
            row = {"shot": sid, "t_s": t, "v_mps": v + rng.normal(0, 1.0), "sigma_v_mps": 1.0}
            if t == 2.3:
                row.update({"y_m": s[k, 1] + rng.normal(0, 2.0), "sigma_y_m": 2.0})
            rows.append(row)
        tt = np.arange(5.0, sol.t[i] - 2.0, 5.0)
        s = sol.sample(i, tt)
        for k, t in enumerate(tt):
            rows.append({"shot": sid, "t_s": t, "x_m": s[k, 0] + rng.normal(0, 10), "y_m": s[k, 1] + rng.normal(0, 10),
                         "sigma_x_m": 10.0, "sigma_y_m": 10.0})
        gx = sol.events["ground"].y[i, 0]
        rows.append({"shot": sid, "x_m": gx + rng.normal(0, 20.0), "y_m": 0.0, "at": "y_desc", "sigma_x_m": 20.0})
    shots = [{"id": str(i + 1), "quadrant_elevation": f"{elev_deg[i]:.1f} deg"} for i in range(S)]
    doc = {"title": f"hidden {'+'.join(hidden) or 'nothing'} (rocket proxy)", "projectile": proj_doc,
           "launch": {"muzzle_velocity": "26.7 m/s"}, "atmosphere": {"model": "standard"},
           "motor": {"mean_thrust": "17600 N", "burn_time": "2.3 s", "propellant_mass": "20.5 kg",
                     "boost_lift_coefficient": 0.005},
           "shots": shots}
    return {"session": doc, "rows": rows, "truth": truth}
