"""The catalogue of named model extensions: the causes a diagnosis may name.

Each effect is a parameterised extension of the nominal point-mass model (or of the point-mass rocket proxy
for seed 000's factors) with physical bounds, the signature it leaves in the residuals, and a sentence that
names the cause in an expert's words. The names are a fixed vocabulary (listed in docs/diagnose.md). Everything
an effect means is one object, an :class:`Effect` subclass registered once in ``CATALOGUE``: how it changes the
batched model (``apply``), how it changes a shot for a model file (``change_shot``, ``change_setup``), its
sentence, where it applies (``ok``), and how the hidden-effect tests hide it in synthetic data (``hide``, from
``magnitudes``, in its ``scenario``; the generator itself is diagnosis/synthetic.py).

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
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from reconstruct.constants import DEG, MOA, MRAD, NATO_MIL
from reconstruct.flight.solvers.point_mass import PointMass
from reconstruct.inputs.observations import constant_wind_plus
from reconstruct.physics import aero
from reconstruct.physics.drag import GRID_STEP, DragCurve
from reconstruct.physics.environment import earth_rotation_shot_frame
from reconstruct.physics.motor import BODY_LAG_MIN_M
from reconstruct.units import FT, GRAIN, YARD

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
@dataclass(kw_only=True)
class Setup:
    """Per-trajectory parameters of a batch of n trajectories (configs x shots); ``Setup.neutral`` for the nominal
    model."""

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
    lag_length: np.ndarray    # rocket proxy: the distance (m) over which its body (thrust) axis follows the path; 0 none
    t_shift: np.ndarray       # clock offset of the observations (s): t_obs = t + t_shift
    x_scale: np.ndarray       # observed x values x f = true x
    v_scale: np.ndarray       # observed speeds x f = true speed

    @classmethod
    def neutral(cls, *, mv, qe, azimuth, qe_told=None, lat=None, mach_ref: float = 1.0, shot=None,
                config=None) -> "Setup":
        """The nominal model for trajectories launched at ``mv``, ``qe`` (rad), ``azimuth`` (rad from north) and
        latitude ``lat`` (rad, NaN = no earth rotation): no effect applied, every scale 1, every offset 0."""
        mv = np.asarray(mv, float)
        n = mv.size
        ones, zeros = np.ones(n), np.zeros(n)
        qe = np.asarray(qe, float)
        return cls(n=n, shot=np.arange(n) if shot is None else shot,
                   config=np.zeros(n, int) if config is None else config,
                   mv=mv, qe=qe, qe_told=qe.copy() if qe_told is None else np.asarray(qe_told, float),
                   az_bias=zeros.copy(), azimuth=np.asarray(azimuth, float), drag=ones.copy(), density=ones.copy(),
                   mach_c1=zeros.copy(), mach_ref=mach_ref, inv_mass=ones.copy(), wind_off=np.zeros((n, 3)),
                   lat=np.full(n, np.nan) if lat is None else np.asarray(lat, float), spin_a=zeros.copy(),
                   thrust_f=ones.copy(), lift_f=ones.copy(), drag_k=ones.copy(), lag_length=zeros.copy(),
                   t_shift=zeros.copy(),
                   x_scale=ones.copy(), v_scale=ones.copy())

    @classmethod
    def for_session(cls, session, n_configs: int, mach_ref: float) -> "Setup":
        S = len(session.shots)
        n = n_configs * S
        shot = np.tile(np.arange(S), n_configs)
        qe0 = np.array([s.quadrant_elevation for s in session.shots])[shot]
        return cls.neutral(mv=np.array([s.muzzle_velocity for s in session.shots])[shot], qe=qe0.copy(),
                           qe_told=qe0.copy(), azimuth=np.array([s.azimuth for s in session.shots])[shot],
                           lat=np.full(n, np.nan if session.launch.latitude is None else session.launch.latitude),
                           mach_ref=mach_ref, shot=shot, config=np.repeat(np.arange(n_configs), S))

    def initial_state(self, body_axis: bool = False) -> np.ndarray:
        """(n, 6) x, y, z, vx, vy, vz at the muzzle; ``body_axis``: (n, 9), the rocket proxy's body axis after them
        (along the launch velocity)."""
        y0 = np.zeros((self.n, 9 if body_axis else 6))
        c = np.cos(self.qe)
        y0[:, 3] = self.mv * c * np.cos(self.az_bias)
        y0[:, 4] = self.mv * np.sin(self.qe)
        y0[:, 5] = self.mv * c * np.sin(self.az_bias)
        if body_axis:
            y0[:, 6:9] = y0[:, 3:6]
        return y0

    def omega(self) -> np.ndarray:
        """Earth's rotation in each trajectory's shot frame, (n, 3); zero where the latitude is NaN (not given)."""
        om = earth_rotation_shot_frame(np.nan_to_num(self.lat), self.azimuth)
        om[~np.isfinite(self.lat)] = 0.0
        return om


class ExtendedPointMass:
    """Point mass (drag on the air-relative velocity, gravity, wind) plus every catalogue extension, batched.

    The point mass is the one derivative, :class:`reconstruct.flight.solvers.point_mass.PointMass` (``self.core``),
    given the Setup's arrays as its per-trajectory parameters; this class adds only what it cannot hold: the rocket
    proxy's burning mass, thrust and boost lift, and the spin-drift lift. State (n, 6): x, y, z, vx, vy, vz in the
    shot frame; a rocket's (n, 9) adds the body axis its thrust follows under boost_attitude_lag
    (Setup.initial_state(body_axis=True)). ``rhs(t, y, idx)``.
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

    def compiled(self):
        """This batch as the compiled kernels read it (reconstruct.flight.solvers.extended_point_mass_fast: the same
        derivative, term by term), or the reason (a str) it runs on this numpy derivative instead."""
        from reconstruct.flight.solvers import extended_point_mass_fast   # deferred: numba loads only when used
        lift_moment_ratio(1.0)   # builds the Mach table of the spin-drift law
        return extended_point_mass_fast.arrays_of(self, _RATIO, SPIN_DECAY_S)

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
        if y.shape[1] > 6:
            d[:, 6:] = 0.0   # the body axis moves only in the boost, with a lag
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
                along = e
                lag = s.lag_length[idx]
                if y.shape[1] > 6 and np.any(lag > 0):
                    # thrust along the body axis, which relaxes toward the air-relative velocity over lag m (below
                    # BODY_LAG_MIN_M the axis is flown with that length, its departure from the path scaled)
                    bn = np.maximum(np.linalg.norm(y[:, 6:9], axis=1), 1e-12)
                    b = y[:, 6:9] / bn[:, None]
                    dot = np.sum(e * b, axis=1)
                    rate = bn * speed / np.maximum(lag, BODY_LAG_MIN_M)   # the axis state is not a unit vector
                    on = boost & (lag > 0)
                    d[:, 6:9] = np.where(on[:, None], rate[:, None] * (e - dot[:, None] * b), 0.0)
                    w = np.minimum(lag / BODY_LAG_MIN_M, 1.0)
                    t_dir = e + w[:, None] * (b - e)
                    t_dir /= np.maximum(np.linalg.norm(t_dir, axis=1), 1e-12)[:, None]
                    along = np.where((lag > 0)[:, None], t_dir, e)
                d[:, 3:6] += thrust[:, None] * along
                if self.motor.boost_lift_coefficient:
                    nrm = -e[:, 1:2] * e
                    nrm[:, 1] += 1.0
                    nrm /= np.maximum(np.linalg.norm(nrm, axis=1), 1e-9)[:, None]
                    lift = np.where(boost, 0.5 * rho * speed**2 * self.area * self.motor.boost_lift_coefficient
                                    * s.lift_f[idx], 0.0) / mass
                    d[:, 3:6] += lift[:, None] * nrm
        return d


