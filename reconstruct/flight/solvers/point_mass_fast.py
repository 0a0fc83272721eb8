"""A compiled engine for the batched integrator's most common job: fixed-step RK4 point mass.

Same physics as :class:`reconstruct.flight.solvers.point_mass.PointMass` (drag on the air-relative
velocity, gravity, constant wind; no Coriolis), same tables (the drag curve's fine Mach grid and
the atmosphere sampled on a fine height grid), but compiled with numba. Three kinds of kernel:

* batches (``crossings``): blocks of trajectories in lock-step, structure of arrays, so the compiler vectorises
  across them (``_block_stage``, throughput-bound); the state where each trajectory crosses given downrange stations
  (cubic Hermite inside the step, as the numpy integrator does);
* one trajectory (``path``, ``shot_path`` for simulate: events and output points too): ``_rk4_step`` in registers,
  arranged for the latency of one dependent chain;
* the inverse solver's backward paths to a speed (``to_speed``), with Coriolis and per-trajectory parameters.

The derivative is written once (``_acceleration`` and its air lookup ``_air``, inlined into the kernels; the batch
and one-trajectory kernels compute the same terms in an order suited to them, stated where they do);
tests/test_one_derivative.py holds it against PointMass's, tests/test_point_mass_fast.py and
tests/test_simulate_compiled.py the paths against the numpy integrator.

Without numba the numpy integrator does the same work (slower); ``available()`` tells.
"""

from __future__ import annotations

import signal
import types
from dataclasses import dataclass

import numpy as np

from reconstruct.constants import G0
from reconstruct.physics.drag import GRID_STEP

try:  # numba is optional: a speed path, never the only path
    import numba as _nb
except Exception:  # pragma: no cover
    _nb = None

ALT_STEP = 5.0  # m, atmosphere table resolution (density varies ~0.05 % per 5 m)
BLOCK = 64


def available() -> bool:
    return _nb is not None


def _air_py(height, alt0, rho_tab, a_tab):
    """(density, speed of sound) read linearly from the ALT_STEP tables at ``height`` above the muzzle (``alt0`` =
    the muzzle's offset into the tables)."""
    h = min(max((height + alt0) * (1.0 / ALT_STEP), 0.0), rho_tab.shape[0] - 1.000001)
    ih = int(h)
    fh = h - ih
    return rho_tab[ih] + fh * (rho_tab[ih + 1] - rho_tab[ih]), a_tab[ih] + fh * (a_tab[ih + 1] - a_tab[ih])


def _acceleration_py(height, vx, vy, vz, wx, wy, wz, g, k0, alt0, cd_grid, rho_tab, a_tab):
    """The point-mass acceleration (ax, ay, az) of one state, written once for every kernel: drag on the air-relative
    velocity (wind wx, wy, wz) with Cd(M) and the atmosphere read linearly from their tables, gravity; no Coriolis
    (the kernels that need it add it). ``k0`` = S / 2m times any drag scale. Inlined into the kernels (numba
    ``inline="always"``), so the block kernel's loop over trajectories still vectorises and each kernel keeps its own
    floating-point flags. The one-trajectory stepper (_rk4_step) computes the same terms in another order for speed."""
    ux = vx - wx
    uy = vy - wy
    uz = vz - wz
    v = np.sqrt(ux * ux + uy * uy + uz * uz)
    rho, a = _air(height, alt0, rho_tab, a_tab)
    m = min(v / a * (1.0 / GRID_STEP), cd_grid.shape[0] - 1.000001)
    im = int(m)
    fm = m - im
    cd = cd_grid[im] + fm * (cd_grid[im + 1] - cd_grid[im])
    kk = k0 * rho * cd * v
    return -kk * ux, -kk * uy - g, -kk * uz


if _nb is not None:
    _air = _nb.njit(cache=True, inline="always", error_model="numpy")(_air_py)
    _acceleration = _nb.njit(cache=True, inline="always", error_model="numpy")(_acceleration_py)
else:  # pragma: no cover
    _air, _acceleration = _air_py, _acceleration_py


def _block_air_cells_py(hy, alt0, air, C):
    """Per trajectory of a block, the air table's cell at heights ``hy`` as straight lines in the table coordinate
    u = (h + alt0) / ALT_STEP: density = C[0] + u C[1], 1 / (a GRID_STEP) = C[2] + u C[3]. Read once per step (at
    the first stage) and used by all four: within one cell this is the table's own interpolation; a stage that has
    moved into the next cell (a few centimetres of a 5 m cell at flat fire) extends the line, which differs from the
    next cell's by the table's curvature, ~1e-9 relative."""
    top = air.shape[0] - 1.000001
    for j in range(hy.shape[0]):
        k = int(min(max((hy[j] + alt0) * (1.0 / ALT_STEP), 0.0), top))
        C[0, j] = air[k, 0] - k * air[k, 1]
        C[1, j] = air[k, 1]
        C[2, j] = air[k, 2] - k * air[k, 3]
        C[3, j] = air[k, 3]


def _block_stage_py(w, keep, wt, S, T, A, Sn, wx, wy, wz, g, k0, alt0, top, C, cdt, W, I):
    """One RK4 stage of a block (arrays (component, trajectory)): the stage's input y + w K from the state ``S`` and
    the previous stage's velocities ``T`` (rows 1-3; row 0 the height) and accelerations ``A``, its derivative
    (_acceleration's physics, the air from _block_air_cells' lines ``C``, Cd from the table ``cdt``) into ``T`` and
    ``A``, and the RK4 sum Sn = keep Sn + wt K (keep 0 at the first stage, where w = 0). In two loops the compiler
    vectorises, around the one with the Cd table's reads (indexed loads keep a loop scalar). ``W`` (3, B) and ``I``
    (B,) are scratch; T and A hold finite numbers before the first stage (w K is then exactly 0)."""
    rho, cd, v = W[0], W[1], W[2]
    ctop = cdt.shape[0] - 1.000001
    for j in range(S.shape[1]):
        hy = S[1, j] + w * T[2, j]        # height: the previous stage's vertical speed
        vx = S[3, j] + w * A[0, j]
        vy = S[4, j] + w * A[1, j]
        vz = S[5, j] + w * A[2, j]
        T[0, j] = hy
        T[1, j] = vx
        T[2, j] = vy
        T[3, j] = vz
        u = min(max((hy + alt0) * (1.0 / ALT_STEP), 0.0), top)
        rho[j] = C[0, j] + u * C[1, j]
        ux = vx - wx
        uy = vy - wy
        uz = vz - wz
        v[j] = np.sqrt(ux * ux + uy * uy + uz * uz)
        m = min(v[j] * (C[2, j] + u * C[3, j]), ctop)
        I[j] = int(m)
        cd[j] = m - I[j]
    for j in range(S.shape[1]):
        k = I[j]
        cd[j] = cdt[k, 0] + cd[j] * cdt[k, 1]
    for j in range(S.shape[1]):
        kk = k0 * rho[j] * cd[j] * v[j]
        ax = -kk * (T[1, j] - wx)
        ay = -kk * (T[2, j] - wy) - g
        az = -kk * (T[3, j] - wz)
        A[0, j] = ax
        A[1, j] = ay
        A[2, j] = az
        Sn[0, j] = keep * Sn[0, j] + wt * T[1, j]
        Sn[1, j] = keep * Sn[1, j] + wt * T[2, j]
        Sn[2, j] = keep * Sn[2, j] + wt * T[3, j]
        Sn[3, j] = keep * Sn[3, j] + wt * ax
        Sn[4, j] = keep * Sn[4, j] + wt * ay
        Sn[5, j] = keep * Sn[5, j] + wt * az


