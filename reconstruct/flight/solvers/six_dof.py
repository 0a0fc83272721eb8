"""6-DOF rigid-body trajectory of a spinning, axisymmetric projectile (seed 003; McCoy MEB ch. 9).

State (N, 12), shot frame (x downrange, y up, z right), SI:
    0:3  x, y, z            position of the CG
    3:6  vx, vy, vz         CG velocity (ground-fixed axes: wind and Coriolis enter without frame terms)
    6    phi                roll angle of the body about its axis (rad; output only, it does not feed back)
    7    theta              elevation of the axis above the horizontal (rad)
    8    psi                azimuth of the axis, positive toward +z (right) (rad)
    9    p                  spin about the axis (rad/s), right-hand twist positive
    10   q, 11 r            transverse rates in the no-roll frame (rad/s)

No-roll frame (seed 003, Fig. 3; phi = 0 for the frame): x_b = (c_th c_ps, s_th, c_th s_ps) along the axis,
j_b = (-s_ps, 0, c_ps) horizontal to the right, k_b = x_b x j_b (down-ish), so (x_b, j_b, k_b) is the usual
forward-right-down triad. The body's angular velocity is w = p x_b + q j_b + r k_b; the frame turns with
Omega = -r tan(theta) x_b + q j_b + r k_b. Kinematics (seed eqs. 6-8 with d/dt instead of D/V d/ds):
    phi' = p + r tan(theta),  theta' = q,  psi' = r / cos(theta)
Euler's equations for Iyy = Izz in that frame (seed eqs. 12-14):
    p' = Mx / Ix,  q' = My / Iy - (Ix/Iy) p r - r^2 tan(theta),  r' = Mz / Iy + (Ix/Iy) p q + q r tan(theta)
Seed 003 integrates u, v, w in the no-roll frame with u ~ V and small-angle simplifications; here the
velocity is kept in ground axes and the forces are McCoy's full vector forms (MEB ch. 9), with
V = v - wind, alpha_t = angle between V and x_b, S = pi d^2 / 4, q_d = rho S / 2:
    drag        F = -q_d CD V V,           CD = CD0 + CD_delta2 sin^2(alpha_t)
    lift        F =  q_d CL_alpha [V^2 x_b - (V . x_b) V]
    Magnus      F =  q_d d p CNp_alpha (x_b x V)
    overturning M =  q_d d CM_alpha V (V x x_b),          CM_alpha = CM_alpha0 + CM_alpha2 sin^2(alpha_t)
    damping     M =  q_d d^2 (CMq + CMalpha_dot) V (q j_b + r k_b)
    roll damp.  M =  q_d d^2 Clp V p x_b
    Magnus mom. M =  q_d d^2 p CMp_alpha [V - (V . x_b) x_b] = q_d d^2 p CMp_alpha [x_b x (V x x_b)]
plus gravity (0, -g, 0) and Coriolis -2 Omega_E x v. The frame is singular only for a vertical axis
(|theta| = 90 deg), which small-arms and artillery fire up to ~80 deg QE never reach; the tests check
the formulation against angular-momentum conservation, McCoy's linear theory and the point-mass model.

Two engines share these equations: ``SixDof`` (a batched numpy rhs for the shared integrator) and a
numba kernel (fixed-step RK4 loop compiled once, cached on disk) for speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reconstruct.physics import aero as aeromod
from reconstruct.errors import InputError
from reconstruct.flight.integrate import integrate
from reconstruct.flight.trajectory import Trajectory, summarize
from reconstruct.physics.environment import Environment  # noqa: F401 -- the one environment; re-exported here
from reconstruct.flight.integrate import Event
from reconstruct.physics.stability import linear_theory
from reconstruct.projectiles.bullets import aero_for_projectile, rocket_for_projectile
from reconstruct.projectiles.rocket import Factors
from reconstruct.physics.stability import spin_rate

try:  # numba is optional: without it the numpy engine is used
    from numba import njit
    HAVE_NUMBA = True
except Exception:  # pragma: no cover
    HAVE_NUMBA = False

    def njit(*a, **k):
        def wrap(f):
            return f
        return wrap(a[0]) if a and callable(a[0]) else wrap

STATE = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")
I_CD0, I_CDD2, I_CLA, I_CLA2, I_CMA0, I_CMA2, I_CMQ, I_CLP, I_CMPA, I_CNPA = range(10)


def _pack(aero: aeromod.AeroSet, mass: float, env: Environment):
    grid, vals = aero.packed()
    um, mM, mA, mV = aero.packed_yaw("CMp_alpha")
    un, nM, nA, nV = aero.packed_yaw("CNp_alpha")
    d = aero.diameter
    parts = (grid, vals, mM, mA, mV, nM, nA, nV, env.rho, env.a, env.wind_starts, env.wind_vecs)
    offsets = np.cumsum([0] + [a.size for a in parts])[:-1]
    P = np.array([mass, d, math.pi * d * d / 4, aero.ix, aero.iy, env.gravity,
                  env.omega[0], env.omega[1], env.omega[2], 1.0 if env.coriolis else 0.0,
                  float(um), float(un), env.z0, env.dz, float(env.wind_kind)]
                 + [float(o) for o in offsets]                                     # P[15:27]: where each part starts
                 + [float(grid.size), float(vals.shape[1]), float(mM.size), float(mA.shape[1]), float(nM.size),
                    float(nA.shape[1]), float(env.rho.size), float(env.wind_starts.size)])   # P[27:35]: sizes
    T = np.concatenate([np.ascontiguousarray(a, float).ravel() for a in parts])
    return P, T


# ---------------------------------------------------------------------------------------------------
# numpy engine: batched rhs for reconstruct.flight.integrate
# ---------------------------------------------------------------------------------------------------

def _attitude_rates(dy, y, p, q, r, Mx, My, Mz, ix, iy):
    """Euler-angle and body-rate rows (6-11) of the no-roll-frame equations (seed 003), shared by bullet and rocket."""
    tt = np.tan(y[:, 7])
    dy[:, 6] = p + r * tt
    dy[:, 7] = q
    dy[:, 8] = r / np.cos(y[:, 7])
    dy[:, 9] = Mx / ix
    dy[:, 10] = My / iy - (ix / iy) * p * r - r * r * tt
    dy[:, 11] = Mz / iy + (ix / iy) * p * q + q * r * tt
    return dy

class SixDof:
    """Batched derivative function, state layout as in the module docstring."""

    def __init__(self, aero: aeromod.AeroSet, mass: float, env: Environment, wind_offset=None):
        """``wind_offset`` (N, 3), shot frame: a constant wind per trajectory added to the environment's wind."""
        self.aero, self.mass, self.env = aero, float(mass), env
        self.wind_offset = None if wind_offset is None else np.asarray(wind_offset, float)
        self.grid, self.vals = aero.packed()
        self.d = aero.diameter
        self.S = math.pi * self.d ** 2 / 4
        self.cmpa_tab = aero.yaw_tables.get("CMp_alpha")
        self.cnpa_tab = aero.yaw_tables.get("CNp_alpha")

    def _atm(self, h):
        e = self.env
        u = np.clip((h - e.z0) / e.dz, 0.0, e.rho.size - 1.000001)
        i = u.astype(np.intp)
        f = u - i
        return e.rho[i] + f * (e.rho[i + 1] - e.rho[i]), e.a[i] + f * (e.a[i + 1] - e.a[i])

    def _wind(self, pos):
        e = self.env
        if e.wind_kind == 0:
            return np.broadcast_to(e.wind_vecs[0], pos.shape)
        c = pos[:, 0] if e.wind_kind == 1 else pos[:, 1]
        j = np.clip(np.searchsorted(e.wind_starts, c, side="right") - 1, 0, e.wind_starts.size - 1)
        return e.wind_vecs[j]

    def coefficients(self, mach):
        return aeromod.AeroSet.lookup_packed(self.grid, self.vals, mach)

    def axis(self, y):
        """x_b, the body axis (N, 3): the first of kinematics() alone."""
        th, ps = y[:, 7], y[:, 8]
        ct = np.cos(th)
        return np.stack([ct * np.cos(ps), np.sin(th), ct * np.sin(ps)], 1)

    def kinematics(self, y):
        th, ps = y[:, 7], y[:, 8]
        ct, st, cp, sp = np.cos(th), np.sin(th), np.cos(ps), np.sin(ps)
        xb = np.stack([ct * cp, st, ct * sp], 1)
        jb = np.stack([-sp, np.zeros_like(sp), cp], 1)
        kb = np.stack([st * cp, -ct, st * sp], 1)
        return xb, jb, kb

    def air_velocity(self, y, idx=None):
        """v - wind of the states ``y`` of the trajectories ``idx`` (their wind offsets; all rows when None)."""
        u = y[:, 3:6] - self._wind(y[:, 0:3])
        if self.wind_offset is not None:
            u = u - (self.wind_offset if idx is None else self.wind_offset[idx])
        return u

    def alpha_total(self, y, idx=None):
        return self.air_and_attack(y, idx)[2]

    def air_and_attack(self, y, idx=None):
        """(air velocity (N, 3), its magnitude (N,), total angle of attack (N,) rad) in one pass over the states."""
        xb = self.axis(y)
        u = self.air_velocity(y, idx)
        V = np.linalg.norm(u, axis=1)
        return u, V, np.arccos(np.clip(np.einsum("ij,ij->i", u, xb) / V, -1.0, 1.0))

    def mach(self, y, idx=None):
        _, a = self._atm(y[:, 1])
        return np.linalg.norm(self.air_velocity(y, idx), axis=1) / a

    def __call__(self, t, y, idx):
        m, d, S = self.mass, self.d, self.S
        ix, iy = self.aero.ix, self.aero.iy
        xb, jb, kb = self.kinematics(y)
        ua = self.air_velocity(y, idx)
        V2 = np.einsum("ij,ij->i", ua, ua)
        V = np.sqrt(V2)
        rho, a = self._atm(y[:, 1])
        mach = V / a
        ux = np.einsum("ij,ij->i", ua, xb)            # V . x_b = V cos(alpha_t)
        ca = np.clip(ux / V, -1.0, 1.0)
        s2 = np.maximum(1.0 - ca * ca, 0.0)           # sin^2(alpha_t)
        C = self.coefficients(mach)
        a2deg = np.degrees(np.arctan2(np.sqrt(s2), ca)) ** 2
        cmpa = self.cmpa_tab(mach, a2deg) if self.cmpa_tab is not None else C[:, I_CMPA]
        cnpa = self.cnpa_tab(mach, a2deg) if self.cnpa_tab is not None else C[:, I_CNPA]
        p, q, r = y[:, 9], y[:, 10], y[:, 11]
        qd = 0.5 * rho * S
        cd = C[:, I_CD0] + C[:, I_CDD2] * s2
        cla = C[:, I_CLA] + C[:, I_CLA2] * s2
        cma = C[:, I_CMA0] + C[:, I_CMA2] * s2
        xv = np.cross(xb, ua)                        # x_b x V
        F = (-(qd * cd * V)[:, None] * ua
             + (qd * cla)[:, None] * (V2[:, None] * xb - ux[:, None] * ua)
             + (qd * d * p * cnpa)[:, None] * xv)
        dy = np.empty_like(y)
        dy[:, 0:3] = y[:, 3:6]
        dy[:, 3:6] = F / m
        dy[:, 4] -= self.env.gravity
        if self.env.coriolis:
            dy[:, 3:6] -= 2.0 * np.cross(self.env.omega, y[:, 3:6])
        wt = q[:, None] * jb + r[:, None] * kb
        M = ((-qd * d * cma * V)[:, None] * xv                                  # V x x_b = -(x_b x V)
             + (qd * d * d * C[:, I_CMQ] * V)[:, None] * wt
             + (qd * d * d * C[:, I_CLP] * V * p)[:, None] * xb
             + (qd * d * d * p * cmpa)[:, None] * (ua - ux[:, None] * xb))
        Mx = np.einsum("ij,ij->i", M, xb)
        My = np.einsum("ij,ij->i", M, jb)
        Mz = np.einsum("ij,ij->i", M, kb)
        return _attitude_rates(dy, y, p, q, r, Mx, My, Mz, ix, iy)


