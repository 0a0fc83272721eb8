"""Gyroscopic stability: Miller's twist rule (the aerodynamic Sg from CMalpha comes with 6-DOF data).

Miller (Precision Shooting, 2005): Sg = 30 m / (t^2 d^3 l (1 + l^2)) * (V/2800)^(1/3) * f_atm
with m in grains, d in inches, t twist in calibres, l length in calibres, V in ft/s, and
f_atm = (T_F + 460)/(59 + 460) * 29.92/P_inHg for air other than 59 F / 29.92 inHg.
"""

from __future__ import annotations

import numpy as np

from reconstruct.units import FT, GRAIN, INCH


def miller_sg(mass_kg, diameter_m, length_m, twist_m, velocity_mps, temperature_K=288.15, pressure_Pa=101325.0):
    m = mass_kg / GRAIN
    d = diameter_m / INCH
    t = abs(twist_m) / diameter_m
    l = length_m / diameter_m
    v = velocity_mps / FT
    temp_F = (temperature_K - 273.15) * 9 / 5 + 32
    f_atm = (temp_F + 460.0) / (59.0 + 460.0) * 101325.0 / pressure_Pa
    return 30.0 * m / (t**2 * d**3 * l * (1 + l**2)) * (v / 2800.0) ** (1 / 3) * f_atm


def miller_sg_for(projectile, velocity_mps, atmosphere) -> float | None:
    """Miller Sg for a projectile with twist and length, at the muzzle's atmosphere; None if unknown."""
    if not projectile.twist or not projectile.length:
        return None
    try:
        st = atmosphere.state(np.array([atmosphere.altitude_m]))
        T, p = float(np.ravel(st.temperature_K)[0]), float(np.ravel(st.pressure_Pa)[0])
    except Exception:
        T, p = 288.15, 101325.0
    return float(miller_sg(projectile.mass, projectile.diameter, projectile.length, projectile.twist, velocity_mps, T, p))


def stability_verdict(sg: float) -> str:
    if sg < 1.0:
        return "unstable (Sg < 1): the bullet will tumble"
    if sg < 1.3:
        return "marginal (1 < Sg < 1.3): stable in still air but yaw damps slowly; BC suffers"
    return "stable"


# ---------------------------------------------------------------------------------------------------
# Spin, aerodynamic gyroscopic stability, dynamic stability (McCoy, Modern Exterior Ballistics ch. 10)
# ---------------------------------------------------------------------------------------------------
import math as _math
from dataclasses import dataclass as _dataclass

#: Sg below which a bullet is called marginal (still air stable, but a crosswind gust or a muzzle
#: disturbance takes long to damp; Litz and McCoy use 1.3-1.5 as a practical floor).
SG_MARGINAL = 1.3


def spin_rate(muzzle_velocity, twist=None, *, twist_calibres=None, diameter=None) -> float:
    """Initial spin p0 (rad/s), sign = handedness (right-hand positive).

    Either ``twist`` as a length per turn (m, e.g. 0.3048 for 1:12 in): p0 = 2 pi V0 / twist, or, as in
    seed 003 eq. (15), the twist in calibres per turn eta with the reference diameter D:
    p0 = 2 pi V0 / (eta D). (Seed 003 writes the artillery value as "1/18 calibres per turn"; it means
    one turn in 18 calibres, eta = 18.)
    """
    if (twist is None) == (twist_calibres is None):
        raise ValueError("give exactly one of twist (m/turn) or twist_calibres (calibres/turn, with diameter)")
    if twist_calibres is not None:
        if not diameter:
            raise ValueError("a twist in calibres per turn needs the reference diameter")
        twist = twist_calibres * diameter
    if twist == 0:
        raise ValueError("twist must be non-zero")
    return 2.0 * _math.pi * muzzle_velocity / twist


def gyroscopic_sg(ix, iy, p, rho, d, v, cm_alpha):
    """McCoy's gyroscopic stability factor Sg = 2 Ix^2 p^2 / (pi rho Iy d^3 V^2 CM_alpha) (MEB eq. 10.x).

    Equal to P^2 / 4M of the linear theory; Sg <= 0 for a statically stable (CM_alpha < 0) body.
    """
    return 2.0 * ix**2 * p**2 / (_math.pi * rho * iy * d**3 * v**2 * cm_alpha)