def _block_tables(cd_grid, rho_tab, a_tab):
    """The block kernel's tables: air (n, 4) = density, its increment, 1 / (a GRID_STEP), its increment per ALT_STEP
    cell; Cd (m, 2) = value, increment per GRID_STEP cell (the last increments 0). The reciprocal is interpolated
    linearly in place of a: over a 5 m cell they differ by at most 1.4e-9 relative (the second-order term of 1/a;
    tests/test_simulate_compiled.py)."""
    inv = 1.0 / (a_tab * GRID_STEP)
    air = np.empty((rho_tab.shape[0], 4))
    air[:, 0], air[:, 2] = rho_tab, inv
    air[:, 1], air[:, 3] = np.append(np.diff(rho_tab), 0.0), np.append(np.diff(inv), 0.0)
    cdt = np.empty((cd_grid.shape[0], 2))
    cdt[:, 0], cdt[:, 1] = cd_grid, np.append(np.diff(cd_grid), 0.0)
    return air, cdt


def _kernel_py(y0, dt, stations, x_stop, t_max, cdt, air, alt0, k0, wind, g, out_t, out_y):
    """Blocks of BLOCK trajectories in lock-step, structure of arrays (component, trajectory), so every loop over a
    block's trajectories is one vector loop: the RK4 stages (y + w K, then y + dt/6 (K1 + 2 K2 + 2 K3 + K4), as
    _rk4_step's plain form) through _block_stage, then the stations each trajectory crossed in the step (Newton
    on the cubic Hermite in x; velocities on the Hermite with the first and last stage's accelerations)."""
    N = y0.shape[0]
    ns = stations.shape[0]
    nb = (N + BLOCK - 1) // BLOCK
    wx, wy, wz = wind[0], wind[1], wind[2]
    top = air.shape[0] - 1.000001
    for b in _prange(nb):
        lo = b * BLOCK
        n = min(N, lo + BLOCK) - lo
        S = np.empty((6, BLOCK))      # state
        Sn = np.zeros((6, BLOCK))     # state after the step (RK4 sum)
        T = np.zeros((4, BLOCK))      # a stage's input: height, velocity
        A = np.zeros((3, BLOCK))      # a stage's acceleration
        A1 = np.empty((3, BLOCK))     # the first stage's
        C = np.empty((4, BLOCK))      # the air's lines for this step
        W = np.empty((3, BLOCK))
        I = np.empty(BLOCK, np.int64)
        nxt = np.zeros(BLOCK, np.int64)   # next station index per trajectory
        alive = np.zeros(BLOCK, np.bool_)
        for c in range(6):
            for j in range(BLOCK):
                S[c, j] = y0[lo + min(j, n - 1), c]   # the lanes past n copy the last trajectory (never read out)
        for j in range(n):
            alive[j] = True
        t = 0.0
        n_alive = n
        while n_alive > 0 and t < t_max:
            _block_air_cells(S[1], alt0, air, C)
            for st in range(4):
                w = 0.0 if st == 0 else (0.5 * dt if st < 3 else dt)
                _block_stage(w, 0.0 if st == 0 else 1.0, 2.0 if 0 < st < 3 else 1.0, S, T, A, Sn, wx, wy, wz, g, k0,
                             alt0, top, C, cdt, W, I)
                if st == 0:
                    for c in range(3):
                        for j in range(BLOCK):
                            A1[c, j] = A[c, j]
            for c in range(6):
                for j in range(BLOCK):
                    Sn[c, j] = S[c, j] + dt / 6.0 * Sn[c, j]
            for j in range(n):
                if not alive[j]:
                    continue
                while nxt[j] < ns and Sn[0, j] >= stations[nxt[j]]:
                    X = stations[nxt[j]]
                    th = (X - S[0, j]) / (Sn[0, j] - S[0, j])
                    for _it in range(4):  # Newton on the Hermite of x(theta)
                        h00 = 2 * th**3 - 3 * th**2 + 1
                        h10 = th**3 - 2 * th**2 + th
                        h01 = -2 * th**3 + 3 * th**2
                        h11 = th**3 - th**2
                        xv = h00 * S[0, j] + h10 * dt * S[3, j] + h01 * Sn[0, j] + h11 * dt * Sn[3, j]
                        d00 = 6 * th**2 - 6 * th
                        d10 = 3 * th**2 - 4 * th + 1
                        d01 = -6 * th**2 + 6 * th
                        d11 = 3 * th**2 - 2 * th
                        dx = d00 * S[0, j] + d10 * dt * S[3, j] + d01 * Sn[0, j] + d11 * dt * Sn[3, j]
                        th = th - (xv - X) / dx
                    h00 = 2 * th**3 - 3 * th**2 + 1
                    h10 = th**3 - 2 * th**2 + th
                    h01 = -2 * th**3 + 3 * th**2
                    h11 = th**3 - th**2
                    k = nxt[j]
                    out_t[lo + j, k] = t + th * dt
                    for c in range(3):
                        out_y[lo + j, k, c] = (h00 * S[c, j] + h10 * dt * S[c + 3, j] + h01 * Sn[c, j]
                                               + h11 * dt * Sn[c + 3, j])
                    # velocity: cubic Hermite with the accelerations of the first stage and the last (end proxy)
                    for c in range(3):
                        out_y[lo + j, k, c + 3] = (h00 * S[c + 3, j] + h10 * dt * A1[c, j] + h01 * Sn[c + 3, j]
                                                   + h11 * dt * A[c, j])
                    nxt[j] += 1
                if nxt[j] >= ns or Sn[0, j] >= x_stop[lo + j]:
                    alive[j] = False
                    n_alive -= 1
            for c in range(6):
                for j in range(BLOCK):
                    if alive[j]:
                        S[c, j] = Sn[c, j]
            t += dt