# ---------------------------------------------------------------------------------------------------
# numba engine: the same equations, scalar, inside a compiled RK4 loop
# ---------------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _seg(T, o, n, x):
    """Segment of the ascending grid T[o:o+n] holding x, and the fraction in it (0 at or beyond the ends)."""
    if x <= T[o] or n == 1:
        return 0, 0.0
    if x >= T[o + n - 1]:
        return n - 1, 0.0
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if T[o + mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo, (x - T[o + lo]) / (T[o + lo + 1] - T[o + lo])


@njit(cache=True, inline="always")
def _yaw_row(T, oa, ov, K, j, a2):
    """Row j of a yaw table (alpha^2 at T[oa:], values at T[ov:], K columns) at alpha^2 = a2."""
    a = oa + j * K
    v = ov + j * K
    if a2 <= T[a]:
        return T[v]
    for k in range(K - 1):
        if a2 <= T[a + k + 1]:
            w = (a2 - T[a + k]) / (T[a + k + 1] - T[a + k])
            return T[v + k] + w * (T[v + k + 1] - T[v + k])
    return T[v + K - 1]


@njit(cache=True, inline="always")
def _yaw_nb(T, om, nm, oa, ov, K, mach, a2):
    """A (Mach, alpha^2) table (Mach grid at T[om:om+nm]): linear in alpha^2 along each Mach row, then in Mach."""
    j, f = _seg(T, om, nm, mach)
    v0 = _yaw_row(T, oa, ov, K, j, a2)
    if f == 0.0:
        return v0
    return v0 + f * (_yaw_row(T, oa, ov, K, j + 1, a2) - v0)


@njit(cache=True, inline="always")
def _deriv_nb(y, D, j, P, T):
    """The derivative of the state y into row j of D; P the scalars, T every table in one array (_pack): an
    array handed to an inlined function is reference-counted at each call, which for 13 table arrays cost half
    the step."""
    m, d, S, ix, iy, g = P[0], P[1], P[2], P[3], P[4], P[5]
    th, ps = y[7], y[8]
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ps), math.sin(ps)
    x0, x1, x2 = ct * cp, st, ct * sp
    j0, j2 = -sp, cp
    k0, k1, k2 = st * cp, -ct, st * sp
    # wind
    wk = int(P[14])
    ows, owv = int(P[25]), int(P[26])
    if wk == 0:
        w0, w1, w2 = T[owv], T[owv + 1], T[owv + 2]
    else:
        c = y[0] if wk == 1 else y[1]
        jw = 0
        for i in range(int(P[34])):
            if T[ows + i] <= c:
                jw = i
        w0, w1, w2 = T[owv + 3 * jw], T[owv + 3 * jw + 1], T[owv + 3 * jw + 2]
    u0, u1, u2 = y[3] - w0, y[4] - w1, y[5] - w2
    V2 = u0 * u0 + u1 * u1 + u2 * u2
    V = math.sqrt(V2)
    # atmosphere
    uu = (y[1] - P[12]) / P[13]
    nz = int(P[33])
    if uu < 0.0:
        uu = 0.0
    if uu > nz - 1.000001:
        uu = nz - 1.000001
    ia = int(uu)
    fa = uu - ia
    orh = int(P[23]) + ia
    oas = int(P[24]) + ia
    rho = T[orh] + fa * (T[orh + 1] - T[orh])
    a = T[oas] + fa * (T[oas + 1] - T[oas])
    mach = V / a
    ux = u0 * x0 + u1 * x1 + u2 * x2
    ca = ux / V
    if ca > 1.0:
        ca = 1.0
    if ca < -1.0:
        ca = -1.0
    s2 = 1.0 - ca * ca
    if s2 < 0.0:
        s2 = 0.0
    i, f = _seg(T, int(P[15]), int(P[27]), mach)
    nv = int(P[28])
    v = int(P[16]) + i * nv         # row i of the coefficient table
    w = v + nv                      # row i + 1
    if f == 0.0:
        cd0 = T[v + 0]; cdd2 = T[v + 1]; cla = T[v + 2]; cla2 = T[v + 3]; cma0 = T[v + 4]
        cma2 = T[v + 5]; cmq = T[v + 6]; clp = T[v + 7]; cmpa = T[v + 8]; cnpa = T[v + 9]
    else:
        cd0 = T[v + 0] + f * (T[w + 0] - T[v + 0])
        cdd2 = T[v + 1] + f * (T[w + 1] - T[v + 1])
        cla = T[v + 2] + f * (T[w + 2] - T[v + 2])
        cla2 = T[v + 3] + f * (T[w + 3] - T[v + 3])
        cma0 = T[v + 4] + f * (T[w + 4] - T[v + 4])
        cma2 = T[v + 5] + f * (T[w + 5] - T[v + 5])
        cmq = T[v + 6] + f * (T[w + 6] - T[v + 6])
        clp = T[v + 7] + f * (T[w + 7] - T[v + 7])
        cmpa = T[v + 8] + f * (T[w + 8] - T[v + 8])
        cnpa = T[v + 9] + f * (T[w + 9] - T[v + 9])
    if P[10] > 0.0 or P[11] > 0.0:
        ad = math.degrees(math.atan2(math.sqrt(s2), ca))
        a2d = ad * ad
        if P[10] > 0.0:
            cmpa = _yaw_nb(T, int(P[17]), int(P[29]), int(P[18]), int(P[19]), int(P[30]), mach, a2d)
        if P[11] > 0.0:
            cnpa = _yaw_nb(T, int(P[20]), int(P[31]), int(P[21]), int(P[22]), int(P[32]), mach, a2d)
    p, q, r = y[9], y[10], y[11]
    qd = 0.5 * rho * S
    cd = cd0 + cdd2 * s2
    cl = cla + cla2 * s2
    cma = cma0 + cma2 * s2
    # x_b x V
    c0 = x1 * u2 - x2 * u1
    c1 = x2 * u0 - x0 * u2
    c2 = x0 * u1 - x1 * u0
    fd = -qd * cd * V
    fl = qd * cl
    fm = qd * d * p * cnpa
    D[j, 0] = y[3]
    D[j, 1] = y[4]
    D[j, 2] = y[5]
    D[j, 3] = (fd * u0 + fl * (V2 * x0 - ux * u0) + fm * c0) / m
    D[j, 4] = (fd * u1 + fl * (V2 * x1 - ux * u1) + fm * c1) / m - g
    D[j, 5] = (fd * u2 + fl * (V2 * x2 - ux * u2) + fm * c2) / m
    if P[9] > 0.0:
        o0, o1, o2 = P[6], P[7], P[8]
        D[j, 3] -= 2.0 * (o1 * y[5] - o2 * y[4])
        D[j, 4] -= 2.0 * (o2 * y[3] - o0 * y[5])
        D[j, 5] -= 2.0 * (o0 * y[4] - o1 * y[3])
    mo = -qd * d * cma * V
    mq = qd * d * d * cmq * V
    mp = qd * d * d * clp * V * p
    mg = qd * d * d * p * cmpa
    wt0 = q * j0 + r * k0
    wt1 = r * k1
    wt2 = q * j2 + r * k2
    M0 = mo * c0 + mq * wt0 + mp * x0 + mg * (u0 - ux * x0)
    M1 = mo * c1 + mq * wt1 + mp * x1 + mg * (u1 - ux * x1)
    M2 = mo * c2 + mq * wt2 + mp * x2 + mg * (u2 - ux * x2)
    Mx = M0 * x0 + M1 * x1 + M2 * x2
    My = M0 * j0 + M2 * j2
    Mz = M0 * k0 + M1 * k1 + M2 * k2
    tt = math.tan(th)
    D[j, 6] = p + r * tt
    D[j, 7] = q
    D[j, 8] = r / ct
    D[j, 9] = Mx / ix
    D[j, 10] = My / iy - (ix / iy) * p * r - r * r * tt
    D[j, 11] = Mz / iy + (ix / iy) * p * q + q * r * tt


