"""One batched integrator for every solver.

A batch is N trajectories with k states each: arrays of shape (N, k). The derivative function
has the signature ``rhs(t, y, idx) -> dy`` where ``t`` is (n,), ``y`` is (n, k) and ``idx`` the
indices (into the batch) of the n trajectories still flying, so per-trajectory parameters can
be picked with ``param[idx]``. Finished trajectories drop out of the arithmetic.

Methods: fixed-step classical RK4 (lock-step, cheap, predictable for tabulated Cd kinks) and
adaptive Dormand-Prince 5(4) with its quartic dense output, each trajectory with its own step.
Both integrate forward or backward in time (``t_end < t0``). Events are zero crossings of
``g(t, y, idx)`` located inside a step on the method's continuous extension (cubic Hermite for
RK4, the DOPRI5 interpolant otherwise); a terminal event stops that trajectory at the root.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

Rhs = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass
class Event:
    """A zero crossing of ``fn(t, y, idx)``.

    direction: -1 records only falling crossings (g goes from > 0 to <= 0), +1 only rising, 0 both.
    A crossing needs the previous value strictly on the other side, so a path that starts
    exactly on a plane (a muzzle at height 0) does not end there.
    """

    name: str
    fn: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
    terminal: bool = False
    direction: int = 0


@dataclass
class EventHits:
    t: np.ndarray       # (N,) time of the first crossing, NaN if none
    y: np.ndarray       # (N, k) state there, NaN if none

    @property
    def found(self) -> np.ndarray:
        return np.isfinite(self.t)


@dataclass
class Solution:
    t: np.ndarray                  # (N,) final time of each trajectory
    y: np.ndarray                  # (N, k) final state
    status: np.ndarray             # (N,) 0 reached t_end, 1 terminal event, -1 step limit
    terminal_event: np.ndarray     # (N,) name index of the event that stopped it (-1 none)
    events: dict[str, EventHits]
    n_steps: int
    n_rhs: int
    # Recorded steps (only with record=True): times (S, N), states (S, N, k), alive (S, N)
    ts: np.ndarray | None = None
    ys: np.ndarray | None = None
    alive: np.ndarray | None = None
    _dense: list = field(default_factory=list, repr=False)
    method: str = "rk4"

    def trajectory(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Recorded (t, y) of trajectory ``i`` (steps it was flying, plus its end point)."""
        if self.ts is None:
            raise ValueError("integrate(..., record=True) is needed for step history")
        a = self.alive[:, i]
        last = np.nonzero(a)[0]
        n = (last[-1] + 2) if last.size else 1
        n = min(n, self.ts.shape[0])
        return self.ts[:n, i], self.ys[:n, i, :]

    def sample(self, i: int, times) -> np.ndarray:
        """Dense output of trajectory ``i`` at ``times`` (within its recorded span; NaN outside it)."""
        if self.ts is None:
            raise ValueError("integrate(..., record=True) is needed for dense output")
        times = np.atleast_1d(np.asarray(times, float))
        out = np.full((times.size, self.y.shape[1]), np.nan)
        tt, _ = self.trajectory(i)
        if tt.size < 2:
            return out
        sgn = 1.0 if tt[-1] >= tt[0] else -1.0
        inside = (sgn * times >= sgn * tt[0]) & (sgn * times <= sgn * tt[-1])
        if not inside.any():
            return out
        seg = np.clip(np.searchsorted(sgn * tt, sgn * times[inside], side="right") - 1, 0, tt.size - 2)
        while np.any(bad := tt[seg + 1] == tt[seg]) and np.any(seg[bad] > 0):  # zero-length steps: the one before
            seg = np.where(bad & (seg > 0), seg - 1, seg)
        data = self._steps_of(i, tt.size - 1)
        h = data[-1][seg]  # the full step; a terminal event may have cut the last one short
        theta = (times[inside] - tt[seg]) / h
        if self.method == "rk4":
            y0, f0, y1, f1, _ = data
            out[inside] = _hermite(y0[seg], f0[seg], y1[seg], f1[seg], h, theta)
        else:
            y0, Q, _ = data
            out[inside] = _dopri_dense(y0[seg], Q[seg], h, theta)
        return out

    def _steps_of(self, i: int, n: int):
        """The dense-output data of trajectory ``i`` stacked over its first ``n`` steps (cached)."""
        cache = self.__dict__.setdefault("_step_cache", {})
        if i not in cache:
            cache[i] = tuple(np.stack([d[j][i] for d in self._dense[:n]]) for j in range(len(self._dense[0])))
        return cache[i]