@_dataclass
class LinearTheory:
    """McCoy's linearised pitching and yawing motion at one flight condition (MEB ch. 10).

    xi'' + (H - iP) xi' - (M + iPT) xi = -iPG   (arc length s in calibres)
    Starred coefficients C* = rho S d C / 2m; k_t^2 = Iy / m d^2, k_a^2 = Ix / m d^2.
    """

    P: float
    M: float
    H: float
    T: float
    sg: float
    sd: float
    phi_f: float        # fast-mode turning rate (rad / calibre)
    phi_s: float
    lambda_f: float     # damping exponents (1 / calibre); negative = damped
    lambda_s: float
    omega_f: float      # rad/s
    omega_s: float
    damp_f: float       # 1/s
    damp_s: float
    velocity: float
    diameter: float

    @property
    def dynamically_stable(self) -> bool:
        """1/Sg < Sd (2 - Sd): both modes damped (McCoy eq. 10.x)."""
        return self.sg > 1.0 and (1.0 / self.sg) < self.sd * (2.0 - self.sd)

    def first_max_yaw(self, yaw_rate: float) -> float:
        """First maximum yaw (rad) after a muzzle transverse rate ``yaw_rate`` (rad/s) with zero muzzle yaw:
        K_F = -K_S = xi'_0 / i(phi'_F - phi'_S), so |xi|_max = 2 |xi'_0| / (phi'_F - phi'_S) (damping neglected)."""
        return 2.0 * abs(yaw_rate) / (self.omega_f - self.omega_s)


def linear_theory(aero, mach, rho, v, p, mass) -> LinearTheory:
    d = aero.diameter
    S = _math.pi * d * d / 4
    star = rho * S * d / (2.0 * mass)
    kt2 = aero.iy / (mass * d * d)
    ka2 = aero.ix / (mass * d * d)
    c = {k: float(aero.coeff(k, mach)) for k in ("CD0", "CL_alpha", "CM_alpha0", "CMq_plus_CMalphadot")}
    cmpa = float(np.ravel(aero.cmpa(mach, 0.0))[0])
    P = aero.ix / aero.iy * p * d / v
    M = star * c["CM_alpha0"] / kt2
    H = star * (c["CL_alpha"] - c["CD0"] - c["CMq_plus_CMalphadot"] / kt2)
    T = star * (c["CL_alpha"] + cmpa / ka2)
    disc = P * P - 4.0 * M
    sg = P * P / (4.0 * M) if M != 0 else _math.inf
    sd = 2.0 * T / H if H != 0 else _math.inf
    if disc > 0:
        r = _math.sqrt(disc)
        phi_f, phi_s = 0.5 * (P + r), 0.5 * (P - r)
        # roots of z^2 + (H - iP) z - (M + iPT) = 0 to first order in H, T (McCoy eq. 10.x):
        lam_f = -0.5 * (H - P * (2 * T - H) / r)
        lam_s = -0.5 * (H + P * (2 * T - H) / r)
    else:
        phi_f = phi_s = 0.5 * P
        lam_f = lam_s = _math.nan
    k = v / d
    return LinearTheory(P, M, H, T, sg, sd, phi_f, phi_s, lam_f, lam_s, phi_f * k, phi_s * k, lam_f * k, lam_s * k, v, d)


def dynamic_verdict(sg: float, sd: float) -> str:
    if sg <= 1.0:
        return "gyroscopically unstable (Sg <= 1)"
    lim = 1.0 / sg
    if not (0.0 < sd < 2.0) or lim >= sd * (2.0 - sd):
        return f"dynamically unstable: 1/Sg = {lim:.3f} >= Sd(2-Sd) = {sd * (2 - sd):.3f}"
    return "dynamically stable"


def stability_report(projectile, muzzle_velocity, atmosphere, aero=None) -> dict:
    """Muzzle Sg (aerodynamic from CM_alpha when an aero set is known, else Miller), Sd, and warnings."""
    out: dict = {"warnings": []}
    if not projectile.twist:
        return out
    rho, a = atmosphere.density_and_sound_speed(np.array([atmosphere.altitude_m]))
    rho, a = float(rho[0]), float(a[0])
    p0 = spin_rate(muzzle_velocity, projectile.twist)
    out["spin_rad_s"] = p0
    out["spin_rps"] = p0 / (2 * _math.pi)
    miller = miller_sg_for(projectile, muzzle_velocity, atmosphere)
    if miller is not None:
        out["sg_miller"] = miller
    if aero is not None:
        lt = linear_theory(aero, muzzle_velocity / a, rho, muzzle_velocity, p0, projectile.mass)
        out.update(sg_muzzle=lt.sg, sd_muzzle=lt.sd, sg_method="aerodynamic (McCoy, CM_alpha)",
                   dynamic=dynamic_verdict(lt.sg, lt.sd),
                   fast_mode_hz=lt.omega_f / (2 * _math.pi), slow_mode_hz=lt.omega_s / (2 * _math.pi))
        if not lt.dynamically_stable:
            out["warnings"].append(f"muzzle: {out['dynamic']}")
    elif miller is not None:
        out.update(sg_muzzle=miller, sg_method="Miller twist rule")
    sg = out.get("sg_muzzle")
    if sg is not None:
        out["verdict"] = stability_verdict(sg)
        if sg < 1.0:
            out["warnings"].append(f"unstable: Sg = {sg:.2f} < 1, the bullet will tumble")
        elif sg < SG_MARGINAL:
            out["warnings"].append(f"marginal: Sg = {sg:.2f} < {SG_MARGINAL}")
    return out