@njit(cache=True)
def _herm(y0, f0, y1, f1, h, th, out):
    h00 = 2 * th ** 3 - 3 * th ** 2 + 1
    h10 = th ** 3 - 2 * th ** 2 + th
    h01 = -2 * th ** 3 + 3 * th ** 2
    h11 = th ** 3 - th ** 2
    for c in range(y0.size):
        out[c] = h00 * y0[c] + h10 * h * f0[c] + h01 * y1[c] + h11 * h * f1[c]


@njit(cache=True)
def _root(y0, f0, y1, f1, h, comp, offset, tmp):
    """theta in [0, 1] where the Hermite interpolant of component comp crosses -offset (bisection)."""
    lo, hi = 0.0, 1.0
    g_lo = y0[comp] + offset
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        _herm(y0, f0, y1, f1, h, mid, tmp)
        gm = tmp[comp] + offset
        if (gm > 0.0) == (g_lo > 0.0):
            lo = mid
            g_lo = gm
        else:
            hi = mid
    return 0.5 * (lo + hi)


@njit(cache=True)
def _run_one(y0, dt, t_max, x_max, h_ground, record, P, T,
             ev_t, ev_y, cap0=1024):
    """RK4 from y0 until ground / max range / t_max. ev_t (3,), ev_y (3, 12): level, apex, end.
    ``record``: 0 nothing, 1 the time and state of every step, 2 also its derivative (for the Hermite dense output);
    ``cap0`` rows are allocated first (the expected step count: fewer copies as the record grows).
    Returns (status, n_rec, ts, ys, fs); status 1 ground, 2 max range, 0 t_max, -2 non-finite.
    One derivative call site in the step loop (inlined: the tables are not reference-counted per call)."""
    k = y0.size
    y = y0.copy()
    K = np.empty((5, k))     # the derivative at the step's start (f0), at the three stages (k2, k3, k4), at its end (f1)
    f0 = K[0]
    f1 = K[4]
    yt = np.empty(k)
    y1 = np.empty(k)
    tmp = np.empty(k)
    cap = max(cap0, 16) if record else 1
    fcap = cap if record == 2 else 1
    ts = np.empty(cap)
    ys = np.empty((cap, k))
    fs = np.empty((fcap, k))
    _deriv_nb(y, K, 0, P, T)
    n = 0
    t = 0.0
    if record:
        ts[0] = t
        for c in range(k):
            ys[0, c] = y[c]
        if record == 2:
            for c in range(k):
                fs[0, c] = f0[c]
        n = 1
    for c in range(3):
        ev_t[c] = np.nan
    status = 0
    while t < t_max - 1e-12:
        h = dt if t + dt <= t_max else t_max - t
        ok = True
        for s in range(4):
            if s < 3:      # the stages: y + h/2 f0, y + h/2 k2, y + h k3
                hs = h if s == 2 else 0.5 * h
                for c in range(k):
                    yt[c] = y[c] + hs * K[s, c]
            else:          # the step's end, and its derivative f1 (the next step's f0)
                for c in range(k):
                    y1[c] = y[c] + h / 6.0 * (K[0, c] + 2.0 * K[1, c] + 2.0 * K[2, c] + K[3, c])
                    if not math.isfinite(y1[c]):
                        ok = False
                    yt[c] = y1[c]
                if not ok:
                    break
            _deriv_nb(yt, K, s + 1, P, T)
        if not ok:
            status = -2
            break
        stop = -1.0
        # level: height back to the muzzle's (falling)
        if math.isnan(ev_t[0]) and y[1] > 0.0 and y1[1] <= 0.0:
            th = _root(y, f0, y1, f1, h, 1, 0.0, tmp)
            _herm(y, f0, y1, f1, h, th, tmp)
            ev_t[0] = t + th * h
            ev_y[0] = tmp
        if math.isnan(ev_t[1]) and y[4] > 0.0 and y1[4] <= 0.0:
            th = _root(y, f0, y1, f1, h, 4, 0.0, tmp)
            _herm(y, f0, y1, f1, h, th, tmp)
            ev_t[1] = t + th * h
            ev_y[1] = tmp
        if y[1] + h_ground > 0.0 and y1[1] + h_ground <= 0.0:
            stop = _root(y, f0, y1, f1, h, 1, h_ground, tmp)
            status = 1
        if x_max > 0.0 and y[0] < x_max and y1[0] >= x_max:
            thx = _root(y, f0, y1, f1, h, 0, -x_max, tmp)
            if stop < 0.0 or thx < stop:
                stop = thx
                status = 2
        if stop >= 0.0:
            _herm(y, f0, y1, f1, h, stop, tmp)
            t_stop = t + stop * h
            # the last recorded step ends at the stop point (its end derivative from the rhs there)
            for c in range(k):
                y1[c] = tmp[c]
            _deriv_nb(y1, K, 4, P, T)
            t = t_stop
        else:
            t = t + h
        if record:
            if n >= cap:
                cap2 = cap * 2
                ts2 = np.empty(cap2)
                ys2 = np.empty((cap2, k))
                ts2[:n] = ts[:n]
                ys2[:n] = ys[:n]
                ts, ys, cap = ts2, ys2, cap2
                if record == 2:
                    fs2 = np.empty((cap2, k))
                    fs2[:n] = fs[:n]
                    fs = fs2
            ts[n] = t
            for c in range(k):
                ys[n, c] = y1[c]
            if record == 2:
                for c in range(k):
                    fs[n, c] = f1[c]
            n += 1
        for c in range(k):
            y[c] = y1[c]
            f0[c] = f1[c]
        if stop >= 0.0:
            break
    ev_t[2] = t
    ev_y[2] = y
    return status, n, ts, ys, fs