# Dormand-Prince 5(4) tableau and Shampine's dense-output matrix (as in scipy's RK45).
_C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1])
_A = [
    [],
    [1 / 5],
    [3 / 40, 9 / 40],
    [44 / 45, -56 / 15, 32 / 9],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
]
_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array([
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])


def _hermite(y0, f0, y1, f1, h, theta):
    """Cubic Hermite between two steps; theta (n,) in [0, 1], h (n,)."""
    th = theta[:, None]
    h = h[:, None]
    h00 = 2 * th**3 - 3 * th**2 + 1
    h10 = th**3 - 2 * th**2 + th
    h01 = -2 * th**3 + 3 * th**2
    h11 = th**3 - th**2
    return h00 * y0 + h10 * h * f0 + h01 * y1 + h11 * h * f1


def _dopri_dense(y0, Q, h, theta):
    """y(theta) = y0 + h * Q @ [theta, theta^2, theta^3, theta^4]; Q (n, k, 4)."""
    p = np.stack([theta, theta**2, theta**3, theta**4], axis=-1)  # (n, 4)
    return y0 + h[:, None] * np.einsum("nkj,nj->nk", Q, p)


def integrate(
    rhs: Rhs,
    t0,
    y0: np.ndarray,
    t_end,
    *,
    method: str = "rk4",
    dt: float | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-8,
    max_step: float = np.inf,
    first_step: float | None = None,
    events: list[Event] | tuple = (),
    record: bool = False,
    max_steps: int = 1_000_000,
    progress: Callable[[float], None] | None = None,
) -> Solution:
    """Integrate a batch from ``t0`` to ``t_end`` (scalar or (N,)); backward if t_end < t0.

    RK4 needs ``dt`` (its magnitude; the sign follows the direction). DOPRI5 uses
    ``rtol``/``atol`` with steps capped by ``max_step`` (cap it for tabulated Cd: an
    adaptive controller cannot see the kinks of a table it only samples).
    ``progress`` is called with the fraction of trajectories finished.
    """
    y = np.array(y0, dtype=float, ndmin=2, copy=True)
    N, k = y.shape
    t = np.broadcast_to(np.asarray(t0, float), (N,)).copy()
    t_end = np.broadcast_to(np.asarray(t_end, float), (N,)).copy()
    sign = np.where(t_end >= t, 1.0, -1.0)
    if method == "auto":  # a shot's "auto" means the compiled engine where simulate can use it; here, DOPRI5
        method = "dopri5"
    if method not in ("rk4", "dopri5"):
        raise ValueError(f"unknown method {method!r} (rk4 | dopri5)")
    if method == "rk4" and not dt:
        raise ValueError("RK4 needs a step dt")

    status = np.zeros(N, dtype=int)
    term_event = np.full(N, -1, dtype=int)
    alive = t * sign < t_end * sign
    hits = {e.name: EventHits(np.full(N, np.nan), np.full((N, k), np.nan)) for e in events}
    all_idx = np.arange(N)
    g_prev = [e.fn(t, y, all_idx) for e in events]
    n_rhs = 0

    ts, ys, al, dense = ([t.copy()], [y.copy()], [alive.copy()], []) if record else (None, None, None, [])

    if method == "dopri5":
        f_cur = rhs(t, y, all_idx)
        n_rhs += 1
        if first_step is None:
            scale = atol + np.abs(y) * rtol
            d0 = np.sqrt(np.mean((y / scale) ** 2, axis=1))
            d1 = np.sqrt(np.mean((f_cur / scale) ** 2, axis=1))
            h_abs = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / np.maximum(d1, 1e-300))
        else:
            h_abs = np.full(N, float(first_step))
        h_abs = np.minimum(h_abs, max_step)

    steps = 0
    while alive.any() and steps < max_steps:
        steps += 1
        idx = np.nonzero(alive)[0]
        ta, ya, sa = t[idx], y[idx], sign[idx]
        remaining = (t_end[idx] - ta) * sa
        if method == "rk4":
            h = np.minimum(abs(dt), remaining) * sa
            k1 = rhs(ta, ya, idx)
            k2 = rhs(ta + h / 2, ya + (h / 2)[:, None] * k1, idx)
            k3 = rhs(ta + h / 2, ya + (h / 2)[:, None] * k2, idx)
            k4 = rhs(ta + h, ya + h[:, None] * k3, idx)
            n_rhs += 4
            yn = ya + (h / 6)[:, None] * (k1 + 2 * k2 + 2 * k3 + k4)
            tn = ta + h
            f0, f1 = k1, None
            acc = np.ones(idx.size, bool)
            Q = None
        else:
            ha = np.minimum(h_abs[idx], remaining)
            h = ha * sa
            K = np.empty((7, idx.size, k))
            K[0] = f_cur[idx]
            for s in range(1, 6):
                dy = sum(_A[s][j] * K[j] for j in range(s))
                K[s] = rhs(ta + _C[s] * h, ya + h[:, None] * dy, idx)
            yn = ya + h[:, None] * np.tensordot(_B, K[:6], axes=1)
            tn = ta + h
            K[6] = rhs(tn, yn, idx)
            n_rhs += 6
            err_vec = h[:, None] * np.tensordot(_E, K, axes=1)
            scale = atol + np.maximum(np.abs(ya), np.abs(yn)) * rtol
            err = np.sqrt(np.mean((err_vec / scale) ** 2, axis=1))
            acc = err <= 1.0
            with np.errstate(divide="ignore"):
                fac = np.where(err == 0, 10.0, np.clip(0.9 * err ** -0.2, 0.2, 10.0))
            fac = np.where(acc, fac, np.minimum(fac, 1.0))
            h_abs[idx] = np.minimum(ha * fac, max_step)
            f0, f1 = K[0], K[6]
            Q = np.einsum("snk,sj->nkj", K, _P)
            if not acc.any():
                if record:
                    pass
                continue
            idx, ta, ya, yn, tn, h, f0, f1, Q = (a[acc] for a in (idx, ta, ya, yn, tn, h, f0, f1, Q))
            f_cur[idx] = f1

        # events on the accepted steps
        stop_theta = np.full(idx.size, np.inf)
        stop_event = np.full(idx.size, -1)
        f1_cache = f1
        for ei, ev in enumerate(events):
            g0 = g_prev[ei][idx]
            g1 = ev.fn(tn, yn, idx)
            if ev.direction < 0:
                cross = (g0 > 0) & (g1 <= 0)
            elif ev.direction > 0:
                cross = (g0 < 0) & (g1 >= 0)
            else:
                cross = ((g0 > 0) & (g1 <= 0)) | ((g0 < 0) & (g1 >= 0))
            cross &= ~np.isfinite(hits[ev.name].t[idx])
            if cross.any():
                c = np.nonzero(cross)[0]
                if method == "rk4" and f1_cache is None:
                    f1_cache = rhs(tn, yn, idx)
                    n_rhs += 1
                theta = _locate(ev, method, c, idx, ta, ya, yn, h, f0, f1_cache, Q, g0[c], g1[c])
                tc = ta[c] + theta * h[c]
                yc = _interp(method, c, ya, yn, h, f0, f1_cache, Q, theta)
                hits[ev.name].t[idx[c]] = tc
                hits[ev.name].y[idx[c]] = yc
                if ev.terminal:
                    better = theta < stop_theta[c]
                    stop_theta[c[better]] = theta[better]
                    stop_event[c[better]] = ei
            g_prev[ei][idx] = g1

        if record:
            full_y0 = np.full((N, k), np.nan); full_y0[idx] = ya
            full_y1 = np.full((N, k), np.nan); full_y1[idx] = yn
            full_h = np.full(N, np.nan); full_h[idx] = h
            if method == "rk4":
                if f1_cache is None:
                    f1_cache = rhs(tn, yn, idx)
                    n_rhs += 1
                full_f0 = np.full((N, k), np.nan); full_f0[idx] = f0
                full_f1 = np.full((N, k), np.nan); full_f1[idx] = f1_cache
                dense.append((full_y0, full_f0, full_y1, full_f1, full_h))
            else:
                full_Q = np.full((N, k, 4), np.nan); full_Q[idx] = Q
                dense.append((full_y0, full_Q, full_h))

        t[idx] = tn
        y[idx] = yn
        stopped = np.isfinite(stop_theta)
        if stopped.any():
            c = np.nonzero(stopped)[0]
            t[idx[c]] = ta[c] + stop_theta[c] * h[c]
            y[idx[c]] = _interp(method, c, ya, yn, h, f0, f1_cache, Q, stop_theta[c])
            status[idx[c]] = 1
            term_event[idx[c]] = stop_event[c]
            alive[idx[c]] = False
        done = (t[idx] * sign[idx]) >= (t_end[idx] * sign[idx]) - 1e-15
        alive[idx[done]] = False
        if record:
            ts.append(t.copy()); ys.append(y.copy()); al.append(alive.copy())
        if progress is not None and steps % 16 == 0:
            progress(1.0 - alive.mean())
    status[alive] = -1
    if progress is not None:
        progress(1.0)
    sol = Solution(t, y, status, term_event, hits, steps, n_rhs, method=method)
    if record:
        sol.ts = np.array(ts)
        sol.ys = np.array(ys)
        # alive[s] = flying during step s -> step s+1
        sol.alive = np.array(al[:-1]) if len(al) > 1 else np.array(al)
        sol._dense = dense
    return sol