# ------------------------------------------------------------------------------------------------
# the catalogue: one object per effect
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


@dataclass(kw_only=True)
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


#: a session that measured everything, with elevations in no stated unit: every parameter and option any
#: session could give (what a model file may hold)
_EVERY_SESSION = Context(has_motor=False, has_time=True, has_x=True, has_v=True, has_lateral=True, has_twist=False,
                         twist_sign=0.0, n_elevations=3, qe_spread=1.0, qe_units=set(), latitude_known=False,
                         mach_ref=1.0, max_t=1.0, max_x=1.0)

@dataclass
class ShotChange:
    """A Shot's parts that a model file's effects change (model_file.apply_to_shot folds them back)."""

    projectile: object
    launch: object
    wind: object


@dataclass(kw_only=True)
class Effect:
    """One named cause, in one place: its parameters and bounds, the signature it leaves in the residuals, how it
    changes the batched model (``apply``), its sentence, where it applies, how it changes a shot for a model file
    (``change_shot``, ``change_setup``), and how the hidden-effect tests hide it in synthetic data (``hide``, drawn
    from ``magnitudes`` in the ``scenario`` that shows it; reconstruct/diagnosis/synthetic.py)."""

    name: str
    title: str
    signature: str
    group: str = "drag"                       # what part of the physics
    params: tuple = ()                        # Param, ...
    magnitudes: tuple | None = None           # (low, high) of |value| (SI) the hidden-effect tests draw from
    scenario: str = "range"                   # synthetic scenario that shows it: range, tracking or rocket

    discrete: ClassVar[bool] = False
    needs_cd_table: ClassVar[bool] = False    # synthetic data: only a Cd-table projectile shows it

    # -- fitting ---------------------------------------------------------------------------------------------
    def param_list(self, ctx) -> list:
        return list(self.params)

    def all_params(self) -> list:
        """Every parameter any session could give it (what a model file may hold)."""
        return self.param_list(_EVERY_SESSION)

    def starts(self, ctx) -> list:
        """Starting vectors of the screening (one, the nominal model, unless a grid is needed)."""
        return [np.zeros(len(self.param_list(ctx)))]

    def ok(self, ctx) -> tuple[bool, str]:
        """(applies to this session, why not)."""
        return True, ""

    def apply(self, s: Setup, sel, v, ctx) -> None:
        """Change the batch's per-trajectory arrays ``s`` at ``sel`` for the parameter vector ``v``."""
        raise NotImplementedError

    def sentence(self, v, e, ctx) -> str:
        raise NotImplementedError

    # -- the model file --------------------------------------------------------------------------------------
    def change_shot(self, shot: ShotChange, fitted) -> str | None:
        """Fold the fitted values of a model file's entry into ``shot``; a note when a Shot cannot hold them."""
        return f"{self.name}: applied by simulate_with_model (a Shot cannot hold it)"

    def change_setup(self, s: Setup, fitted) -> None:
        """What simulate_with_model applies beyond the Shot (change_shot's note says so)."""

    # -- synthetic data --------------------------------------------------------------------------------------
    def draw(self, rng) -> float:
        lo, hi = self.magnitudes
        return _draw(rng, lo, hi)

    def hide(self, truth, rng) -> dict:
        """Hide the effect in the truth of a synthetic session (synthetic.py); returns its true values."""
        raise ValueError(f"no generator for {self.name!r}")