@njit(cache=True)
def _run_batch(Y0, dt, t_max, x_max, h_ground, P, T):
    N, k = Y0.shape
    EV_T = np.empty((N, 3))
    EV_Y = np.empty((N, 3, k))
    ST = np.empty(N, np.int64)
    for i in range(N):
        st, n, ts, ys, fs = _run_one(Y0[i], dt, t_max, x_max, h_ground, 0, P, T, EV_T[i], EV_Y[i])
        ST[i] = st
    return ST, EV_T, EV_Y


# ---------------------------------------------------------------------------------------------------
# Set-up from a Shot
# ---------------------------------------------------------------------------------------------------
def initial_state(muzzle_velocity, quadrant_elevation, spin, muzzle_yaw=(0.0, 0.0), muzzle_yaw_rate=(0.0, 0.0),
                  n=None) -> np.ndarray:
    """(N, 12) initial states. ``muzzle_yaw`` = (pitch, yaw) of the axis relative to the velocity (rad, nose up,
    nose right); ``muzzle_yaw_rate`` = (q0, r0) transverse rates (rad/s) in the no-roll frame (q0 > 0 pitches the
    nose up, r0 > 0 turns it right). Arrays of length N broadcast."""
    args = [np.atleast_1d(np.asarray(a, float)) for a in (muzzle_velocity, quadrant_elevation, spin)]
    yaw = np.atleast_2d(np.asarray(muzzle_yaw, float))
    rate = np.atleast_2d(np.asarray(muzzle_yaw_rate, float))
    N = n or max(a.shape[0] for a in args + [yaw, rate])
    v0, qe, p0 = (np.broadcast_to(a, (N,)) for a in args)
    yaw = np.broadcast_to(yaw, (N, 2))
    rate = np.broadcast_to(rate, (N, 2))
    y = np.zeros((N, 12))
    y[:, 3] = v0 * np.cos(qe)
    y[:, 4] = v0 * np.sin(qe)
    y[:, 7] = qe + yaw[:, 0]
    y[:, 8] = yaw[:, 1]
    y[:, 9] = p0
    y[:, 10] = rate[:, 0]
    y[:, 11] = rate[:, 1]
    return y