# nogil on every kernel: the TUI solves in a worker thread, and a kernel holding the GIL for a second would freeze its
# event loop (and a cancel key) until it returned
if _nb is not None:
    _prange = _nb.prange
    _block_air_cells = _nb.njit(cache=True, inline="always", error_model="numpy")(_block_air_cells_py)
    _block_stage = _nb.njit(cache=True, inline="always", error_model="numpy")(_block_stage_py)
    _kernel = _nb.njit(parallel=True, cache=True, nogil=True, fastmath=True, error_model="numpy")(_kernel_py)
    # small batches: no thread pool (its start-up costs more than one trajectory). Cached too: numba keys its cache
    # file by the function's qualified name and line, so the serial kernel compiles a renamed copy of the same code
    # (one file per variant; without it every process compiled this one afresh, 1.5-5.5 s)
    _serial_py = types.FunctionType(_kernel_py.__code__, _kernel_py.__globals__, "_kernel_serial_py",
                                    _kernel_py.__defaults__, _kernel_py.__closure__)
    _serial_py.__qualname__ = "_kernel_serial_py"
    _kernel_serial = _nb.njit(parallel=False, cache=True, nogil=True, fastmath=False, error_model="numpy")(_serial_py)
else:  # pragma: no cover
    _prange = range
    _block_air_cells, _block_stage = _block_air_cells_py, _block_stage_py
    _kernel = _kernel_serial = _kernel_py


# ---- the thread pool of the parallel kernels ------------------------------------------------------------------------
# Numba's threading layer starts its worker threads at the first parallel call, and they inherit the signal mask of
# the thread that makes it. Left open, a Ctrl-C or SIGTERM sent to the process may land on a worker thread: Python
# then handles it only when the main thread next runs bytecode, not while it sleeps or blocks in a write (the
# commands' "interrupted: nothing written" promise). So the pool is started once with those signals blocked.
_POOL_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT") if hasattr(signal, n))
_pool_started = False


def _spin_up_py(a):
    for i in _prange(a.size):
        a[i] += 1.0


_spin_up = _nb.njit(parallel=True, cache=True, nogil=True)(_spin_up_py) if _nb is not None else _spin_up_py


def start_thread_pool() -> None:
    """Start the parallel kernels' worker threads (once) with the termination signals blocked in them."""
    global _pool_started
    if _pool_started or _nb is None:
        return
    _pool_started = True
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, _POOL_SIGNALS)
    except (AttributeError, OSError, ValueError):   # no pthread signal masks here (Windows)
        old = None
    try:
        _spin_up(np.zeros(64))
    finally:
        if old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


def atmosphere_tables(atmosphere, top: float = 20000.0):
    """Density and speed of sound sampled every ALT_STEP m from sea level -1 km to ``top``."""
    alt = np.arange(-1000.0, top + ALT_STEP, ALT_STEP)
    rho, a = atmosphere.density_and_sound_speed(alt)
    return np.ascontiguousarray(rho, float), np.ascontiguousarray(a, float), 1000.0


_TABLES: dict = {}


def _tables_for(atmosphere):
    key = id(atmosphere)
    hit = _TABLES.get(key)
    if hit is None or hit[0] is not atmosphere:
        hit = (atmosphere, *atmosphere_tables(atmosphere))
        _TABLES.clear()
        _TABLES[key] = hit
    return hit[1:]


def _tabled(projectile, atmosphere):
    """(Cd grid, density table, sound-speed table, table offset of the muzzle height, k0 = S / 2m): the projectile
    and the air as the kernels read them."""
    rho_tab, a_tab, off = _tables_for(atmosphere)
    return (np.ascontiguousarray(projectile.drag.grid_cd, float), rho_tab, a_tab, float(atmosphere.altitude_m + off),
            float(projectile.area / (2.0 * projectile.mass)))


_SLOPES: dict = {}


def _slope_of(cd_grid):
    """Per-cell increments of a Cd grid (last one 0), cached for the grid last asked for: Cd = cd[i] + f slope[i]."""
    hit = _SLOPES.get(id(cd_grid))
    if hit is None or hit[0] is not cd_grid:
        hit = (cd_grid, np.append(np.diff(cd_grid), 0.0))
        _SLOPES.clear()
        _SLOPES[id(cd_grid)] = hit
    return hit[1]


def _derivatives_py(y, wind, g, k0, alt0, cd_grid, rho_tab, a_tab, out):
    for j in range(y.shape[0]):
        out[j, 0] = y[j, 3]
        out[j, 1] = y[j, 4]
        out[j, 2] = y[j, 5]
        out[j, 3], out[j, 4], out[j, 5] = _acceleration(y[j, 1], y[j, 3], y[j, 4], y[j, 5], wind[0], wind[1],
                                                        wind[2], g, k0, alt0, cd_grid, rho_tab, a_tab)


_derivatives = _nb.njit(cache=True, error_model="numpy")(_derivatives_py) if _nb is not None else _derivatives_py


def derivative(projectile, atmosphere, y: np.ndarray, *, wind=(0.0, 0.0, 0.0), gravity: float = G0) -> np.ndarray:
    """The kernels' derivative dy/dt (N, 6) at states ``y`` (N, 6), compiled: for holding it against the reference
    derivative, reconstruct.flight.solvers.point_mass.PointMass (tests/test_one_derivative.py)."""
    y = np.ascontiguousarray(y, float)
    cd, rho_tab, a_tab, alt0, k0 = _tabled(projectile, atmosphere)
    out = np.empty_like(y)
    _derivatives(y, np.asarray(wind, float), float(gravity), k0, alt0, cd, rho_tab, a_tab, out)
    return out


def crossings(projectile, atmosphere, y0: np.ndarray, stations, *, dt: float = 0.015, t_max: float = 60.0,
              wind=(0.0, 0.0, 0.0), gravity: float = G0):
    """States (N, S, 6) and times (N, S) where each trajectory passes downrange ``stations`` (m)."""
    y0 = np.ascontiguousarray(y0, float)
    st = np.ascontiguousarray(np.sort(np.asarray(stations, float)))
    N = y0.shape[0]
    cd, rho_tab, a_tab, alt0, k0 = _tabled(projectile, atmosphere)
    out_t = np.full((N, st.size), np.nan)
    out_y = np.full((N, st.size, 6), np.nan)
    x_stop = np.full(N, st[-1])
    kernel = _kernel if N > 2 * BLOCK else _kernel_serial
    if kernel is _kernel:
        start_thread_pool()
    air, cdt = _block_tables(cd, rho_tab, a_tab)
    kernel(y0, float(dt), st, x_stop, float(t_max), cdt, air, alt0, k0, np.asarray(wind, float), float(gravity),
           out_t, out_y)
    return out_t, out_y