def _draw(rng, lo, hi, signed=True):
    v = rng.uniform(lo, hi)
    return v * (rng.choice([-1.0, 1.0]) if signed else 1.0)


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


def _p(name, unit, lo, hi, step, du="", df=1.0):
    return Param(name, unit, lo, hi, step, du, df)


def _err(e, k=0, f=1.0):
    return None if e is None else e[k] * f


# --- drag and air ------------------------------------------------------------------------------------------
@dataclass(kw_only=True)
class DragScale(Effect):
    def apply(self, s, sel, v, ctx):
        s.drag[sel] *= 1.0 + v[0]

    def sentence(self, v, e, ctx):
        f = v[0] * 100
        more = "more" if f > 0 else "less"
        bc = (1 / (1 + v[0]) - 1) * 100
        return (f"the bullet has {_pm(abs(f), _err(e, 0, 100), ' %', '.1f')} {more} drag than its stated "
                f"drag curve (a BC {abs(bc):.1f} % {'lower' if bc < 0 else 'higher'} than stated)")

    def change_shot(self, shot, fitted):
        shot.projectile = shot.projectile.with_drag(shot.projectile.drag.scaled(1 + fitted.values["fraction"]))

    def hide(self, truth, rng):
        f = self.draw(rng)
        truth.drag = truth.drag.scaled(1 + f)
        return {"fraction": f}


@dataclass(kw_only=True)
class DragMachShape(Effect):
    def apply(self, s, sel, v, ctx):
        s.drag[sel] *= 1.0 + v[0]
        s.mach_c1[sel] += v[1]

    def sentence(self, v, e, ctx):
        lo = max(ctx.mach_ref - 1.0, 0.5)
        at_lo = (v[0] + v[1] * (lo - ctx.mach_ref)) * 100
        return (f"the drag curve has the wrong shape against Mach: {v[0] * 100:+.1f} % at Mach {ctx.mach_ref:.2f}, "
                f"{at_lo:+.1f} % at Mach {lo:.2f} (slope {_pm(v[1] * 100, _err(e, 1, 100), ' % per Mach', '.1f')})")

    def change_shot(self, shot, fitted):
        v, p = fitted.values, shot.projectile
        m = np.arange(p.drag.grid_cd.size) * GRID_STEP
        mref = fitted.extra.get("mach_ref", 2.0)
        g = p.drag.grid_cd * (1 + v["fraction_at_ref"]) * (1 + v["slope_per_mach"] * (m - mref))
        shot.projectile = p.with_drag(DragCurve(g, p.drag.label + " (Mach-shape corrected)", p.drag.cd_alpha2))

    def hide(self, truth, rng):
        c1 = self.draw(rng)
        m = np.arange(truth.drag.grid_cd.size) * GRID_STEP
        mref = 2.0
        truth.drag = DragCurve(truth.drag.grid_cd * np.clip(1 + c1 * (m - mref), 0.3, 3.0), "truth shape")
        return {"slope_per_mach": c1}


