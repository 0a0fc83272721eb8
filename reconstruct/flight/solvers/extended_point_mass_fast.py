"""The diagnosis's extended point mass, compiled: one trajectory per loop iteration, its observations read on the way.

The physics is :class:`reconstruct.diagnosis.effects.ExtendedPointMass` (drag on the air-relative velocity with a
per-trajectory drag scale and Mach tilt, gravity, the session's wind plus a per-trajectory offset, Coriolis with a
per-trajectory Earth rotation, the yaw-of-repose spin-drift lift, and the point-mass rocket proxy's burning mass,
thrust, boost lift, after-burn-out drag factor and the body axis its thrust follows when it lags the path: states 7-9,
NY in all), written as numba functions on plain arrays. The numerics are the
diagnosis's own run of reconstruct.flight.integrate: fixed-step RK4 (for a rocket, a boost phase that ends exactly at
burn-out and then the coast), the terminal events ``done`` / ``blowup`` / ``floor`` located by Illinois on the step's
cubic Hermite, and every observation row read on the recorded steps as ``diagnose.Evaluator._interpolate`` reads
them (time rows by the step that holds the time, distance and height rows at the first crossing, cubic Hermite with
the derivative at both ends). The same operations in the same order: the predictions agree with the numpy path to
rounding (tests/test_extended_compiled.py holds the derivative, every effect, and the predictions against it).

The air is the atmosphere's own 5 m table read exactly as ``Atmosphere.density_and_sound_speed`` reads it, the drag
curve the shared fine Mach grid read as ``DragCurve.cd`` reads it. What the kernel cannot hold (no numba, a wind or
atmosphere class it does not know) is said by :func:`arrays_of` returning a reason; the caller then runs the numpy
derivative through reconstruct.flight.integrate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reconstruct.flight.solvers.point_mass import CD_TILT_FLOOR, MACH_IF_INFINITE
from reconstruct.physics.drag import GRID_MAX, GRID_STEP
from reconstruct.physics.motor import BODY_LAG_MIN_M

try:  # numba is optional: a speed path, never the only path
    import numba as _nb
except Exception:  # pragma: no cover
    _nb = None

# per-trajectory parameter columns of ``par`` (n, N_PAR)
DS, C1, WOX, WOY, WOZ, OMX, OMY, OMZ, SPIN, MV, THRUST_F, LIFT_F, DRAG, DENSITY, DRAG_K, R0, LAG = range(17)
N_PAR = 17
#: the state: x, y, z, vx, vy, vz, then the rocket proxy's body (thrust) axis, unnormalised (unused without a lag)
NY = 9
# the physics scalars ``phys``
G, K0, AREA, M0, MACH_REF, A0, MDOT, BURN, THRUST, CL, SPIN_DECAY, R_INV_STEP, R_N, R_TAB = range(14)
# the switches ``flags``: any row rotating, any row spinning, a motor, the wind's kind
ROTATING, SPINNING, MOTOR, WIND_KIND = range(4)
WIND_CONSTANT, WIND_BY_RANGE, WIND_BY_HEIGHT, WIND_PROFILE = range(4)
# the terminal events, in the order the numpy path gives them (Solution.terminal_event)
EV_DONE, EV_BLOWUP, EV_FLOOR = range(3)
MAX_STEPS = 1_000_000       # integrate()'s max_steps per phase
BLOWUP_SPEED = 3e4          # m/s: |vx| + |vy| + |vz| above it (or NaN) is a diverging candidate


def available() -> bool:
    return _nb is not None


def _jit(**kw):
    if _nb is None:  # pragma: no cover
        return lambda f: f
    return _nb.njit(error_model="numpy", **{"cache": True, **kw})   # cached, inlined helpers too (test_startup)


# ---- the derivative -----------------------------------------------------------------------------------------------
# One function with every table lookup written out in it, no search loop on the common path (a constant wind is a
# compiled variant of its own): a helper call that takes arrays, or a loop over one, keeps numba's reference-count
# updates of the arrays (atomic) inside the caller's loop; measured 150 ns per derivative against 15 ns without.
@_jit(inline="always")
def _deriv(t, y, i, par, phys, flags, atm_tab, atm_sc, cd_grid, w_starts, w_vecs, out):
    """dy/dt (NY,) of trajectory ``i`` at (t, y) into ``out``: ExtendedPointMass.__call__, term by term."""
    if w_starts is None:   # a constant wind (a compiled variant of its own: the layers' loop costs 10x here)
        wx, wy, wz = w_vecs[0, 0], w_vecs[0, 1], w_vecs[0, 2]
    elif flags[WIND_KIND] == WIND_PROFILE:   # np.interp in height, the end values held
        nw = w_starts.shape[0]
        h = y[1]
        if h != h:
            wx = wy = wz = np.nan
        elif h <= w_starts[0]:
            wx, wy, wz = w_vecs[0, 0], w_vecs[0, 1], w_vecs[0, 2]
        elif h >= w_starts[nw - 1]:
            wx, wy, wz = w_vecs[nw - 1, 0], w_vecs[nw - 1, 1], w_vecs[nw - 1, 2]
        else:
            j = 0
            while w_starts[j + 1] <= h:
                j += 1
            dh = h - w_starts[j]
            span = w_starts[j + 1] - w_starts[j]
            wx = (w_vecs[j + 1, 0] - w_vecs[j, 0]) / span * dh + w_vecs[j, 0]
            wy = (w_vecs[j + 1, 1] - w_vecs[j, 1]) / span * dh + w_vecs[j, 1]
            wz = (w_vecs[j + 1, 2] - w_vecs[j, 2]) / span * dh + w_vecs[j, 2]
    else:                          # layers by range or height: searchsorted(starts, c, "right") - 1, at least 0
        c = y[0] if flags[WIND_KIND] == WIND_BY_RANGE else y[1]
        j = 0
        for k in range(w_starts.shape[0]):
            if w_starts[k] <= c:
                j = k
        wx, wy, wz = w_vecs[j, 0], w_vecs[j, 1], w_vecs[j, 2]
    ux = (y[3] - wx) - par[i, WOX]
    uy = (y[4] - wy) - par[i, WOY]
    uz = (y[5] - wz) - par[i, WOZ]
    speed = np.sqrt(ux * ux + uy * uy + uz * uz)
    # the air: Atmosphere.density_and_sound_speed's table (a NaN height reads NaN, not a wild cell)
    u = atm_sc[0] + y[1]
    lost = u != u
    u = 0.0 if lost else (u - atm_sc[1]) * atm_sc[2]
    u = min(max(u, 0.0), atm_sc[3])
    ia = int(u)
    u -= ia
    rho = atm_tab[1, ia] * u + atm_tab[0, ia]
    a = atm_tab[3, ia] * u + atm_tab[2, ia]
    if lost:
        rho = a = np.nan
    mach = speed / a
    if mach != mach:                    # PointMass.mach_number: nan_to_num
        mach = 0.0
    elif mach == np.inf:
        mach = MACH_IF_INFINITE
    elif mach == -np.inf:
        mach = -1.7976931348623157e308
    # DragCurve.cd: linear on the shared Mach grid, the last value held beyond it; then the Mach tilt
    um = min(max(mach, 0.0), GRID_MAX - GRID_STEP) / GRID_STEP
    im = int(um)
    fm = um - im
    cd = cd_grid[im] + fm * (cd_grid[im + 1] - cd_grid[im])
    cd = cd * max(1.0 + par[i, C1] * (mach - phys[MACH_REF]), CD_TILT_FLOOR)
    motor = flags[MOTOR] != 0
    if motor:   # the rocket proxy: its mass burns down, and K is a drag factor after burn-out only
        mass = phys[M0] - phys[MDOT] * min(t, phys[BURN])
        f = par[i, DRAG_K] if t >= phys[BURN] - 1e-7 else 1.0
        cd = cd * f * par[i, DRAG] * par[i, DENSITY]
        k = rho * phys[AREA] * cd * speed / (2.0 * mass)
    else:
        mass = 1.0
        k = phys[K0] * rho * cd * speed
        k = k * par[i, DS]
    vx, vy, vz = y[3], y[4], y[5]
    out[6] = 0.0
    out[7] = 0.0
    out[8] = 0.0
    out[0] = vx
    out[1] = vy
    out[2] = vz
    out[3] = -k * ux
    out[4] = -k * uy
    out[5] = -k * uz
    out[4] -= phys[G]
    if flags[ROTATING] != 0:            # -2 omega x v
        ox, oy, oz = par[i, OMX], par[i, OMY], par[i, OMZ]
        out[3] -= 2.0 * (oy * vz - oz * vy)
        out[4] -= 2.0 * (oz * vx - ox * vz)
        out[5] -= 2.0 * (ox * vy - oy * vx)
    if flags[SPINNING] != 0:   # lift of the yaw of repose: a = A g cos(phi) (V0 / V) r(M) / r(M0) exp(-t / tau)
        vv = np.sqrt(vx ** 2 + vy ** 2 + vz ** 2)
        cosphi = np.sqrt(vx ** 2 + vz ** 2) / vv
        mv = par[i, MV]
        # r(M): np.interp on the uniform Mach table, the cell computed (a search loop here costs 10x: see above) and
        # checked against the table's own nodes; r(M0) per trajectory is np.interp's own (par[:, R0]). The table is
        # part of ``phys``: an array read only in this branch would keep its reference counting in the loop too
        nr = int(phys[R_N])   # the table is phys[R_TAB:]: Mach nodes, then the ratios
        x0 = phys[R_TAB]
        if mach <= x0:
            r_m = phys[R_TAB + nr]
        elif mach >= phys[R_TAB + nr - 1]:
            r_m = phys[R_TAB + 2 * nr - 1]
        else:
            lo = min(max(int((mach - x0) * phys[R_INV_STEP]), 0), nr - 2)
            if phys[R_TAB + lo] > mach:
                lo -= 1
            elif phys[R_TAB + lo + 1] <= mach:
                lo += 1
            xa, xb = phys[R_TAB + lo], phys[R_TAB + lo + 1]
            fa, fb = phys[R_TAB + nr + lo], phys[R_TAB + nr + lo + 1]
            r_m = (fb - fa) / (xb - xa) * (mach - xa) + fa
        shape = r_m / par[i, R0]
        out[5] += par[i, SPIN] * phys[G] * cosphi * (mv / vv) * shape * np.exp(-t / phys[SPIN_DECAY])
    if motor and t < phys[BURN] - 1e-7:   # boost: thrust along the air-relative velocity, lift normal to it
        s = max(speed, 1e-9)
        ex, ey, ez = ux / s, uy / s, uz / s
        thrust = phys[THRUST] * par[i, THRUST_F] / mass
        tx, ty, tz = ex, ey, ez
        lag = par[i, LAG]
        if lag > 0.0:   # thrust along the body axis, which relaxes toward the air-relative velocity over lag m
            bn = max(np.sqrt(y[6] ** 2 + y[7] ** 2 + y[8] ** 2), 1e-12)
            bx, by, bz = y[6] / bn, y[7] / bn, y[8] / bn
            dot = ex * bx + ey * by + ez * bz
            rate = bn * speed / max(lag, BODY_LAG_MIN_M)   # the axis state is not a unit vector
            out[6] = rate * (ex - dot * bx)
            out[7] = rate * (ey - dot * by)
            out[8] = rate * (ez - dot * bz)
            w = min(lag / BODY_LAG_MIN_M, 1.0)   # below BODY_LAG_MIN_M: scaled (physics/motor.py)
            tx, ty, tz = ex + w * (bx - ex), ey + w * (by - ey), ez + w * (bz - ez)
            tn = max(np.sqrt(tx * tx + ty * ty + tz * tz), 1e-12)
            tx, ty, tz = tx / tn, ty / tn, tz / tn
        out[3] += thrust * tx
        out[4] += thrust * ty
        out[5] += thrust * tz
        if phys[CL] != 0.0:
            nx, ny, nz = -ey * ex, -ey * ey, -ey * ez
            ny += 1.0
            nn = max(np.sqrt(nx * nx + ny * ny + nz * nz), 1e-9)
            nx /= nn
            ny /= nn
            nz /= nn
            lift = 0.5 * rho * speed ** 2 * phys[AREA] * phys[CL] * par[i, LIFT_F] / mass
            out[3] += lift * nx
            out[4] += lift * ny
            out[5] += lift * nz


def _derivatives_py(t, y, idx, par, phys, flags, atm_tab, atm_sc, cd_grid, w_starts, w_vecs, out):
    for j in range(y.shape[0]):
        _deriv(t[j], y[j], idx[j], par, phys, flags, atm_tab, atm_sc, cd_grid, w_starts, w_vecs, out[j])


_derivatives = _jit(cache=True, nogil=True)(_derivatives_py)


# ---- the events and the step's continuous extension ----------------------------------------------------------------
@_jit(inline="always")
def _nanmin(a, b):
    """np.minimum of two numbers: NaN if either is."""
    if a != a:
        return a
    if b != b:
        return b
    return a if a < b else b


@_jit(inline="always")
def _event(e, t, y, ev, floor):
    """The value of terminal event ``e`` at (t, y); ``ev`` = (need_t, need_x, need_yd, has_yd, need_asc)."""
    if e == EV_DONE:
        g = _nanmin(t - ev[0], y[0] - ev[1])
        if ev[3] != 0.0:
            g = _nanmin(g, ev[2] - 0.5 - y[1] if y[4] < 0 else -1.0)
        if ev[4] != 0.0:
            g = _nanmin(g, 1.0 if y[4] < 0 else -1.0)
        return g
    if e == EV_BLOWUP:
        sp = np.abs(y[3]) + np.abs(y[4]) + np.abs(y[5])
        return -1.0 if (np.isfinite(sp) and sp < BLOWUP_SPEED) else 1.0
    return y[1] - floor


@_jit(inline="always")
def _hermite_into(y0, f0, y1, f1, h, th, out):
    h00 = 2 * th ** 3 - 3 * th ** 2 + 1
    h10 = th ** 3 - 2 * th ** 2 + th
    h01 = -2 * th ** 3 + 3 * th ** 2
    h11 = th ** 3 - th ** 2
    for c in range(6):   # events, stops and rows are read in the coast: the body axis moves only in the boost
        out[c] = h00 * y0[c] + h10 * h * f0[c] + h01 * y1[c] + h11 * h * f1[c]


@_jit(inline="always")
def _sign(x):
    if x != x:
        return np.nan
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


@_jit()
def _locate(e, g0, g1, t0, y0, f0, y1, f1, h, ev, floor, tmp):
    """theta in [0, 1] of event ``e``'s root on the step's Hermite: Illinois, as integrate._locate."""
    a, b = 0.0, 1.0
    ga, gb = g0, g1
    side = 0
    m_old = -1.0
    m = 0.5
    for _ in range(50):
        denom = gb - ga
        m = b - gb * (b - a) / denom if denom != 0 else 0.5 * (a + b)
        m = min(max(m, a), b)
        _hermite_into(y0, f0, y1, f1, h, m, tmp)
        gm = _event(e, t0 + m * h, tmp, ev, floor)
        same_b = _sign(gm) == _sign(gb)
        if same_b and side == -1:
            ga = ga / 2
        if (not same_b) and side == 1:
            gb = gb / 2
        if same_b:
            b = m
            gb = gm
            side = -1
        else:
            a = m
            ga = gm
            side = 1
        if abs(m - m_old) < 1e-13 or gm == 0:
            break
        m_old = m
    return m


# ---- one trajectory ------------------------------------------------------------------------------------------------
@_jit()
def _phase(i, t, y, t_end, dt, events, ev, floor, n, ts, ys, par, phys, flags, atm_tab, atm_sc, cd_grid, w_starts,
           w_vecs):
    """RK4 from (t, y) to ``t_end`` (steps of ``dt``, the last one shortened onto it), every step recorded in ts/ys
    from row ``n`` on (row n - 1 holds the start); with ``events``, stopped at the first terminal event. As
    integrate(..., method="rk4", record=True) advances one trajectory. Returns (rows written, t, event or -1).
    The rocket's boost (the one phase without events) carries the body axis; every other phase only x .. vz, the
    axis held where the boost left it (its derivative is zero after burn-out and without a motor)."""
    ny = 6 if events else NY
    K = np.empty((4, NY))
    kk = np.empty(NY)
    tmp = np.empty(NY)
    yn = np.empty(NY)
    f1 = np.empty(NY)
    gp = np.empty(3)
    if events:
        for e in range(3):
            gp[e] = _event(e, t, y, ev, floor)
    stop_event = -1
    steps = 0
    alive = t < t_end
    while alive and steps < MAX_STEPS and n < ts.shape[0]:   # the record is sized for the run; never past it
        steps += 1
        h = min(dt, t_end - t)
        for stage in range(4):   # one call site of the inlined derivative (smaller code: compile, cache load)
            if stage == 0:
                ts_ = t
                for c in range(ny):
                    tmp[c] = y[c]
            else:
                w = h / 2 if stage < 3 else h
                ts_ = t + w
                for c in range(ny):
                    tmp[c] = y[c] + w * K[stage - 1, c]
            _deriv(ts_, tmp, i, par, phys, flags, atm_tab, atm_sc, cd_grid, w_starts, w_vecs, kk)
            for c in range(ny):
                K[stage, c] = kk[c]
        for c in range(ny):
            yn[c] = y[c] + h / 6 * (K[0, c] + 2 * K[1, c] + 2 * K[2, c] + K[3, c])
        tn = t + h
        stop = np.inf
        if events:
            have_f1 = False
            for e in range(3):
                g1 = _event(e, tn, yn, ev, floor)
                if (e == EV_FLOOR and gp[e] > 0 and g1 <= 0) or (e != EV_FLOOR and gp[e] < 0 and g1 >= 0):
                    if not have_f1:
                        _deriv(tn, yn, i, par, phys, flags, atm_tab, atm_sc, cd_grid, w_starts, w_vecs,
                               f1)
                        have_f1 = True
                    th = _locate(e, gp[e], g1, t, y, K[0], yn, f1, h, ev, floor, tmp)
                    if th < stop:
                        stop = th
                        stop_event = e
                gp[e] = g1
        if stop < np.inf:
            _hermite_into(y, K[0], yn, f1, h, stop, tmp)
            t = t + stop * h
            for c in range(ny):
                y[c] = tmp[c]
            alive = False
        else:
            t = tn
            for c in range(ny):
                y[c] = yn[c]
        if t >= t_end - 1e-15:
            alive = False
        ts[n] = t
        for c in range(NY):   # the record holds the axis too (held in the coast)
            ys[n, c] = y[c]
        n += 1
    return n, t, stop_event


@_jit(inline="always")
def _herm1(y0, f0, y1, f1, h, th, c):
    return ((2 * th ** 3 - 3 * th ** 2 + 1) * y0[c] + (th ** 3 - 2 * th ** 2 + th) * h * f0[c]
            + (-2 * th ** 3 + 3 * th ** 2) * y1[c] + (th ** 3 - th ** 2) * h * f1[c])


@_jit()
def _read_rows(i, n, ts, ys, rows, kind, value, out, par, phys, flags, atm_tab, atm_sc, cd_grid, w_starts, w_vecs,
               t_shift, x_scale, v_scale):
    """Every observation row of trajectory ``i`` on its ``n`` recorded steps: Evaluator._interpolate for one path
    (t, x / x_scale, y, z, |v| / v_scale into out[r]; NaN where the path does not reach the row)."""
    f0 = np.empty(NY)
    f1 = np.empty(NY)
    st = np.empty(NY)
    for q in range(rows.shape[0]):
        r = rows[q]
        kd = kind[r]
        tg = value[r] - t_shift if kd == 0 else (value[r] * x_scale if kd == 1 else value[r])
        si = -1
        if kd == 0:   # the step that holds the time
            if n >= 2 and tg >= ts[0]:
                lo, hi = 0, n - 1
                while hi - lo > 1:
                    mid = (lo + hi) // 2
                    if ts[mid] <= tg:
                        lo = mid
                    else:
                        hi = mid
                if ts[lo + 1] > ts[lo] and tg <= ts[lo + 1] + 1e-12:
                    si = lo
        else:         # the first crossing of the distance or height
            comp = 0 if kd == 1 else 1
            for k in range(n - 1):
                if not ts[k + 1] > ts[k]:
                    continue
                a, b = ys[k, comp], ys[k + 1, comp]
                if kd == 1:
                    hit = a < tg and b >= tg
                elif kd == 2:
                    hit = a >= tg and b < tg and ys[k + 1, 4] < 0
                else:
                    hit = a < tg and b >= tg and ys[k + 1, 4] > 0
                if hit:
                    si = k
                    break
        if si < 0:
            continue
        t0, t1 = ts[si], ts[si + 1]
        y0, y1 = ys[si], ys[si + 1]
        for e in range(2):   # one call site of the inlined derivative
            _deriv(t0 if e == 0 else t1, y0 if e == 0 else y1, i, par, phys, flags, atm_tab, atm_sc, cd_grid,
                   w_starts, w_vecs, f0 if e == 0 else f1)
        h = t1 - t0
        if kd == 0:
            theta = (tg - t0) / (h if h > 0 else 1.0)
        else:
            comp = 0 if kd == 1 else 1
            lo, hi = 0.0, 1.0
            s0 = _sign(y0[comp] - tg)
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                if _sign(_herm1(y0, f0, y1, f1, h, mid, comp) - tg) == s0:
                    lo = mid
                else:
                    hi = mid
            theta = 0.5 * (lo + hi)
        theta = min(max(theta, 0.0), 1.0)
        _hermite_into(y0, f0, y1, f1, h, theta, st)
        out[r, 0] = t0 + theta * h + t_shift
        out[r, 1] = st[0] / x_scale
        out[r, 2] = st[1]
        out[r, 3] = st[2]
        out[r, 4] = np.sqrt(st[3] ** 2 + st[4] ** 2 + st[5] ** 2) / v_scale


def _observe_py(y0, dt, t_end, boost_end, dt_boost, ev, floor, shot, config, row_ptr, row_of, kind, value, t_shift,
                x_scale, v_scale, n_max, par, phys, flags, atm_tab, atm_sc, cd_grid, w_starts, w_vecs,
                out, stop_t, stop_y, stop_ev):
    """Every trajectory of the batch: fly it (boost then coast for a rocket, boost_end > 0), then read its rows."""
    N = y0.shape[0]
    ts = np.empty(n_max)
    ys = np.empty((n_max, NY))
    y = np.empty(NY)
    for i in range(N):
        for c in range(6):
            y[c] = y0[i, c]
        # the body axis leaves the launcher along the launch velocity (y0's own, when it has one)
        if y0.shape[1] >= NY:
            for c in range(6, NY):
                y[c] = y0[i, c]
        else:
            for c in range(6, NY):
                y[c] = y0[i, c - 3]
        for c in range(NY):
            ys[0, c] = y[c]
        ts[0] = 0.0
        n = 1
        t = 0.0
        if boost_end > 0.0:
            n, t, e = _phase(i, 0.0, y, boost_end, dt_boost, False, ev[i], floor, n, ts, ys, par, phys, flags,
                             atm_tab, atm_sc, cd_grid, w_starts, w_vecs)
            t = boost_end    # the coast starts at burn-out exactly (its own integrate call)
        n, t, e = _phase(i, t, y, t_end, dt, True, ev[i], floor, n, ts, ys, par, phys, flags, atm_tab, atm_sc,
                         cd_grid, w_starts, w_vecs)
        stop_t[i] = t
        stop_ev[i] = e
        for c in range(6):
            stop_y[i, c] = y[c]
        s = shot[i]
        _read_rows(i, n, ts, ys, row_of[row_ptr[s]:row_ptr[s + 1]], kind, value, out[config[i]], par, phys, flags,
                   atm_tab, atm_sc, cd_grid, w_starts, w_vecs, t_shift[i], x_scale[i], v_scale[i])


_observe = _jit(cache=True, nogil=True)(_observe_py)


# ---- the Python side -----------------------------------------------------------------------------------------------
@dataclass
class ExtendedArrays:
    """An ExtendedPointMass batch as the kernels read it."""

    par: np.ndarray        # (n, N_PAR) per-trajectory parameters
    phys: np.ndarray       # physics scalars, then the spin-drift law's Mach nodes and CL_alpha / CM_alpha ratios
    flags: np.ndarray      # int64 switches
    atm_tab: np.ndarray    # (4, m): density, its per-cell increment, speed of sound, its increment
    atm_sc: np.ndarray     # muzzle altitude, table start, 1 / step, top cell index
    cd_grid: np.ndarray
    w_starts: np.ndarray | None   # None: a constant wind
    w_vecs: np.ndarray

    def args(self):
        return (self.par, self.phys, self.flags, self.atm_tab, self.atm_sc, self.cd_grid, self.w_starts, self.w_vecs)


def _atmosphere_arrays(atmosphere):
    from reconstruct.physics.atmosphere import Atmosphere, ConstantAtmosphere
    alt0 = float(atmosphere.altitude_m)
    if isinstance(atmosphere, ConstantAtmosphere):   # one cell, held everywhere
        tab = np.array([[atmosphere.density_kgm3], [0.0], [atmosphere.sound_speed_mps], [0.0]])
        return tab, np.array([alt0, 0.0, 0.0, 0.0])
    if type(atmosphere).density_and_sound_speed is not Atmosphere.density_and_sound_speed:
        return None
    if not atmosphere._table_ready:
        atmosphere._build_table()
    tab = np.ascontiguousarray(np.stack([atmosphere._rho, atmosphere._drho, atmosphere._a, atmosphere._da]), float)
    return tab, np.array([alt0, atmosphere._z0, atmosphere._inv_dz, atmosphere._u_max])


def _wind_arrays(wind):
    from reconstruct.physics.wind import ConstantWind, LayeredWind, ProfileWind
    if wind is None:   # starts None: the constant-wind variant of the kernels
        return WIND_CONSTANT, None, np.zeros((1, 3))
    if isinstance(wind, ConstantWind):
        return WIND_CONSTANT, None, np.array([[wind.tail, wind.vertical, wind.cross]], float)
    if isinstance(wind, LayeredWind):
        return ((WIND_BY_RANGE if wind.by == "range" else WIND_BY_HEIGHT), np.asarray(wind.starts, float),
                np.ascontiguousarray(np.asarray(wind.vectors, float).reshape(-1, 3)))
    if isinstance(wind, ProfileWind):
        return WIND_PROFILE, np.asarray(wind.heights, float), np.ascontiguousarray(np.asarray(wind.vectors, float))
    return None


def arrays_of(model, ratio_table, spin_decay: float) -> ExtendedArrays | str:
    """The kernels' arrays of an ExtendedPointMass ``model``, or the reason it must run on the numpy path."""
    if _nb is None:
        return "numba is not installed"
    core, s = model.core, model.s
    if core.yaw2 or not np.isscalar(core.density_scale) or not np.isscalar(core.sound_scale) \
            or core.density_scale != 1.0 or core.sound_scale != 1.0:
        return "a yaw drag or a density / sound-speed scale on the core point mass"
    atm = _atmosphere_arrays(core.atmosphere)
    if atm is None:
        return f"atmosphere of type {type(core.atmosphere).__name__}"
    wind = None if core.env.calm else core.wind
    w = _wind_arrays(wind)
    if w is None:
        return f"wind of type {type(wind).__name__}"
    n = s.n
    par = np.zeros((n, N_PAR))
    par[:, DS] = np.broadcast_to(core.drag_scale, (n,))
    par[:, C1] = s.mach_c1
    par[:, WOX:WOZ + 1] = s.wind_off
    if core.earth_rotation is None and core.env.coriolis:
        return "one Earth rotation for the whole batch (the kernel reads it per trajectory)"
    if core.earth_rotation is not None:
        par[:, OMX:OMZ + 1] = core.earth_rotation
    for col, arr in ((SPIN, s.spin_a), (MV, s.mv), (THRUST_F, s.thrust_f), (LIFT_F, s.lift_f), (DRAG, s.drag),
                     (DENSITY, s.density), (DRAG_K, s.drag_k), (LAG, s.lag_length)):
        par[:, col] = arr
    xp, fp = (np.asarray(a, float) for a in ratio_table)
    phys = np.zeros(R_TAB + 2 * xp.size)
    phys[G] = core.env.gravity
    phys[K0] = core._k0
    phys[AREA] = model.area
    phys[M0] = model.m0
    phys[MACH_REF] = core.mach_ref
    phys[A0] = core.env.air(np.zeros(1))[1][0]
    phys[SPIN_DECAY] = spin_decay
    motor = model.motor
    if motor is not None:
        phys[MDOT] = model.mdot
        phys[BURN] = motor.burn_time
        phys[THRUST] = motor.constant_thrust
        phys[CL] = motor.boost_lift_coefficient or 0.0
    flags = np.array([int(core._rotating_rows), int(model.spinning), int(motor is not None), w[0]], np.int64)
    step = (xp[-1] - xp[0]) / (xp.size - 1)
    if not np.allclose(np.diff(xp), step, rtol=1e-9, atol=0.0):
        return "a spin-drift Mach table on an uneven grid"
    phys[R_INV_STEP] = 1.0 / step
    phys[R_N] = xp.size
    phys[R_TAB:R_TAB + xp.size] = xp
    phys[R_TAB + xp.size:] = fp
    par[:, R0] = np.interp(s.mv / phys[A0], xp, fp)   # r(M0) of the spin-drift law, as lift_moment_ratio gives it
    return ExtendedArrays(np.ascontiguousarray(par), phys, flags, atm[0], atm[1],
                          np.ascontiguousarray(core.projectile.drag.grid_cd, float), w[1], w[2])