def _cd_near_py(m, i, fi, cd_grid, cd_slope):
    """(Cd, cell, float(cell)) at grid position ``m`` (Mach / GRID_STEP), looked up in cell ``i`` or ``i - 1`` (the
    previous stage's cell: Mach falls about a third of a cell per stage) without converting m to an integer, which
    takes the conversion and the dependent load off the critical path; any other cell, or beyond the grid: the plain
    lookup. ``m - fi`` and ``m - (fi - 1)`` are exact, so Cd is what ``cd[im] + (m - im) cd_slope[im]`` gives."""
    f = m - fi
    lo = f < 0.0
    c_hi = cd_grid[i] + f * cd_slope[i]
    c_lo = cd_grid[i - 1] + (f + 1.0) * cd_slope[i - 1]
    cd = c_lo if lo else c_hi
    if f >= 1.0 or f < -1.0 or i < 1 or m > cd_grid.shape[0] - 1.000001:
        mm = min(m, cd_grid.shape[0] - 1.000001)
        i = int(mm)
        fi = float(i)
        cd = cd_grid[i] + (mm - fi) * cd_slope[i]
    elif lo:
        i = i - 1
        fi = fi - 1.0
    return cd, i, fi


def _drag_factor_py(height, ux, uy, uz, k0, alt0, cd_grid, cd_slope, rho_tab, a_tab, i, fi):
    """(k, cell, float(cell)): k = k0 rho Cd |u| of air velocity ``u``, the drag acceleration being -k u (as
    _acceleration; the speed of sound enters as a reciprocal computed off the critical path)."""
    v = np.sqrt(ux * ux + uy * uy + uz * uz)
    rho, a = _air(height, alt0, rho_tab, a_tab)
    cd, i, fi = _cd_near(v * ((1.0 / GRID_STEP) / a), i, fi, cd_grid, cd_slope)
    return (k0 * rho * v) * cd, i, fi


def _rk4_step_py(x0, x1, x2, x3, x4, x5, dt, wx, wy, wz, g, k0, alt0, cd_grid, cd_slope, rho_tab, a_tab, i, fi):
    """One classical RK4 step of one state, in registers: the new state (6 values) and the Cd cell hint (i, fi).

    A single trajectory is bound by the latency of the chain velocity -> speed -> Cd -> drag -> next stage's
    velocity, so the stages are written in the air-relative velocity e = v - wind with the step fraction folded into
    the drag factor (stage 2: e - (dt/2 k1) e - dt/2 g). Same RK4; the sums differ from the block kernel's order by
    ulps (a path to 1000 m by ~1e-14 m)."""
    w = 0.5 * dt
    gw = g * w
    gd = g * dt
    e3, e4, e5 = x3 - wx, x4 - wy, x5 - wz
    k1, i, fi = _drag_factor(x1, e3, e4, e5, k0, alt0, cd_grid, cd_slope, rho_tab, a_tab, i, fi)
    t1 = w * k1
    s3, s4, s5 = e3 - t1 * e3, (e4 - gw) - t1 * e4, e5 - t1 * e5
    k2, i, fi = _drag_factor(x1 + w * x4, s3, s4, s5, k0, alt0, cd_grid, cd_slope, rho_tab, a_tab, i, fi)
    t2 = w * k2
    q3, q4, q5 = e3 - t2 * s3, (e4 - gw) - t2 * s4, e5 - t2 * s5
    k3, i, fi = _drag_factor(x1 + w * (s4 + wy), q3, q4, q5, k0, alt0, cd_grid, cd_slope, rho_tab, a_tab, i, fi)
    t3 = dt * k3
    r3, r4, r5 = e3 - t3 * q3, (e4 - gd) - t3 * q4, e5 - t3 * q5
    k4, i, fi = _drag_factor(x1 + dt * (q4 + wy), r3, r4, r5, k0, alt0, cd_grid, cd_slope, rho_tab, a_tab, i, fi)
    s = dt / 6.0
    return (x0 + s * (x3 + 2.0 * (s3 + wx) + 2.0 * (q3 + wx) + (r3 + wx)),
            x1 + s * (x4 + 2.0 * (s4 + wy) + 2.0 * (q4 + wy) + (r4 + wy)),
            x2 + s * (x5 + 2.0 * (s5 + wz) + 2.0 * (q5 + wz) + (r5 + wz)),
            x3 - s * (k1 * e3 + 2.0 * k2 * s3 + 2.0 * k3 * q3 + k4 * r3),
            x4 - s * (k1 * e4 + 2.0 * k2 * s4 + 2.0 * k3 * q4 + k4 * r4 + 6.0 * g),
            x5 - s * (k1 * e5 + 2.0 * k2 * s5 + 2.0 * k3 * q5 + k4 * r5), i, fi)


def _steps_py(y0, dt, n_max, t_max, x_max, y_floor, cd_grid, cd_slope, rho_tab, a_tab, alt0, k0, wind, g):
    """One trajectory, every RK4 step recorded: (states (n, 6), n). Stops after the first step that ends below
    ``y_floor``, beyond ``x_max`` or past ``t_max``, or at ``n_max`` rows. The record grows by doubling."""
    out = np.empty((min(n_max, 1024), 6))
    x0, x1, x2, x3, x4, x5 = y0[0], y0[1], y0[2], y0[3], y0[4], y0[5]
    wx, wy, wz = wind[0], wind[1], wind[2]
    out[0, 0], out[0, 1], out[0, 2], out[0, 3], out[0, 4], out[0, 5] = x0, x1, x2, x3, x4, x5
    n = 1
    t = 0.0
    i, fi = 0, 0.0     # Cd cell hint (the first lookup is a plain one)
    stopped = False
    while not stopped:
        cap = out.shape[0]
        while n < cap:  # the hot loop: no growth in it, so the state stays in registers
            x0, x1, x2, x3, x4, x5, i, fi = _rk4_step(x0, x1, x2, x3, x4, x5, dt, wx, wy, wz, g, k0, alt0, cd_grid,
                                                       cd_slope, rho_tab, a_tab, i, fi)
            out[n, 0], out[n, 1], out[n, 2], out[n, 3], out[n, 4], out[n, 5] = x0, x1, x2, x3, x4, x5
            n += 1
            t += dt
            if x1 < y_floor or x0 >= x_max or t >= t_max:
                stopped = True
                break
        if n >= n_max:
            break
        if not stopped:
            grown = np.empty((min(n_max, 2 * cap), 6))
            grown[:n] = out[:n]
            out = grown
    return out, n