def _interp(method, c, ya, yn, h, f0, f1, Q, theta):
    if method == "rk4":
        return _hermite(ya[c], f0[c], yn[c], f1[c], h[c], theta)
    return _dopri_dense(ya[c], Q[c], h[c], theta)


def _locate(ev, method, c, idx, ta, ya, yn, h, f0, f1, Q, g0, g1, iters=50):
    """Illinois (modified regula falsi) for theta in [0, 1] on the continuous extension, vectorised."""
    a = np.zeros(c.size)
    b = np.ones(c.size)
    ga, gb = g0.astype(float).copy(), g1.astype(float).copy()
    side = np.zeros(c.size, int)
    m_old = np.full(c.size, -1.0)
    m = 0.5 * (a + b)
    for _ in range(iters):
        denom = gb - ga
        safe = np.where(denom != 0, denom, 1.0)
        m = np.where(denom != 0, b - gb * (b - a) / safe, 0.5 * (a + b))
        m = np.clip(m, a, b)
        gm = ev.fn(ta[c] + m * h[c], _interp(method, c, ya, yn, h, f0, f1, Q, m), idx[c])
        same_b = np.sign(gm) == np.sign(gb)      # root lies in [a, m]
        ga = np.where(same_b & (side == -1), ga / 2, ga)
        gb = np.where(~same_b & (side == 1), gb / 2, gb)
        b = np.where(same_b, m, b)
        gb = np.where(same_b, gm, gb)
        a = np.where(~same_b, m, a)
        ga = np.where(~same_b, gm, ga)
        side = np.where(same_b, -1, 1)
        if np.all((np.abs(m - m_old) < 1e-13) | (gm == 0)):
            break
        m_old = m
    return m