@dataclass(kw_only=True)
class AirDensity(Effect):
    def apply(self, s, sel, v, ctx):
        s.density[sel] *= 1.0 + v[0]

    def sentence(self, v, e, ctx):
        return (f"the air was {_pm(abs(v[0]) * 100, _err(e, 0, 100), ' %', '.1f')} "
                f"{'denser' if v[0] > 0 else 'thinner'} than the stated atmosphere")

    def change_shot(self, shot, fitted):   # for a point mass the same as a drag scale
        shot.projectile = shot.projectile.with_drag(shot.projectile.drag.scaled(1 + fitted.values["fraction"]))

    def hide(self, truth, rng):   # the station pressure of the day differs from the one the session states
        f = self.draw(rng)
        truth.pressure = truth.pressure * (1 + f)
        return {"fraction": f}


# --- launch ------------------------------------------------------------------------------------------------
@dataclass(kw_only=True)
class MuzzleVelocityOffset(Effect):
    def apply(self, s, sel, v, ctx):
        s.mv[sel] += v[0]

    def sentence(self, v, e, ctx):
        return (f"the muzzle velocity was {_pm(abs(v[0]), _err(e), ' m/s', '.1f')} "
                f"{'higher' if v[0] > 0 else 'lower'} than stated")

    def change_shot(self, shot, fitted):
        shot.launch = replace(shot.launch, muzzle_velocity=shot.launch.muzzle_velocity + fitted.values["dv"])

    def hide(self, truth, rng):
        dv = self.draw(rng)
        truth.mv_mean = truth.mv_nominal + dv
        return {"dv": dv}


@dataclass(kw_only=True)
class LaunchAngleBias(Effect):
    def apply(self, s, sel, v, ctx):
        s.qe[sel] += v[0]

    def sentence(self, v, e, ctx):
        return (f"the bore pointed {_pm(abs(v[0]) / MRAD, None if e is None else e[0] / MRAD, ' mrad', '.2f')} "
                f"{'higher' if v[0] > 0 else 'lower'} than the stated elevation ({abs(v[0]) / MOA:.1f} MOA)")

    def change_shot(self, shot, fitted):
        shot.launch = replace(shot.launch, quadrant_elevation=shot.launch.quadrant_elevation + fitted.values["dqe"])

    def hide(self, truth, rng):
        truth.qe_bias = self.draw(rng)
        return {"dqe": truth.qe_bias}


@dataclass(kw_only=True)
class AzimuthBias(Effect):
    def apply(self, s, sel, v, ctx):
        s.az_bias[sel] += v[0]

    def sentence(self, v, e, ctx):
        return (f"the shots left {_pm(abs(v[0]) / MRAD, None if e is None else e[0] / MRAD, ' mrad', '.2f')} to the "
                f"{'right' if v[0] > 0 else 'left'} of the stated line of fire")

    def change_setup(self, s, fitted):   # a Shot has no lateral launch angle
        s.az_bias[:] += fitted.values["daz"]

    def hide(self, truth, rng):
        truth.az_bias = self.draw(rng)
        return {"daz": truth.az_bias}


# --- wind, earth, spin -------------------------------------------------------------------------------------
@dataclass(kw_only=True)
class WindOffset(Effect):
    """A constant wind added to the told one along one axis of the shot frame (0 tail, 1 vertical, 2 cross)."""

    axis: int

    def apply(self, s, sel, v, ctx):
        s.wind_off[sel, self.axis] += v[0]

    def sentence(self, v, e, ctx):
        w = v[0]
        if self.axis == 0:
            kind = "tailwind" if w > 0 else "headwind"
            return f"a {kind} of {_pm(abs(w), _err(e), ' m/s', '.1f')} along the line of fire"
        if self.axis == 2:
            side = "from the left" if w > 0 else "from the right"
            return f"a crosswind of {_pm(abs(w), _err(e), ' m/s', '.1f')} {side}"
        return f"an {'updraft' if w > 0 else 'downdraft'} of {_pm(abs(w), _err(e), ' m/s', '.2f')}"

    def change_shot(self, shot, fitted):
        off = [0.0, 0.0, 0.0]
        off[self.axis] = fitted.values.get(self.params[0].name, 0)
        shot.wind = constant_wind_plus(shot.wind, tuple(off))

    def hide(self, truth, rng):   # range-layered winds around the drawn mean
        w = self.draw(rng)
        truth.set_layered_wind(rng, **{("tail", "vertical", "cross")[self.axis]: w})
        return {self.params[0].name: w}