def _path_kernel_py(y0, dt, n_max, t_max, x_max, y_floor, cd_grid, cd_slope, rho_tab, a_tab, alt0, k0, wind, g):
    out, n = _steps(y0, dt, n_max, t_max, x_max, y_floor, cd_grid, cd_slope, rho_tab, a_tab, alt0, k0, wind, g)
    return out[:n].copy()


if _nb is not None:
    _cd_near = _nb.njit(cache=True, inline="always", error_model="numpy")(_cd_near_py)
    _drag_factor = _nb.njit(cache=True, inline="always", error_model="numpy")(_drag_factor_py)
    _rk4_step = _nb.njit(cache=True, inline="always", error_model="numpy")(_rk4_step_py)
    _steps = _nb.njit(cache=True, inline="always", error_model="numpy")(_steps_py)
    _path_kernel = _nb.njit(cache=True, nogil=True, error_model="numpy")(_path_kernel_py)
else:  # pragma: no cover
    _cd_near, _drag_factor, _rk4_step, _steps, _path_kernel = (_cd_near_py, _drag_factor_py, _rk4_step_py, _steps_py,
                                                               _path_kernel_py)


def _n_max(dt: float, t_max: float) -> int:
    return int(min(t_max / dt, 5e6)) + 2


def path(projectile, atmosphere, y0, *, dt: float, t_max: float, x_max: float, y_floor: float,
         wind=(0.0, 0.0, 0.0), gravity: float = G0):
    """(t (n,), states (n, 6)) of one trajectory at every RK4 step, compiled; see _steps_py."""
    cd, rho_tab, a_tab, alt0, k0 = _tabled(projectile, atmosphere)
    Y = _path_kernel(np.asarray(y0, float).ravel(), float(dt), _n_max(dt, t_max), float(t_max), float(x_max),
                     float(y_floor), cd, _slope_of(cd), rho_tab, a_tab, alt0, k0, np.asarray(wind, float),
                     float(gravity))
    return np.arange(Y.shape[0]) * dt, Y


# ---- one shot's path with its events and output points (reconstruct.flight.simulate's compiled path) ---------------
# The recorded steps are read as simulate's numpy post-processing read them: the first crossing of each event between
# two recorded steps, located by Newton on the step's cubic Hermite (derivatives at both ends: the end one is the next
# step's first stage), the output points on the same Hermites. Only the order of a few sums differs from the numpy
# version (ulps); tests/test_simulate_compiled.py holds it against the numpy integrator.

OUT_RANGES, OUT_STEP_RANGE, OUT_STEP_TIME, OUT_STEPS = 0, 1, 2, 3
EV_LEVEL, EV_APEX, EV_GROUND, EV_FAR = 0, 1, 2, 3


def _slope_py(Y, i, wind, g, k0, alt0, cd_grid, rho_tab, a_tab, out):
    """dy/dt at recorded row ``i`` into ``out`` (6,)."""
    out[0], out[1], out[2] = Y[i, 3], Y[i, 4], Y[i, 5]
    out[3], out[4], out[5] = _acceleration(Y[i, 1], Y[i, 3], Y[i, 4], Y[i, 5], wind[0], wind[1], wind[2], g, k0, alt0,
                                           cd_grid, rho_tab, a_tab)


def _hermite_roots_py(Y, seg, comp, target, dt, wind, g, k0, alt0, cd_grid, rho_tab, a_tab):
    """theta in [0, 1] where component ``comp`` of each segment's Hermite equals ``target`` (per point): Newton in
    power form from the chord's root, every point stepped until all steps are below 1e-14 (at most 12)."""
    m = seg.shape[0]
    A = np.empty(m)
    B = np.empty(m)
    C = np.empty(m)
    D = np.empty(m)
    th = np.empty(m)
    f0 = np.empty(6)
    f1 = np.empty(6)
    for j in range(m):
        i = seg[j]
        h = (i + 1) * dt - i * dt
        _slope(Y, i, wind, g, k0, alt0, cd_grid, rho_tab, a_tab, f0)
        _slope(Y, i + 1, wind, g, k0, alt0, cd_grid, rho_tab, a_tab, f1)
        y0, y1 = Y[i, comp], Y[i + 1, comp]
        d0, d1 = f0[comp] * h, f1[comp] * h
        A[j] = 2 * y0 + d0 - 2 * y1 + d1
        B[j] = -3 * y0 - 2 * d0 + 3 * y1 - d1
        C[j] = d0
        D[j] = y0 - target[j]
        th[j] = min(max((target[j] - y0) / (y1 - y0) if y1 != y0 else 0.5, 0.0), 1.0)
    for _ in range(12):
        done = True
        for j in range(m):
            der = (3 * A[j] * th[j] + 2 * B[j]) * th[j] + C[j]
            step = (((A[j] * th[j] + B[j]) * th[j] + C[j]) * th[j] + D[j]) / (der if der != 0 else 1e-300)
            th[j] = min(max(th[j] - step, 0.0), 1.0)
            if not abs(step) < 1e-14:
                done = False
        if done:
            break
    return th


def _hermite_at_py(Y, i, th, dt, wind, g, k0, alt0, cd_grid, rho_tab, a_tab, out):
    """State at theta ``th`` of the Hermite of recorded segment ``i`` into ``out`` (6,)."""
    f0 = np.empty(6)
    f1 = np.empty(6)
    _slope(Y, i, wind, g, k0, alt0, cd_grid, rho_tab, a_tab, f0)
    _slope(Y, i + 1, wind, g, k0, alt0, cd_grid, rho_tab, a_tab, f1)
    h = (i + 1) * dt - i * dt
    t2 = th * th
    t3 = th ** 3.0
    h00 = 2 * t3 - 3 * t2 + 1
    h10 = t3 - 2 * t2 + th
    h01 = -2 * t3 + 3 * t2
    h11 = t3 - t2
    for c in range(6):
        out[c] = h00 * Y[i, c] + h10 * h * f0[c] + h01 * Y[i + 1, c] + h11 * h * f1[c]