def auto_dt(aero, mass, v0, p0, rho=1.225, steps_per_cycle: float = 25.0) -> float:
    """RK4 step that puts ``steps_per_cycle`` steps in one period of the fastest angular motion at the muzzle:
    the nutation bound Ix p / Iy (>= omega_fast) or, for a slowly spinning body, the pitch frequency
    sqrt(rho S d V^2 |CM_alpha| / 2 Iy)."""
    d = aero.diameter
    S = math.pi * d * d / 4
    w_nut = aero.ix * abs(p0) / aero.iy
    w_pitch = math.sqrt(rho * S * d * v0 ** 2 * abs(float(aero.coeff("CM_alpha0", v0 / 340.0))) / (2 * aero.iy))
    w = max(w_nut, w_pitch, 1.0)
    return min(2 * math.pi / (steps_per_cycle * w), 2e-3)


def _launch_attr(shot, name, default):
    v = getattr(shot.launch, name, None)
    return default if v is None else v


@dataclass
class SixDofRun:
    """Everything simulate_6dof needs, resolved from a Shot."""

    aero: aeromod.AeroSet
    mass: float
    env: Environment
    y0: np.ndarray
    dt: float
    t_max: float
    x_max: float
    h_ground: float


def prepare(shot, aero=None, *, muzzle_yaw=None, muzzle_yaw_rate=None, spin=None, dt=None,
            steps_per_cycle: float = 25.0, max_time=None) -> SixDofRun:
    a = aero_for_projectile(shot.projectile, aero)
    proj = shot.projectile
    if abs(a.diameter - proj.diameter) > 0.02 * proj.diameter:
        raise InputError(shot.source, "projectile.diameter",
                         f"the aero set's reference diameter {a.diameter * 1e3:.2f} mm (within 2 %)",
                         f"{proj.diameter * 1e3:.2f} mm")
    v0 = shot.launch.muzzle_velocity
    if spin is None:
        if not proj.twist:
            raise InputError(shot.source, "projectile.twist", "a twist (6-DOF needs the spin)", None)
        spin = spin_rate(v0, proj.twist)
    yaw = muzzle_yaw if muzzle_yaw is not None else _launch_attr(shot, "muzzle_yaw", (0.0, 0.0))
    rate = muzzle_yaw_rate if muzzle_yaw_rate is not None else _launch_attr(shot, "muzzle_yaw_rate", (0.0, 0.0))
    if np.isscalar(yaw):
        yaw = (0.0, float(yaw))
    if np.isscalar(rate):
        rate = (0.0, float(rate))
    env = Environment.from_shot_parts(shot.atmosphere, shot.wind, shot.model.gravity, shot.launch.latitude,
                                      shot.launch.azimuth)
    y0 = initial_state(v0, shot.launch.quadrant_elevation, spin, yaw, rate)
    rho0 = float(shot.atmosphere.density_and_sound_speed(np.array([shot.atmosphere.altitude_m]))[0][0])
    if dt is None:
        dt = auto_dt(a, proj.mass, v0, spin, rho0, steps_per_cycle)
    m = shot.model
    x_max = m.max_range if m.max_range is not None else (max(m.ranges) if m.ranges else 0.0)
    return SixDofRun(a, proj.mass, env, y0, float(dt), float(max_time or m.max_time), float(x_max or 0.0),
                     float(shot.launch.muzzle_height))


class _Dense:
    """Cubic Hermite output between recorded RK4 steps (the same continuous extension as the integrator)."""

    def __init__(self, ts, ys, fs):
        self.ts, self.ys, self.fs = ts, ys, fs

    def __call__(self, times):
        times = np.atleast_1d(np.asarray(times, float))
        j = np.clip(np.searchsorted(self.ts, times, side="right") - 1, 0, self.ts.size - 2)
        h = self.ts[j + 1] - self.ts[j]
        th = np.where(h > 0, (times - self.ts[j]) / np.where(h > 0, h, 1.0), 0.0)[:, None]
        hh = h[:, None]
        h00 = 2 * th ** 3 - 3 * th ** 2 + 1
        h10 = th ** 3 - 2 * th ** 2 + th
        h01 = -2 * th ** 3 + 3 * th ** 2
        h11 = th ** 3 - th ** 2
        return h00 * self.ys[j] + h10 * hh * self.fs[j] + h01 * self.ys[j + 1] + h11 * hh * self.fs[j + 1]


def _expected_steps(r: SixDofRun) -> int:
    """Rows to allocate first for the record of every step: to max_range at twice the muzzle's time (a bullet at
    1000 m has lost about half its speed), else 1024 (the record doubles as it grows)."""
    vx = abs(float(r.y0[0, 3]))
    if r.x_max > 0 and vx > 0:
        return int(min(2.0 * r.x_max / (vx * r.dt), r.t_max / r.dt, 1 << 17)) + 16
    return 1024


def run(r: SixDofRun, engine: str = "auto", record: bool = True, dense: bool = True):
    """Integrate one trajectory: (status, events dict name -> (t, y) or None, dense or None, t_end, y_end, rhs, ts, ys).
    ``record``: keep every step (ts, ys); ``dense``: also the Hermite dense output between them (the steps'
    derivatives are kept for it)."""
    rhs = SixDof(r.aero, r.mass, r.env)
    if engine == "auto":
        engine = "numba" if HAVE_NUMBA else "numpy"
    if engine == "numba":
        if not HAVE_NUMBA:
            raise RuntimeError("numba is not installed; use engine='numpy'")
        ev_t = np.empty(3)
        ev_y = np.empty((3, 12))
        mode = (2 if dense else 1) if record else 0
        st, n, ts, ys, fs = _run_one(r.y0[0], r.dt, r.t_max, r.x_max, r.h_ground, mode,
                                     *_pack(r.aero, r.mass, r.env), ev_t, ev_y, _expected_steps(r) if record else 1)
        dense = _Dense(ts[:n], ys[:n], fs[:n]) if record and dense else None
        ev = {name: ((ev_t[c], ev_y[c]) if np.isfinite(ev_t[c]) else None) for c, name in enumerate(("level", "apex"))}
        return st, ev, dense, float(ev_t[2]), ev_y[2].copy(), rhs, (ts[:n] if record else None), (ys[:n] if record else None)
    if engine != "numpy":
        raise ValueError(f"engine {engine!r}: 'auto', 'numba' or 'numpy'")
    events = [Event("level", lambda t, y, i: y[:, 1], direction=-1),
              Event("apex", lambda t, y, i: y[:, 4], direction=-1),
              Event("ground", lambda t, y, i: y[:, 1] + r.h_ground, terminal=True, direction=-1)]
    if r.x_max:
        events.append(Event("max_range", lambda t, y, i: y[:, 0] - r.x_max, terminal=True, direction=1))
    sol = integrate(rhs, 0.0, r.y0, r.t_max, method="rk4", dt=r.dt, events=events, record=record)
    ev = {}
    for name in ("level", "apex"):
        h = sol.events[name]
        ev[name] = (h.t[0], h.y[0]) if h.found[0] else None
    st = {1: 1, 0: 0, -1: 0}[int(sol.status[0])]
    if st == 1 and sol.terminal_event[0] >= 0 and events[sol.terminal_event[0]].name == "max_range":
        st = 2
    dense = None
    ts = ys = None
    if record:
        ts, ys = sol.trajectory(0)
        dense = lambda times, sol=sol: sol.sample(0, times)  # noqa: E731
    return st, ev, dense, float(sol.t[0]), sol.y[0].copy(), rhs, ts, ys