@dataclass(kw_only=True)
class Coriolis(Effect):
    def starts(self, ctx):
        return [np.array([v]) for v in (math.radians(45), math.radians(-45), 0.0, math.radians(75), math.radians(-75))]

    def apply(self, s, sel, v, ctx):
        s.lat[sel] = v[0]

    def sentence(self, v, e, ctx):
        lat = math.degrees(v[0])
        err = None if e is None else math.degrees(e[0])
        hemi = "N" if lat >= 0 else "S"
        told = ("a latitude different from the one stated" if ctx.latitude_known
                else "earth rotation, which the model ignored")
        return (f"{told}: Coriolis and Eötvös deflections of a shot fired at latitude "
                f"{_pm(abs(lat), err, '°', '.0f')}{hemi}")

    def change_shot(self, shot, fitted):
        shot.launch = replace(shot.launch, latitude=fitted.values["latitude"])

    def hide(self, truth, rng):   # fired roughly east or west, so the Eötvös effect shows too
        truth.latitude = self.draw(rng)
        truth.azimuth_deg = float(rng.choice([80.0, 100.0, 260.0, 280.0]))
        return {"latitude": truth.latitude}


@dataclass(kw_only=True)
class SpinDrift(Effect):
    def param_list(self, ctx):
        # a stated twist fixes the side (the yaw of repose lies toward it): drift the other way is not spin drift
        (p,) = self.params
        if ctx.twist_sign > 0:
            return [replace(p, lo=0.0)]
        if ctx.twist_sign < 0:
            return [replace(p, hi=0.0)]
        return [p]

    def apply(self, s, sel, v, ctx):
        s.spin_a[sel] += v[0]

    def sentence(self, v, e, ctx):
        A = v[0]
        side = "right" if A > 0 else "left"
        hand = "right-hand" if A > 0 else "left-hand"
        d = ctx.spin_drift_m
        if d is not None and np.isfinite(d):
            de = None if e is None or not A else abs(e[0] / A * d) * 100
            size = f"{_pm(abs(d) * 100, de, ' cm', '.1f')} to the {side} after {ctx.max_t:.2f} s of flight"
        else:
            size = f"lateral acceleration {abs(A) * 100:.3f} % of g to the {side} at the muzzle"
        return f"spin drift that the model ignores: {size}, as from a {hand} twist (the lift of the yaw of repose)"

    def change_setup(self, s, fitted):   # a Shot's point mass has no spin drift
        s.spin_a[:] += fitted.values["accel_over_g"]

    def hide(self, truth, rng):
        # the truth's STANAG lift factor of the modified point mass; synthetic.py adds the true drift it gives
        truth.spin_lift_factor = float(rng.uniform(*self.magnitudes))
        return {}


# --- observations ------------------------------------------------------------------------------------------
@dataclass(kw_only=True)
class TimeOffset(Effect):
    def ok(self, ctx):
        return _need(ctx.has_time, "no measured times")

    def apply(self, s, sel, v, ctx):
        s.t_shift[sel] += v[0]

    def sentence(self, v, e, ctx):
        ms = v[0] * 1e3
        return (f"the clock of the measurements runs {_pm(abs(ms), _err(e, 0, 1e3), ' ms', '.1f')} "
                f"{'late' if ms > 0 else 'early'} (its zero is not the shot's exit from the muzzle)")

    def change_shot(self, shot, fitted):
        return f"{self.name}: a correction of the measurements, not of the flight (no change to the simulation)"

    def hide(self, truth, rng):
        truth.t_offset = self.draw(rng)
        return {"dt": truth.t_offset}


# --- rocket (point-mass proxy) -----------------------------------------------------------------------------
@dataclass(kw_only=True)
class RocketFactor(Effect):
    """A factor of the point-mass rocket proxy; applies only where the session has a [motor]."""

    def ok(self, ctx):
        return _need(ctx.has_motor, "no rocket motor in the session")

    def change_shot(self, shot, fitted):
        return f"{self.name}: needs a rocket motor (point-mass rocket proxy); not applied to this shot"


@dataclass(kw_only=True)
class ThrustFactor(RocketFactor):
    def apply(self, s, sel, v, ctx):
        s.thrust_f[sel] *= 1.0 + v[0]

    def sentence(self, v, e, ctx):
        return (f"the motor delivered {_pm(abs(v[0]) * 100, _err(e, 0, 100), ' %', '.1f')} "
                f"{'more' if v[0] > 0 else 'less'} thrust than nominal (thrust factor F_b = {1 + v[0]:.4f})")

    def hide(self, truth, rng):
        f = self.draw(rng)
        truth.thrust_f = 1 + f
        return {"fraction": f}


@dataclass(kw_only=True)
class LiftFactor(RocketFactor):
    def apply(self, s, sel, v, ctx):
        s.lift_f[sel] *= 1.0 + v[0]

    def sentence(self, v, e, ctx):
        return (f"the boost-phase lift differs from nominal: lift factor F_l = {_pm(1 + v[0], _err(e), '', '.2f')} "
                "(point-mass proxy)")

    def hide(self, truth, rng):
        f = self.draw(rng)
        truth.lift_f = 1 + f
        return {"fraction": f}