def derivative(arrays: ExtendedArrays, t, y, idx) -> np.ndarray:
    """The compiled dy/dt at times ``t`` (n,) or one, states ``y`` of the trajectories ``idx``: (n, 6) as the point
    mass, or (n, NY) with the rocket proxy's body axis (a 6-column state's axis is its velocity)."""
    y = np.asarray(y, float)
    full = np.empty((y.shape[0], NY))
    full[:, :6] = y[:, :6]
    full[:, 6:] = y[:, 6:NY] if y.shape[1] >= NY else y[:, 3:6]
    t = np.ascontiguousarray(np.broadcast_to(np.asarray(t, float), (y.shape[0],)))
    out = np.empty_like(full)
    _derivatives(t, full, np.ascontiguousarray(idx, np.int64), *arrays.args(), out)
    return out[:, :y.shape[1]]


@dataclass
class Observed:
    """The predictions (C, R, 5) and where each trajectory stopped (as Solution.t, .y, .terminal_event)."""

    pred: np.ndarray
    stop_t: np.ndarray
    stop_y: np.ndarray
    stop_event: np.ndarray


def observe(arrays: ExtendedArrays, y0, *, dt: float, t_end: float, boost: tuple | None, need_t, need_x, need_yd,
            need_asc, floor: float, shot, config, n_configs: int, obs_shot, kind, value, t_shift, x_scale,
            v_scale) -> Observed:
    """Fly every trajectory of the batch (initial states ``y0`` (n, 6)) and read every observation row on it.

    ``boost`` = (burn-out time, its step) for a rocket: the boost flown first without events. The ``done`` event
    needs the per-trajectory ``need_t``, ``need_x``, ``need_yd`` (inf: none), ``need_asc``; ``floor`` is the height
    that ends every path. Rows: ``obs_shot`` (R,) shot of each row, ``kind`` its anchor (0 t, 1 x, 2 y descending,
    3 y ascending), ``value`` its anchor value; trajectory i is shot ``shot[i]`` of config ``config[i]``."""
    N = y0.shape[0]
    obs_shot = np.asarray(obs_shot, np.int64)
    R = obs_shot.size
    S = int(max(int(np.max(shot)) + 1 if N else 0, int(np.max(obs_shot)) + 1 if R else 0))
    order = np.argsort(obs_shot, kind="stable").astype(np.int64)
    row_ptr = np.zeros(S + 1, np.int64)
    np.cumsum(np.bincount(obs_shot, minlength=S), out=row_ptr[1:])
    ev = np.empty((N, 5))
    ev[:, 0] = need_t
    ev[:, 1] = need_x
    ev[:, 2] = need_yd
    ev[:, 3] = np.isfinite(need_yd)
    ev[:, 4] = need_asc
    tb, dtb = (0.0, 1.0) if boost is None else (float(boost[0]), float(boost[1]))
    n_max = 2 + min(MAX_STEPS, math.ceil((t_end - tb) / dt) + 1)
    if boost is not None:
        n_max += min(MAX_STEPS, math.ceil(tb / dtb) + 1)
    out = np.full((n_configs, R, 5), np.nan)
    stop_t = np.empty(N)
    stop_y = np.empty((N, 6))
    stop_ev = np.empty(N, np.int64)
    _observe(np.ascontiguousarray(y0, float), float(dt), float(t_end), tb, dtb, ev, float(floor),
             np.ascontiguousarray(shot, np.int64), np.ascontiguousarray(config, np.int64), row_ptr, order,
             np.ascontiguousarray(kind, np.int64), np.ascontiguousarray(value, float),
             np.ascontiguousarray(t_shift, float), np.ascontiguousarray(x_scale, float),
             np.ascontiguousarray(v_scale, float), int(n_max), *arrays.args(), out, stop_t, stop_y, stop_ev)
    return Observed(out, stop_t, stop_y, stop_ev)