def extras(rhs: SixDof, states: np.ndarray, air=None) -> dict:
    """Per-point output columns: total angle of attack, spin, Euler angles, yaw components (deg, rev/s).
    ``air``: rhs.air_and_attack(states) when the caller has it already."""
    v, _, at = air if air is not None else rhs.air_and_attack(states)
    path_el = np.arctan2(v[:, 1], np.hypot(v[:, 0], v[:, 2]))
    path_az = np.arctan2(v[:, 2], v[:, 0])
    return {
        "alpha_total_deg": np.degrees(at),
        "spin_rps": states[:, 9] / (2 * math.pi),
        "pitch_deg": np.degrees(states[:, 7]),
        "yaw_deg": np.degrees(states[:, 8]),
        "roll_deg": np.degrees(np.mod(states[:, 6], 2 * math.pi)),
        "alpha_deg": np.degrees(states[:, 7] - path_el),             # pitch of the axis above the velocity
        "beta_deg": np.degrees(states[:, 8] - path_az),              # axis right of the velocity
        "q_rad_s": states[:, 10],
        "r_rad_s": states[:, 11],
    }


def first_max(t, values):
    """First local maximum of a sampled signal: (t, value) or (nan, nan)."""
    v = np.asarray(values)
    if v.size < 3:
        return math.nan, math.nan
    peaks = np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] > v[2:]))
    if peaks.size == 0:
        return math.nan, math.nan
    i = int(peaks[0]) + 1
    return float(t[i]), float(v[i])


def simulate_6dof(shot, aero=None, *, muzzle_yaw=None, muzzle_yaw_rate=None, spin=None, dt=None,
                  steps_per_cycle: float = 25.0, engine: str = "auto", max_time=None) -> Trajectory:
    """One 6-DOF trajectory for a Shot; output points as its [model] asks (ranges, step or every RK4 step).

    ``aero``: an AeroSet (else the projectile's own / its bullets_db [aero] table). ``muzzle_yaw`` (pitch, yaw)
    rad and ``muzzle_yaw_rate`` (q0, r0) rad/s (a scalar means the horizontal plane), default from
    ``shot.launch.muzzle_yaw`` / ``muzzle_yaw_rate`` when present, else zero. ``spin`` overrides 2 pi V0 / twist.
    """
    r = prepare(shot, aero, muzzle_yaw=muzzle_yaw, muzzle_yaw_rate=muzzle_yaw_rate, spin=spin, dt=dt,
                steps_per_cycle=steps_per_cycle, max_time=max_time)
    m = shot.model
    st, ev, dense, t_end, y_end, rhs, ts, ys = run(r, engine, dense=bool(m.ranges or m.step_range or m.step_time))
    if m.ranges:
        times = _times_at_x(dense, ts, ys, np.array([x for x in m.ranges if x <= ys[-1, 0] + 1e-9]))
    elif m.step_range:
        times = np.unique(np.append(_times_at_x(dense, ts, ys, np.arange(0.0, ys[-1, 0] + 1e-9, m.step_range)), t_end))
    elif m.step_time:
        times = np.unique(np.append(np.arange(0.0, t_end, m.step_time), t_end))
    else:
        times = ts
    states = dense(times) if times is not ts else ys
    summary = summarize(ev["level"], ev["apex"], t_end, y_end)
    # yaw history on the recorded steps (every RK4 step: the fast mode is resolved there)
    air_steps = rhs.air_and_attack(ys)
    at_steps = np.degrees(air_steps[2])
    tf, vf = first_max(ts, at_steps)
    rho0, a0 = r.env.rho, r.env.a
    i0 = int(round((0.0 - r.env.z0) / r.env.dz))
    V0 = float(np.linalg.norm(r.y0[0, 3:6]))
    lt = linear_theory(r.aero, V0 / a0[i0], rho0[i0], V0, r.y0[0, 9], r.mass)
    summary.update(sg_muzzle=lt.sg, sd_muzzle=lt.sd, spin_muzzle_rps=r.y0[0, 9] / (2 * math.pi),
                   spin_end_rps=y_end[9] / (2 * math.pi), max_alpha_total_deg=float(at_steps.max()),
                   first_max_yaw_deg=vf, first_max_yaw_t_s=tf, dt_s=r.dt, solver="6dof")
    notes = []
    if st == 0:
        notes.append(f"stopped at max_time {r.t_max:g} s")
    if st == -2:
        notes.append("integration became non-finite (tumbling or an unresolved step)")
    if at_steps.max() > 20.0:
        notes.append(f"total yaw reached {at_steps.max():.1f} deg: beyond the coefficient tables' yaw range")
    air = air_steps if states is ys else rhs.air_and_attack(states)   # every step is an output point: one pass
    _, a_out = rhs._atm(states[:, 1])
    mach = air[1] / a_out
    return Trajectory(times, states[:, 0:3], states[:, 3:6], mach, summary, "6dof", extra=extras(rhs, states, air),
                      notes=notes)


def _times_at_x(dense, ts, ys, X):
    if X.size == 0:
        return X
    t = np.interp(X, ys[:, 0], ts)
    for _ in range(6):
        s = dense(t)
        t = np.clip(t - (s[:, 0] - X) / s[:, 3], ts[0], ts[-1])
    return t


def simulate_6dof_batch(shot, aero=None, *, muzzle_yaw=(0.0, 0.0), muzzle_yaw_rate=(0.0, 0.0), muzzle_velocity=None,
                        quadrant_elevation=None, spin=None, dt=None, steps_per_cycle: float = 25.0,
                        engine: str = "auto", max_time=None) -> dict:
    """A batch of N 6-DOF trajectories (per-shot muzzle yaw (N, 2), yaw rate (N, 2), velocity, QE, spin).

    Returns arrays: status (N,), end_t (N,), end (N, 12) at the stop (ground / max_range / max_time),
    level_t, level (N, 12) at the return to muzzle height (NaN if none), apex_t, apex.
    """
    r = prepare(shot, aero, spin=spin, dt=dt, steps_per_cycle=steps_per_cycle, max_time=max_time)
    v0 = shot.launch.muzzle_velocity if muzzle_velocity is None else muzzle_velocity
    qe = shot.launch.quadrant_elevation if quadrant_elevation is None else quadrant_elevation
    p0 = r.y0[0, 9] if spin is None else spin
    Y0 = initial_state(v0, qe, p0, muzzle_yaw, muzzle_yaw_rate)
    if engine == "auto":
        engine = "numba" if HAVE_NUMBA else "numpy"
    if engine == "numba":
        ST, EV_T, EV_Y = _run_batch(Y0, r.dt, r.t_max, r.x_max, r.h_ground, *_pack(r.aero, r.mass, r.env))
        return {"status": ST, "end_t": EV_T[:, 2], "end": EV_Y[:, 2], "level_t": EV_T[:, 0], "level": EV_Y[:, 0],
                "apex_t": EV_T[:, 1], "apex": EV_Y[:, 1], "dt": r.dt}
    rhs = SixDof(r.aero, r.mass, r.env)
    events = [Event("level", lambda t, y, i: y[:, 1], direction=-1),
              Event("apex", lambda t, y, i: y[:, 4], direction=-1),
              Event("ground", lambda t, y, i: y[:, 1] + r.h_ground, terminal=True, direction=-1)]
    if r.x_max:
        events.append(Event("max_range", lambda t, y, i: y[:, 0] - r.x_max, terminal=True, direction=1))
    sol = integrate(rhs, 0.0, Y0, r.t_max, method="rk4", dt=r.dt, events=events)
    return {"status": sol.status, "end_t": sol.t, "end": sol.y, "level_t": sol.events["level"].t,
            "level": sol.events["level"].y, "apex_t": sol.events["apex"].t, "apex": sol.events["apex"].y, "dt": r.dt}