@dataclass(kw_only=True)
class BoostAttitudeLag(RocketFactor):
    """The proxy pushes along its path; a real rocket pushes along its body, which leaves the launcher where the
    launcher pointed and turns toward the path as its stability allows. Off a slow rail, in the first tenths of a
    second while gravity bends the path fastest, the lagging thrust holds the path up (benchmarks/
    rocket_proxy_lag.py: a body relaxing over 40 m matches the 6-DOF rocket's burn-out at 25-45 deg)."""

    def apply(self, s, sel, v, ctx):
        s.lag_length[sel] += v[0]

    def sentence(self, v, e, ctx):
        return (f"the rocket's body, and its thrust, lag its path in the boost: the body axis follows the path over "
                f"{_pm(v[0], _err(e), ' m', '.1f')} (the proxy's thrust is along the path)")

    def hide(self, truth, rng):
        length = float(rng.uniform(*self.magnitudes))
        truth.lag_length = length
        return {"length": length}


_K_NAMES = ("k0", "k1_per_rad", "k2_per_rad2")
_K_UNITS = ("", "1/rad", "1/rad^2")


@dataclass(kw_only=True)
class DragFactorVsElevation(RocketFactor):
    """K(theta) = 1 + k0 + k1 (theta - center) + k2 (theta - center)^2, degree <= number of elevations - 1."""

    def ok(self, ctx):
        return _need(ctx.has_motor or (ctx.n_elevations >= 3 and ctx.qe_spread > math.radians(5)),
                     "needs a rocket motor, or three or more elevations spread over 5 deg")

    def param_list(self, ctx):
        degree = int(min(2, max(0, ctx.n_elevations - 1)))
        return [_p(_K_NAMES[p], _K_UNITS[p], -0.5 if p == 0 else -5.0, 1.0 if p == 0 else 5.0, 1e-3)
                for p in range(degree + 1)]

    def apply(self, s, sel, v, ctx):
        th = s.qe_told[sel] - ctx.elev_center
        k = 1.0 + v[0]
        for p in range(1, len(v)):
            k = k + v[p] * th**p
        s.drag_k[sel] *= k

    def sentence(self, v, e, ctx):
        terms = [f"{1 + v[0]:.4f}"] + [f"{v[p]:+.4f}·(θ−{ctx.elev_center:.3f})^{p}" for p in range(1, len(v))]
        return ("the drag after burn-out differs from nominal, by an amount that depends on the launch elevation: "
                f"K(θ) = {' '.join(terms)} (θ in rad)")

    def hide(self, truth, rng):
        k0 = self.draw(rng)
        k1 = rng.uniform(-0.3, 0.3)
        truth.drag_k_poly = (k0, k1)
        return {"k0": k0, "k1_per_rad": k1}


# --- unit slips (discrete: one of a list of options) -------------------------------------------------------
# radians included: a script that feeds "0.2" degrees to a trigonometric function takes them as radians
ANGLE_UNITS = {"deg": DEG, "rad": 1.0, "mrad": MRAD, "MOA": MOA, "mil": NATO_MIL}
GRAM = 1e-3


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


@dataclass(kw_only=True)
class UnitSlip(Effect):
    """A value written in one unit and read in another: the options are the possible mix-ups."""

    group: str = "units"
    discrete: ClassVar[bool] = True

    def options(self, ctx) -> list:
        raise NotImplementedError

    def all_options(self) -> list:
        """Every option any session could give (what a model file may hold)."""
        return self.options(_EVERY_SESSION)

    def param_list(self, ctx):
        return []

    def apply(self, s, sel, v, ctx):
        i = int(round(v[0]))
        if i < 0:
            return
        opt = self.options(ctx)[i]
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

    def sentence(self, v, e, ctx):
        i = int(round(v[0]))
        return self.options(ctx)[i].label if i >= 0 else "no unit slip"

    def change_shot(self, shot, fitted):
        if fitted.target == "qe":
            shot.launch = replace(shot.launch, quadrant_elevation=shot.launch.quadrant_elevation * fitted.factor)
        elif fitted.target == "mv":
            shot.launch = replace(shot.launch, muzzle_velocity=shot.launch.muzzle_velocity * fitted.factor)
        elif fitted.target == "mass":
            shot.projectile = replace(shot.projectile, mass=shot.projectile.mass * fitted.factor)
        else:   # x_obs, v_obs
            return f"{self.name}: a correction of the measurements, not of the flight (no change to the simulation)"
        return None


@dataclass(kw_only=True)
class AngleUnitSlip(UnitSlip):
    def ok(self, ctx):
        return _need(ctx.qe_spread >= 0, "")

    def options(self, ctx):
        told = sorted(ctx.qe_units) if ctx.qe_units and None not in ctx.qe_units else list(ANGLE_UNITS)
        out = []
        for a in told:
            for b in ANGLE_UNITS:
                if a != b:
                    out.append(Option(f"the elevations were in {b}, written as {a}", ANGLE_UNITS[b] / ANGLE_UNITS[a],
                                      "qe"))
        return out

    def hide(self, truth, rng):   # the session states the true angles in the wrong unit
        truth.qe_unit, true_unit = ("mrad", "MOA") if rng.random() < 0.5 else ("MOA", "mrad")
        truth.qe_factor = ANGLE_UNITS[true_unit] / ANGLE_UNITS[truth.qe_unit]
        return {"factor": truth.qe_factor}