def _first_crossings_py(Y, n, y_floor, x_max):
    """(x grew at every step, first recorded segments): the first segment (-1: none) where the height falls through
    0 (level) and through ``y_floor`` (ground), the vertical speed through 0 (apex) and x rises through ``x_max``
    (far), in one pass (a crossing needs the earlier value strictly on the other side)."""
    lv = ap = gr = far = -1
    for i in range(n - 1):
        x0, x1 = Y[i, 0], Y[i + 1, 0]
        h0, h1 = Y[i, 1], Y[i + 1, 1]
        if not x1 - x0 > 0:
            return False, lv, ap, gr, far
        if lv < 0 and h0 > 0.0 and h1 <= 0.0:
            lv = i
        if ap < 0 and Y[i, 4] > 0.0 and Y[i + 1, 4] <= 0.0:
            ap = i
        if gr < 0 and h0 > y_floor and h1 <= y_floor:
            gr = i
        if far < 0 and x0 < x_max and x1 >= x_max:
            far = i
    return True, lv, ap, gr, far


def _searchsorted_right_py(a, n, x):
    """numpy.searchsorted(a[:n], x, side="right") for an increasing a."""
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if x < a[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


def _shot_kernel_py(y0, dt, n_max, t_max, x_max, y_floor, cd_grid, cd_slope, rho_tab, a_tab, alt0, k0, wind, g, mode,
                    xs, step):
    """One shot: its steps, events and output points. Returns (status, points (m, 8): t, state and Mach number,
    events (4, 7): t (NaN if none) and state of level, apex, ground, far, end (7,): t and state where the path ended).
    status: 0 ended at the ground or x_max, 1 stopped at t_max / the row limit, 2 x turned back (nothing else
    computed: simulate then uses the adaptive integrator)."""
    Y, n = _steps(y0, dt, n_max, t_max, x_max, y_floor, cd_grid, cd_slope, rho_tab, a_tab, alt0, k0, wind, g)
    events = np.full((4, 7), np.nan)
    end = np.empty(7)
    grew, lv, ap, gr, far = _first_crossings(Y, n, y_floor, x_max)
    if not grew:
        return 2, np.empty((0, 8)), events, end
    st = np.empty(6)
    one = np.empty(1, np.int64)
    tg = np.empty(1)
    for e in range(4):
        i = (lv, ap, gr, far)[e]
        if i < 0:
            continue
        comp, target = ((1, 0.0), (4, 0.0), (1, y_floor), (0, x_max))[e]
        one[0] = i
        tg[0] = target
        th = _hermite_roots(Y, one, comp, tg, dt, wind, g, k0, alt0, cd_grid, rho_tab, a_tab)[0]
        _hermite_at(Y, i, th, dt, wind, g, k0, alt0, cd_grid, rho_tab, a_tab, st)
        events[e, 0] = i * dt + th * ((i + 1) * dt - i * dt)
        for c in range(6):
            events[e, 1 + c] = st[c]
    status = 0
    ground, far = events[EV_GROUND], events[EV_FAR]
    if not np.isnan(ground[0]) and (np.isnan(far[0]) or ground[0] <= far[0]):
        end[:] = ground
    elif not np.isnan(far[0]):
        end[:] = far
    else:
        status = 1
        end[0] = (n - 1) * dt
        for c in range(6):
            end[1 + c] = Y[n - 1, c]
    t_end = end[0]
    for e in (EV_LEVEL, EV_APEX):
        if events[e, 0] > t_end + 1e-12:
            events[e, :] = np.nan
    # output points, as simulate's numpy version (and shot_path.output_times for the integrator) chooses them
    if mode == OUT_RANGES or mode == OUT_STEP_RANGE:
        if mode == OUT_RANGES:
            keep = 0
            for r in xs:
                if r <= end[1] + 1e-9:
                    keep += 1
            X = np.empty(keep)
            keep = 0
            for r in xs:
                if r <= end[1] + 1e-9:
                    X[keep] = r
                    keep += 1
        else:
            X = np.arange(0.0, end[1] + 1e-9, step)
        m = X.shape[0]
        seg = np.empty(m, np.int64)
        for j in range(m):
            seg[j] = min(max(_searchsorted_right(Y[:, 0], n, X[j]) - 1, 0), n - 2)
        th = _hermite_roots(Y, seg, 0, X, dt, wind, g, k0, alt0, cd_grid, rho_tab, a_tab)
        last = seg[m - 1] if m else 0
        extra = mode == OUT_STEP_RANGE and (m == 0 or last * dt + th[m - 1] * ((last + 1) * dt - last * dt)
                                            < t_end - 1e-12)
        times = np.empty(m + 1 if extra else m)
        states = np.empty((times.shape[0], 6))
        for j in range(m):
            i = seg[j]
            times[j] = i * dt + th[j] * ((i + 1) * dt - i * dt)
            _hermite_at(Y, i, th[j], dt, wind, g, k0, alt0, cd_grid, rho_tab, a_tab, states[j])
    elif mode == OUT_STEP_TIME:
        base = np.arange(0.0, t_end, step)
        m = base.shape[0]
        times = np.empty(m + 1)
        times[:m] = base
        times[m] = t_end
        states = np.empty((m + 1, 6))
        T = np.arange(n) * dt
        for j in range(m + 1):
            i = min(max(_searchsorted_right(T, n, times[j]) - 1, 0), n - 2)
            th = min(max((times[j] - T[i]) / (T[i + 1] - T[i]), 0.0), 1.0)
            _hermite_at(Y, i, th, dt, wind, g, k0, alt0, cd_grid, rho_tab, a_tab, states[j])
        extra = False
    else:
        m = 0
        while m < n and m * dt < t_end:
            m += 1
        times = np.empty(m + 1)
        states = np.empty((m + 1, 6))
        for j in range(m):
            times[j] = j * dt
            for c in range(6):
                states[j, c] = Y[j, c]
        extra = True
    if extra:
        times[-1] = t_end
        for c in range(6):
            states[-1, c] = end[1 + c]
    out = np.empty((times.shape[0], 8))
    for j in range(times.shape[0]):
        out[j, 0] = times[j]
        for c in range(6):
            out[j, 1 + c] = states[j, c]
        out[j, 7] = _mach(states[j], wind, alt0, rho_tab, a_tab)
    return status, out, events, end


def _mach_py(s, wind, alt0, rho_tab, a_tab):
    """Mach number of state ``s``: air speed over the tabled speed of sound (as _acceleration reads it)."""
    ux, uy, uz = s[3] - wind[0], s[4] - wind[1], s[5] - wind[2]
    return np.sqrt(ux * ux + uy * uy + uz * uz) / _air(s[1], alt0, rho_tab, a_tab)[1]


if _nb is not None:
    _slope = _nb.njit(cache=True, inline="always", error_model="numpy")(_slope_py)
    _hermite_roots = _nb.njit(cache=True, error_model="numpy")(_hermite_roots_py)
    _hermite_at = _nb.njit(cache=True, error_model="numpy")(_hermite_at_py)
    _first_crossings = _nb.njit(cache=True, error_model="numpy")(_first_crossings_py)
    _searchsorted_right = _nb.njit(cache=True, error_model="numpy")(_searchsorted_right_py)
    _mach = _nb.njit(cache=True, inline="always", error_model="numpy")(_mach_py)
    _shot_kernel = _nb.njit(cache=True, nogil=True, error_model="numpy")(_shot_kernel_py)
else:  # pragma: no cover
    _slope, _hermite_roots, _hermite_at, _first_crossings, _searchsorted_right, _mach, _shot_kernel = (
        _slope_py, _hermite_roots_py, _hermite_at_py, _first_crossings_py, _searchsorted_right_py, _mach_py,
        _shot_kernel_py)


@dataclass
class ShotPath:
    """One shot's path as simulate's compiled path returns it (see _shot_kernel_py)."""

    status: int              # 0 ended at the ground or x_max, 1 stopped at t_max, 2 x turned back (nothing computed)
    points: np.ndarray       # (m, 8) output points: t, state (6), Mach number
    events: np.ndarray       # (4, 7) t and state of level, apex, ground, far (NaN where none)
    end: np.ndarray          # (7,) t and state where the path ended


_NO_STATIONS = np.zeros(0)


def shot_path(projectile, atmosphere, y0, *, dt: float, t_max: float, x_max: float, y_floor: float, mode: int,
              xs=(), step: float = 0.0, wind=(0.0, 0.0, 0.0), gravity: float = G0) -> ShotPath:
    """One shot's RK4 path with its events and output points, all compiled: ``mode`` OUT_RANGES (at ``xs``),
    OUT_STEP_RANGE / OUT_STEP_TIME (every ``step`` m / s), OUT_STEPS (every step)."""
    cd, rho_tab, a_tab, alt0, k0 = _tabled(projectile, atmosphere)
    r = _shot_kernel(np.asarray(y0, float).ravel(), float(dt), _n_max(dt, t_max), float(t_max), float(x_max),
                     float(y_floor), cd, _slope_of(cd), rho_tab, a_tab, alt0, k0, np.array(wind, float),
                     float(gravity), int(mode), np.array(xs, float).ravel() if len(xs) else _NO_STATIONS, float(step))
    return ShotPath(*r)


# ---- until a speed: the inverse solver's backward paths ------------------------------------------------------------
# Each trajectory is integrated (forward or backward in time, RK4 with the integrator's step rule: |dt|, the last step
# shortened onto t_end) until its speed rises through v_stop (the muzzle), its x falls through x_low (too far), its
# height rises through y_high (too high), or t_end. The crossings are located exactly as reconstruct.flight.integrate
# locates events: Illinois on the step's cubic Hermite (end derivative evaluated at the step's end). Per-trajectory
# drag scale and wind offset, Earth's rotation as one angular velocity (shot frame): the PointMass the inverse uses.
# tests/test_point_mass_fast.py holds it against integrate(PointMass(...)).

EVENT_SPEED, EVENT_FAR, EVENT_HIGH = 0, 1, 2


def _accel_rot_py(y, out, wx, wy, wz, g, k, ox, oy, oz, alt0, cd_grid, rho_tab, a_tab):
    """dy/dt of one state into ``out`` (6,): the shared acceleration plus Coriolis -2 omega x v."""
    ax, ay, az = _acceleration(y[1], y[3], y[4], y[5], wx, wy, wz, g, k, alt0, cd_grid, rho_tab, a_tab)
    out[0] = y[3]
    out[1] = y[4]
    out[2] = y[5]
    out[3] = ax - 2.0 * (oy * y[5] - oz * y[4])
    out[4] = ay - 2.0 * (oz * y[3] - ox * y[5])
    out[5] = az - 2.0 * (ox * y[4] - oy * y[3])


def _hermite_into_py(y0, f0, y1, f1, h, th, out):
    h00 = 2 * th**3 - 3 * th**2 + 1
    h10 = th**3 - 2 * th**2 + th
    h01 = -2 * th**3 + 3 * th**2
    h11 = th**3 - th**2
    for c in range(6):
        out[c] = h00 * y0[c] + h10 * h * f0[c] + h01 * y1[c] + h11 * h * f1[c]


def _event_value_py(kind, y, v_stop, x_low, y_high):
    if kind == EVENT_SPEED:
        return np.sqrt(y[3] * y[3] + y[4] * y[4] + y[5] * y[5]) - v_stop
    if kind == EVENT_FAR:
        return x_low - y[0]
    return y[1] - y_high


def _locate_py(kind, g0, g1, y0, f0, y1, f1, h, v_stop, x_low, y_high, tmp):
    """theta in [0, 1] of the event's root on the step's Hermite: Illinois, as integrate._locate."""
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
        gm = _event_value(kind, tmp, v_stop, x_low, y_high)
        same_b = np.sign(gm) == np.sign(gb)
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


def _to_speed_py(y0, v_stop, t_end, dt, drag_scale, wind, omega, x_low, y_high, g, k0, alt0, cd_grid, rho_tab,
                 a_tab, hit_t, hit_y, end_t, end_y, steps, rec_t, rec_y):
    N = y0.shape[0]
    M = rec_t.shape[1]
    ox, oy, oz = omega[0], omega[1], omega[2]
    for i in _prange(N):
        y = np.empty(6)
        yn = np.empty(6)
        tmp = np.empty(6)
        K = np.empty((4, 6))
        f1 = np.empty(6)
        gp = np.empty(3)
        gn = np.empty(3)
        for c in range(6):
            y[c] = y0[i, c]
        wx, wy, wz = wind[i, 0], wind[i, 1], wind[i, 2]
        k = k0 * drag_scale[i]
        vs = v_stop[i]
        te = t_end[i]
        sgn = 1.0 if te >= 0.0 else -1.0
        t = 0.0
        for e in range(3):
            gp[e] = _event_value(e, y, vs, x_low, y_high)
        n = 0
        nxt = 0                      # next recording time
        alive = t * sgn < te * sgn
        n_max = int(abs(te) / dt) + 4
        while alive and n < n_max:
            n += 1
            h = min(dt, (te - t) * sgn) * sgn
            for stage in range(4):
                if stage == 0:
                    for c in range(6):
                        tmp[c] = y[c]
                else:
                    w = 0.5 * h if stage < 3 else h
                    for c in range(6):
                        tmp[c] = y[c] + w * K[stage - 1, c]
                _accel_rot(tmp, K[stage], wx, wy, wz, g, k, ox, oy, oz, alt0, cd_grid, rho_tab, a_tab)
            for c in range(6):
                yn[c] = y[c] + (h / 6) * (K[0, c] + 2 * K[1, c] + 2 * K[2, c] + K[3, c])
            stop = np.inf
            have_f1 = False
            for e in range(3):
                gn[e] = _event_value(e, yn, vs, x_low, y_high)
                if gp[e] < 0 and gn[e] >= 0:
                    if not have_f1:
                        _accel_rot(yn, f1, wx, wy, wz, g, k, ox, oy, oz, alt0, cd_grid, rho_tab, a_tab)
                        have_f1 = True
                    th = _locate(e, gp[e], gn[e], y, K[0], yn, f1, h, vs, x_low, y_high, tmp)
                    if e == EVENT_SPEED:
                        _hermite_into(y, K[0], yn, f1, h, th, tmp)
                        hit_t[i] = t + th * h
                        for c in range(6):
                            hit_y[i, c] = tmp[c]
                    if th < stop:
                        stop = th
                gp[e] = gn[e]
            # positions at the recording times inside this step (before a stop in it)
            lim = stop if stop < np.inf else 1.0
            while nxt < M and (rec_t[i, nxt] - t) * sgn <= lim * h * sgn:
                if not have_f1:
                    _accel_rot(yn, f1, wx, wy, wz, g, k, ox, oy, oz, alt0, cd_grid, rho_tab, a_tab)
                    have_f1 = True
                _hermite_into(y, K[0], yn, f1, h, (rec_t[i, nxt] - t) / h, tmp)
                for c in range(3):
                    rec_y[i, nxt, c] = tmp[c]
                nxt += 1
            if stop < np.inf:
                _hermite_into(y, K[0], yn, f1, h, stop, tmp)
                t = t + stop * h
                for c in range(6):
                    y[c] = tmp[c]
                alive = False
            else:
                t = t + h
                for c in range(6):
                    y[c] = yn[c]
            if t * sgn >= te * sgn - 1e-15:
                alive = False
        end_t[i] = t
        for c in range(6):
            end_y[i, c] = y[c]
        steps[i] = n


if _nb is not None:
    _accel_rot = _nb.njit(cache=True, inline="always", error_model="numpy")(_accel_rot_py)
    _hermite_into = _nb.njit(cache=True, inline="always", error_model="numpy")(_hermite_into_py)
    _event_value = _nb.njit(cache=True, inline="always", error_model="numpy")(_event_value_py)
    _locate = _nb.njit(cache=True, error_model="numpy")(_locate_py)
    _to_speed = _nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")(_to_speed_py)
else:  # pragma: no cover
    _accel_rot, _hermite_into, _event_value, _locate, _to_speed = (
        _accel_rot_py, _hermite_into_py, _event_value_py, _locate_py, _to_speed_py)


@dataclass
class SpeedCrossing:
    """Where each trajectory's speed reached ``v_stop`` (t, y NaN where it did not), and where it stopped."""

    t: np.ndarray          # (N,) time of the crossing
    y: np.ndarray          # (N, 6) state there
    end_t: np.ndarray      # (N,) where the trajectory stopped: the crossing, an x_low / y_high stop, or t_end
    end_y: np.ndarray      # (N, 6)
    n_steps: int           # the most steps any trajectory took
    recorded: np.ndarray | None = None   # (N, M, 3) positions at the recording times (NaN where not reached)

    @property
    def found(self) -> np.ndarray:
        return np.isfinite(self.t)


CHUNK = 8192   # trajectories per kernel call, so a long batch can report progress


def to_speed(projectile, atmosphere, y0, v_stop, t_end, dt: float, *, drag_scale=None, wind_offset=None, omega=None,
             x_low: float = -np.inf, y_high: float = np.inf, gravity: float = G0, record_times=None,
             progress=None) -> SpeedCrossing:
    """Integrate states ``y0`` (N, 6) from t = 0 towards ``t_end`` (N,) (backward when negative) until each one's
    speed rises through ``v_stop`` (N,), its x falls through ``x_low`` or its height rises through ``y_high``; see the
    comment above. ``drag_scale`` (N,), ``wind_offset`` (N, 3) (shot frame), ``omega`` (3,) Earth's rotation in the
    shot frame (zero: no Coriolis). ``record_times`` (N, M), each row ordered in the direction of integration: the
    positions there (``SpeedCrossing.recorded`` (N, M, 3), NaN where the path stopped before). ``progress(fraction)``
    between chunks of CHUNK trajectories."""
    y0 = np.ascontiguousarray(y0, float)
    N = y0.shape[0]
    v_stop = np.ascontiguousarray(np.broadcast_to(np.asarray(v_stop, float), (N,)))
    t_end = np.ascontiguousarray(np.broadcast_to(np.asarray(t_end, float), (N,)))
    ds = np.ones(N) if drag_scale is None else np.ascontiguousarray(np.broadcast_to(np.asarray(drag_scale, float),
                                                                                     (N,)))
    wind = np.zeros((N, 3)) if wind_offset is None else np.ascontiguousarray(wind_offset, float)
    om = np.zeros(3) if omega is None else np.ascontiguousarray(omega, float)
    cd, rho_tab, a_tab, alt0, k0 = _tabled(projectile, atmosphere)
    hit_t = np.full(N, np.nan)
    hit_y = np.full((N, 6), np.nan)
    end_t = np.empty(N)
    end_y = np.empty((N, 6))
    steps = np.zeros(N, np.int64)
    start_thread_pool()
    rec_t = np.zeros((N, 0)) if record_times is None else np.ascontiguousarray(record_times, float)
    rec_y = np.full((N, rec_t.shape[1], 3), np.nan)
    for lo in range(0, N, CHUNK):
        s = slice(lo, min(N, lo + CHUNK))
        _to_speed(y0[s], v_stop[s], t_end[s], float(abs(dt)), ds[s], wind[s], om, float(x_low), float(y_high),
                  float(gravity), k0, alt0, cd, rho_tab, a_tab, hit_t[s], hit_y[s], end_t[s], end_y[s], steps[s],
                  rec_t[s], rec_y[s])
        if progress is not None:
            progress(min(N, lo + CHUNK) / N)
    return SpeedCrossing(hit_t, hit_y, end_t, end_y, int(steps.max()) if N else 0,
                         None if record_times is None else rec_y)