# ---------------------------------------------------------------------------------------------------
# Fin-stabilised rocket with a thrust phase (seed 000): the same 12 states and no-roll frame
# ---------------------------------------------------------------------------------------------------
# Forces and moments: see reconstruct/projectiles/rocket.py (axial/normal body-axis coefficients, CP from the nose, thrust
# along the axis, jet damping). Mass, CG and inertias follow the burnt propellant fraction (reconstruct/physics/motor.py);
# Euler's equations use the instantaneous Ix, Iy (the I-dot omega terms are left out: with the jet-damping moment
# that is the usual rocket approximation, and the rates here are small). The burn and the coast are two calls of
# the shared batched integrator (the thrust and CA_power_on -> CA_power_off switch is a discontinuity at burn-out:
# no RK4 step straddles it), each for the whole batch.
R_CA_ON, R_CA_OFF, R_CN, R_XCP, R_CMQ, R_CLP, R_CLD = range(7)


class RocketSixDof:
    """Batched rhs for a rocket; ``boost`` selects the motor-burning phase. Per-trajectory (N,) arrays:
    fitting factors (F_b thrust, F_l lift, K drag), ``wind_offset`` (N, 3) added to the environment's wind,
    ``density_scale`` and ``sound_scale`` multiplying the atmosphere's density and speed of sound."""

    def __init__(self, rocket, env: Environment, boost: bool, factors=None, n: int = 1, wind_offset=None,
                 density_scale=None, sound_scale=None):
        self.rocket, self.env, self.boost = rocket, env, bool(boost)
        f = factors if factors is not None else Factors()
        self.Fb, self.Fl, self.K = f.arrays(n)
        self.wind_offset = None if wind_offset is None else np.broadcast_to(np.asarray(wind_offset, float), (n, 3))
        self.dens = None if density_scale is None else np.broadcast_to(np.asarray(density_scale, float), (n,))
        self.snd = None if sound_scale is None else np.broadcast_to(np.asarray(sound_scale, float), (n,))
        self.grid, self.vals = rocket.aero.packed()
        self.d = rocket.aero.diameter
        self.S = math.pi * self.d ** 2 / 4
        mp = rocket.mass_properties
        self.final = (mp.mass1, mp.xcg1, mp.ix1, mp.iy1)
        self._six = SixDof.__new__(SixDof)   # reuse the atmosphere/wind lookups
        self._six.env = env

    def coefficients(self, mach):
        return SixDof.coefficients(self, mach)

    def air_velocity(self, y, idx):
        u = y[:, 3:6] - self._six._wind(y[:, 0:3])
        if self.wind_offset is not None:
            u = u - self.wind_offset[idx]
        return u

    def atmosphere(self, y, idx):
        rho, a = self._six._atm(y[:, 1])
        if self.dens is not None:
            rho = rho * self.dens[idx]
        if self.snd is not None:
            a = a * self.snd[idx]
        return rho, a

    def __call__(self, t, y, idx):
        rk = self.rocket
        d, S = self.d, self.S
        xb, jb, kb = SixDof.kinematics(self, y)
        ua = self.air_velocity(y, idx)
        V2 = np.einsum("ij,ij->i", ua, ua)
        V = np.sqrt(V2)
        rho, a = self.atmosphere(y, idx)
        C = self.coefficients(V / a)
        ux = np.einsum("ij,ij->i", ua, xb)
        qS = 0.5 * rho * V2 * S
        if self.boost:
            m, xcg, ix, iy, mdot = rk.state_at(t)
            thrust = rk.motor.thrust_at(t) * self.Fb[idx]
            ca = C[:, R_CA_ON]
            fl = self.Fl[idx]
        else:
            m, xcg, ix, iy = self.final
            mdot = 0.0
            thrust = 0.0
            ca = C[:, R_CA_OFF] * self.K[idx]
            fl = 1.0
        uperp = ua - ux[:, None] * xb
        fn = -(qS * C[:, R_CN] / V)[:, None] * uperp           # nominal normal force
        F = (thrust - qS * ca)[:, None] * xb + np.reshape(fl, (-1, 1)) * fn
        p, q, r = y[:, 9], y[:, 10], y[:, 11]
        dy = np.empty_like(y)
        dy[:, 0:3] = y[:, 3:6]
        dy[:, 3:6] = F / np.reshape(m, (-1, 1))
        dy[:, 4] -= self.env.gravity
        if self.env.coriolis:
            dy[:, 3:6] -= 2.0 * np.cross(self.env.omega, y[:, 3:6])
        arm = C[:, R_XCP] - xcg
        M = -arm[:, None] * np.cross(xb, fn)
        wt = q[:, None] * jb + r[:, None] * kb
        damp = qS * d * d * C[:, R_CMQ] / V - mdot * (rk.nozzle_from_nose - xcg) ** 2
        M += damp[:, None] * wt
        My = np.einsum("ij,ij->i", M, jb)
        Mz = np.einsum("ij,ij->i", M, kb)
        Mx = qS * d * (C[:, R_CLP] * p * d / V + C[:, R_CLD])
        return _attitude_rates(dy, y, p, q, r, Mx, My, Mz, ix, iy)


ROCKET_DT_BOOST = 0.01    # s (step study in docs/rocket.md)
ROCKET_DT_COAST = 0.04    # s