@dataclass(kw_only=True)
class LengthUnitSlip(UnitSlip):
    def ok(self, ctx):
        return _need(ctx.has_x, "no measured ranges")

    def options(self, ctx):
        return [Option("the target distances were in yards, written as metres", YARD, "x_obs"),
                Option("the target distances were in feet, written as metres", FT, "x_obs"),
                Option("the target distances were in metres, written as yards", 1 / YARD, "x_obs"),
                Option("the target distances were in metres, written as feet", 1 / FT, "x_obs")]

    def hide(self, truth, rng):   # boards at yards, written down as metres
        truth.x_factor = YARD
        return {"factor": YARD}


@dataclass(kw_only=True)
class VelocityUnitSlip(UnitSlip):
    def options(self, ctx):
        out = [Option("the muzzle velocity was in ft/s, written as m/s", FT, "mv"),
               Option("the muzzle velocity was in m/s, written as ft/s", 1 / FT, "mv")]
        if ctx.has_v:
            out += [Option("the measured speeds were in ft/s, written as m/s", FT, "v_obs"),
                    Option("the measured speeds were in m/s, written as ft/s", 1 / FT, "v_obs")]
        return out

    def hide(self, truth, rng):   # the muzzle velocities in m/s, written down as ft/s
        truth.mv_unit = "ft/s"
        return {"factor": 1 / FT}


@dataclass(kw_only=True)
class MassUnitSlip(UnitSlip):
    needs_cd_table: ClassVar[bool] = True

    def ok(self, ctx):
        if not ctx.mass_matters:
            return False, "the drag is given as a BC: the mass cancels out of the point-mass deceleration (i = SD/BC)"
        return _need(not ctx.has_motor, "a rocket's mass changes in flight")

    def options(self, ctx):
        return [Option("the bullet mass was in grains, written as grams", GRAIN / GRAM, "mass"),
                Option("the bullet mass was in grams, written as grains", GRAM / GRAIN, "mass")]

    def hide(self, truth, rng):   # grains written as grams; only a Cd-table projectile shows it
        truth.mass_unit = "g"
        return {"factor": GRAIN / GRAM}


CATALOGUE: dict[str, Effect] = {}


def _register(e: Effect):
    CATALOGUE[e.name] = e


_register(DragScale(
    name="drag_scale", title="drag scale",
    signature="speed residuals that grow with time (the bullet slows faster or slower than modelled), drop "
              "residuals growing faster than linearly with range; nothing lateral",
    params=(_p("fraction", "", -0.5, 1.0, 1e-3, "%", 0.01),), magnitudes=(0.04, 0.15)))
_register(DragMachShape(
    name="drag_mach_shape", title="drag curve shape against Mach",
    signature="speed residuals whose rate of growth changes with Mach (small near the muzzle, large near the "
              "transonic range, or the reverse), not explained by one scale factor",
    params=(_p("fraction_at_ref", "", -0.5, 1.0, 1e-3, "%", 0.01),
            _p("slope_per_mach", "1/Mach", -1.0, 1.0, 1e-3, "%/Mach", 0.01)),
    magnitudes=(0.10, 0.30)))   # |slope| per Mach
_register(MuzzleVelocityOffset(
    name="muzzle_velocity_offset", title="muzzle velocity offset", group="launch",
    signature="a speed offset already at the muzzle that shrinks slowly downrange; drop residuals growing as x^2",
    params=(_p("dv", "m/s", -150.0, 150.0, 0.1, "m/s"),), magnitudes=(8.0, 30.0)))
_register(AirDensity(
    name="air_density", title="air density", group="air",
    signature="the same as a drag scale for one projectile: speed residuals growing with time; separable only with "
              "a second projectile type or a measured atmosphere",
    params=(_p("fraction", "", -0.3, 0.3, 1e-3, "%", 0.01),), magnitudes=(0.04, 0.12)))
_register(WindOffset(
    name="range_wind", title="range wind", group="wind", axis=0,
    signature="speed residuals growing with range like a small drag change, but with a ground-speed offset; TOF "
              "residuals; nothing lateral",
    params=(_p("tail", "m/s", -20.0, 20.0, 0.05, "m/s"),), magnitudes=(4.0, 10.0)))
_register(WindOffset(
    name="crosswind", title="crosswind", group="wind", axis=2,
    signature="lateral residuals growing as the lag time (t - x/V0): about x^2 at short range, faster at long range",
    params=(_p("cross", "m/s", -20.0, 20.0, 0.05, "m/s"),), magnitudes=(1.0, 6.0)))
_register(WindOffset(
    name="vertical_wind", title="vertical wind", group="wind", axis=1,
    signature="vertical residuals growing as the lag time, like a crosswind turned upward",
    params=(_p("vertical", "m/s", -10.0, 10.0, 0.05, "m/s"),), magnitudes=(1.0, 3.0)))
_register(Coriolis(
    name="coriolis", title="earth rotation (Coriolis)", group="earth", scenario="tracking",
    signature="lateral residuals growing as x·t (to the right in the northern hemisphere) and vertical residuals "
              "that depend on the azimuth of fire (Eötvös)",
    params=(_p("latitude", "rad", -math.pi / 2, math.pi / 2, 0.01, "deg", DEG),),
    magnitudes=(math.radians(30), math.radians(65))))
_register(SpinDrift(
    name="spin_drift", title="spin drift", group="spin", scenario="tracking",
    signature="lateral residuals toward the twist side growing faster than linearly in time (about t^1.8 for "
              "small arms) as the bullet slows, faster than an azimuth error (x) and with a different shape from a "
              "crosswind",
    params=(_p("accel_over_g", "", -0.2, 0.2, 2e-4),),
    magnitudes=(0.7, 1.4)))   # the truth's lift factor (its drift follows from the twist)
_register(LaunchAngleBias(
    name="launch_angle_bias", title="launch angle bias", group="launch",
    signature="vertical residuals proportional to range (a constant angle), the same for every shot",
    params=(_p("dqe", "rad", -0.05, 0.05, 2e-5, "mrad", MRAD),), magnitudes=(0.5e-3, 2.0e-3)))
_register(AzimuthBias(
    name="azimuth_bias", title="azimuth bias", group="launch",
    signature="lateral residuals proportional to range (a constant angle)",
    params=(_p("daz", "rad", -0.15, 0.15, 2e-5, "mrad", MRAD),), magnitudes=(0.5e-3, 2.0e-3)))
_register(TimeOffset(
    name="time_offset", title="clock offset", group="clock",
    signature="radar speed residuals that look like a shift along the time axis: largest where the speed changes "
              "fastest, none in range-anchored data",
    params=(_p("dt", "s", -1.0, 1.0, 1e-4, "ms", 1e-3),), magnitudes=(0.005, 0.05)))
_register(AngleUnitSlip(
    name="angle_unit_slip", title="angle unit slip",
    signature="everything wrong at once: elevations off by a unit factor (deg/mrad/MOA/mil) give drops off by that "
              "factor"))
_register(LengthUnitSlip(
    name="length_unit_slip", title="length unit slip",
    signature="drops and TOFs at the boards fit a different set of ranges: the ranges were in another unit"))
_register(VelocityUnitSlip(
    name="velocity_unit_slip", title="velocity unit slip",
    signature="speeds off by a factor 3.28 (ft/s against m/s) from the muzzle on"))
_register(MassUnitSlip(
    name="mass_unit_slip", title="mass unit slip",
    signature="a deceleration 15 times too large or too small: grains and grams mixed up"))
_register(ThrustFactor(
    name="thrust_factor", title="thrust factor F_b", group="rocket", scenario="rocket",
    signature="burn-out speed off in proportion to the thrust, range off accordingly",
    params=(_p("fraction", "", -0.3, 0.3, 1e-3, "%", 0.01),), magnitudes=(0.02, 0.08)))
_register(LiftFactor(
    name="lift_factor", title="lift factor F_l", group="rocket", scenario="rocket",
    signature="burn-out height off with little change of burn-out speed",
    params=(_p("fraction", "", -200.0, 200.0, 0.05),), magnitudes=(20.0, 60.0)))
_register(DragFactorVsElevation(
    name="drag_factor_vs_elevation", title="drag factor K against elevation", group="rocket", scenario="rocket",
    signature="range residuals after burn-out that change with the launch elevation (seed 000's K_i)",
    magnitudes=(0.04, 0.12)))   # |k0|
_register(BoostAttitudeLag(
    name="boost_attitude_lag", title="boost attitude lag", group="rocket", scenario="rocket",
    signature="the path droops less in the boost than with thrust along it: burn-out higher and steeper by an angle "
              "that falls as cos(QE), one lag length for every elevation",
    params=(_p("length", "m", 0.0, 300.0, 1.0),), magnitudes=(20.0, 60.0)))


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
    frozenset({"drag_mach_shape", "range_wind"}):
        "shots fired in the opposite direction (a head wind becomes a tail wind, the drag curve stays), or an "
        "anemometer reading along the line of fire",
    frozenset({"drag_mach_shape", "muzzle_velocity_offset"}):
        "a chronograph reading at the muzzle, or radar speeds close to the muzzle",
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