def run_rocket_batch(rocket, env: Environment, quadrant_elevation, *, factors=None, launch_velocity=None,
                     launch_spin=None, azimuth_offset=0.0, wind_offset=None, density_scale=None, sound_scale=None,
                     fuse_time=None, heights=(), stop: str = "level", h_ground: float = 0.0, t_max: float = 300.0,
                     dt_boost: float = ROCKET_DT_BOOST, dt_coast: float = ROCKET_DT_COAST, record: bool = False,
                     progress=None, boost_only: bool = False) -> dict:
    """N rocket trajectories in two batched integrator calls (burn, then coast).

    ``quadrant_elevation`` and the other per-shot inputs broadcast to (N,). ``fuse_time`` (N,) s: the cargo
    separation (time fuse) is recorded as event "fuse" (terminal when ``stop = "fuse"``). ``heights``: extra
    events as (name, height above the launcher in m, direction -1 descending / +1 ascending). ``stop``: "level"
    (return to launcher height), "ground" (below it by ``h_ground``) or "fuse".
    Returns arrays: status, burnout_t, burnout (N, 12), and for each event name its ``<name>_t`` and ``<name>``
    (NaN when not reached), end_t, end; with ``record`` also ``solutions`` (boost, coast).
    """
    qe = np.atleast_1d(np.asarray(quadrant_elevation, float))
    others = [np.atleast_1d(np.asarray(v, float)) for v in (launch_velocity if launch_velocity is not None else rocket.launch_velocity,
                                                           launch_spin if launch_spin is not None else rocket.launch_spin,
                                                           azimuth_offset)]
    N = max([qe.size] + [o.size for o in others] + ([np.asarray(fuse_time).size] if fuse_time is not None else []))
    v0, p0, az = (np.broadcast_to(o, (N,)) for o in others)
    qe = np.broadcast_to(qe, (N,))
    Y0 = initial_state(v0, qe, p0, n=N)
    if np.any(az != 0):
        for c0, c2 in ((3, 5),):
            vh = Y0[:, c0].copy()
            Y0[:, c0], Y0[:, c2] = vh * np.cos(az), vh * np.sin(az)
        Y0[:, 8] = az
    kw = dict(factors=factors, n=N, wind_offset=wind_offset, density_scale=density_scale, sound_scale=sound_scale)
    boost = RocketSixDof(rocket, env, True, **kw)
    coast = RocketSixDof(rocket, env, False, **kw)
    tb = rocket.motor.burn_time
    nb = max(1, int(math.ceil(tb / dt_boost - 1e-9)))
    s1 = integrate(boost, 0.0, Y0, tb, method="rk4", dt=tb / nb, record=record)
    if np.any(s1.status != 0):
        raise RuntimeError("rocket boost phase did not reach burn-out")
    if boost_only:
        return {"burnout_t": np.full(N, tb), "burnout": s1.y.copy(), "dt_boost": tb / nb}
    events = [Event("apex", lambda t, y, i: y[:, 4], direction=-1),
              Event("level", lambda t, y, i: y[:, 1], terminal=(stop == "level"), direction=-1),
              Event("ground", lambda t, y, i: y[:, 1] + h_ground, terminal=True, direction=-1)]
    fz = None
    if fuse_time is not None:
        fz = np.broadcast_to(np.asarray(fuse_time, float), (N,)).copy()
        if np.any(fz <= tb):
            raise InputError(None, "fuse_time", f"a fuse time after burn-out ({tb:g} s)", float(fz.min()))
        events.append(Event("fuse", lambda t, y, i: t - fz[i], terminal=(stop == "fuse"), direction=1))
    elif stop == "fuse":
        raise ValueError("stop='fuse' needs fuse_time")
    for name, h, direction in heights:
        events.append(Event(name, (lambda hh: (lambda t, y, i: y[:, 1] - hh))(float(h)), direction=int(direction)))
    s2 = integrate(coast, tb, s1.y, t_max, method="rk4", dt=dt_coast, events=events, record=record,
                   progress=progress)
    out = {"status": s2.status, "burnout_t": np.full(N, tb), "burnout": s1.y.copy(), "end_t": s2.t, "end": s2.y,
           "dt_boost": tb / nb, "dt_coast": dt_coast}
    for ev in events:
        out[ev.name + "_t"] = s2.events[ev.name].t
        out[ev.name] = s2.events[ev.name].y
    if record:
        out["solutions"] = (s1, s2)
    return out


def rocket_environment(shot) -> Environment:
    return Environment.from_shot_parts(shot.atmosphere, shot.wind, shot.model.gravity, shot.launch.latitude,
                                       shot.launch.azimuth, z_span=(-1000.0, 40000.0), dz=5.0)


def simulate_rocket(shot, rocket=None, *, factors=None, fuse_time=None, dt_boost: float = ROCKET_DT_BOOST,
                    dt_coast: float = ROCKET_DT_COAST) -> Trajectory:
    """One rocket trajectory for a Shot whose projectile is a bullets_db rocket (``kind = "rocket"``).

    Launch velocity = the shot's muzzle_velocity; spin = the rocket's launch spin. Summary: the usual fields
    plus burn-out (t, velocity, x, altitude, drift) and, with ``fuse_time``, the separation point.
    """
    rk = rocket or rocket_for_projectile(shot.projectile)
    if rk is None:
        raise InputError(shot.source, "bullet", "a rocket from bullets_db (kind = \"rocket\") for the rocket 6-DOF", shot.projectile.id)
    env = rocket_environment(shot)
    res = run_rocket_batch(rk, env, shot.launch.quadrant_elevation, factors=factors,
                           launch_velocity=shot.launch.muzzle_velocity, fuse_time=fuse_time,
                           stop="ground", h_ground=shot.launch.muzzle_height, t_max=shot.model.max_time,
                           dt_boost=dt_boost, dt_coast=dt_coast, record=True)
    s1, s2 = res["solutions"]
    t1, y1 = s1.trajectory(0)
    t2, y2 = s2.trajectory(0)
    ts = np.concatenate([t1, t2[1:]])
    ys = np.concatenate([y1, y2[1:]])
    lev = (res["level_t"][0], res["level"][0]) if np.isfinite(res["level_t"][0]) else None
    apx = (res["apex_t"][0], res["apex"][0]) if np.isfinite(res["apex_t"][0]) else None
    summary = summarize(lev, apx, float(res["end_t"][0]), res["end"][0])
    bo = res["burnout"][0]
    summary.update(solver="rocket-6dof", burnout_t_s=float(res["burnout_t"][0]),
                   burnout_velocity_mps=float(np.linalg.norm(bo[3:6])), burnout_x_m=float(bo[0]),
                   burnout_altitude_m=float(bo[1]), burnout_drift_m=float(bo[2]),
                   dt_boost_s=res["dt_boost"], dt_coast_s=res["dt_coast"])
    if fuse_time is not None and np.isfinite(res["fuse_t"][0]):
        sp = res["fuse"][0]
        summary.update(separation_t_s=float(res["fuse_t"][0]), separation_x_m=float(sp[0]),
                       separation_altitude_m=float(sp[1]), separation_drift_m=float(sp[2]),
                       separation_velocity_mps=float(np.linalg.norm(sp[3:6])))
    coast = RocketSixDof(rk, env, False)
    idx = np.zeros(ys.shape[0], int)
    rho, a = coast.atmosphere(ys, idx)
    mach = np.linalg.norm(coast.air_velocity(ys, idx), axis=1) / a
    summary["max_mach"] = float(mach.max())
    xb, _, _ = SixDof.kinematics(coast, ys)
    ua = coast.air_velocity(ys, idx)
    at = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", ua, xb) / np.linalg.norm(ua, axis=1), -1, 1)))
    return Trajectory(ts, ys[:, 0:3], ys[:, 3:6], mach, summary, "rocket-6dof",
                      extra={"alpha_total_deg": at, "spin_rps": ys[:, 9] / (2 * math.pi),
                             "pitch_deg": np.degrees(ys[:, 7]), "yaw_deg": np.degrees(ys[:, 8])})
