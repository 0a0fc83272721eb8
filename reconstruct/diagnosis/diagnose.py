"""Confront the model with measured data: residuals, their pattern, the named cause, the extended model, the gain.

Pipeline (``diagnose(session)``):

1. the nominal run: the model the session implies (point mass, or the point-mass rocket proxy with a [motor]);
   residuals per observed quantity and per shot, and their pattern (bias, trend against range and time, growth
   law, vertical against lateral, trend against Mach);
2. screening: one batched run at the current model plus a finite-difference column for every parameter of every
   applicable candidate (and every option of the unit slips) gives each candidate's linearised best fit;
3. refinement: the most promising candidates are fitted with scipy.optimize.least_squares (weighted by the
   sigmas, bounded, Jacobian by batched forward differences; standard errors from (J^T J)^-1, inflated by
   sqrt(chi2/dof) when that exceeds 1);
4. selection by BIC = chi2 + k ln n: a candidate is accepted when it lowers the BIC by at least
   ``threshold`` (10: "very strong" evidence) and the search continues greedily from the extended model;
   candidates within 2 of the winner's BIC are reported as indistinguishable, with the measurement that would
   separate them; nothing accepted = "no significant discrepancy";
5. gain: weighted RMS of the residuals, nominal against extended, in-sample and leave-one-shot-out;
6. self-judgement: the numerics step is checked against a half-step run; rows the best model's path never
   reaches are named and excluded (the search is redone without them); the best model's chi2 is judged against
   the chi2 distribution ("not explained" when improbable AND large); outlying values, exact duplicate rows,
   and a catalogue with no applicable candidate are named in the verdict.

Every run of the model is one batch over configs x shots: the compiled extended point mass
(reconstruct.flight.solvers.extended_point_mass_fast), or where it cannot hold the batch the numpy derivative through
the batched integrator (the same RK4 steps, events and reading of the rows; ``COMPILED``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np
from scipy.optimize import least_squares, lsq_linear
# scipy.special, not scipy.stats (0.3-0.5 s of import): chi2.sf is chdtrc(k, x) and norm.cdf is ndtr, the same routines
from scipy.special import chdtrc

from reconstruct.diagnosis import effects as fx
from reconstruct.diagnosis.effects import CATALOGUE, Context, ExtendedPointMass, Setup
from reconstruct.diagnosis.stability import DEFAULT_B, bootstrap_selection
from reconstruct.diagnosis.unexplained import assess as assess_unexplained
from reconstruct.errors import InputError
from reconstruct.flight.integrate import Event, integrate
from reconstruct.inputs.observations import ANCHORS, COLUMN_OF, QUANTITIES, UNIT_OF, Observations, Session
from reconstruct.inputs.observations import parse_observation_rows
from reconstruct.inputs.observations import LABEL_OF
from reconstruct.inputs.observations import session_from_dict

PENALTY = 1e3          # normalised residual given to an observation the model path never reaches
DEFAULT_THRESHOLD = 10.0
#: two selected effects whose fitted parameters have a partial canonical correlation at least this are reported
#: confounded: 90 % of the later one's signal is the other's, each one's standard error >= 3.2x its own alone
CONFOUNDED_CORRELATION = 0.95
#: effect -> the simpler effects it contains as a special case (it must beat them by the threshold)
NESTS = {"drag_mach_shape": ("drag_scale", "air_density")}

# -- the diagnosis judges its own fit -------------------------------------------------------------------------
#: "Not explained" needs BOTH: p < NOT_EXPLAINED_P under the chi2 distribution with n - k degrees of freedom
#: (a correct model with correct sigmas is called unexplained in one session in a million), AND chi2/dof above
#: NOT_EXPLAINED_FACTOR (RMS above 1.7 sigma): for large n the p-value alone would already flag sigmas stated
#: 20 % too small (n = 1000: p = 1e-6 at chi2/n = 1.24), which is a caveat, not a failed model.
NOT_EXPLAINED_P = 1e-6
NOT_EXPLAINED_FACTOR = 3.0
#: An outlier: |standardized residual| > OUTLIER_Z x max(1, robust scale), the scale = 1.4826 x median |z|
#: (1 when the model fits): a 5-sigma value is named in a fitting model; when the whole model misses, only the
#: values that stand out from the miss itself are.
OUTLIER_Z = 5.0
#: Rows the best model never reaches are excluded only while they are a few: beyond this fraction (or when a
#: shot would keep no row) the model, not the rows, is wrong.
MAX_EXCLUDED_FRACTION = 0.2
#: Halving the RK4 step may move no compared prediction by more than this many sigmas.
STEP_TOLERANCE_SIGMA = 1.0
#: The forward model runs on the compiled extended point mass (reconstruct.flight.solvers.extended_point_mass_fast)
#: where it holds the batch; False runs the numpy derivative through reconstruct.flight.integrate (the reference).
COMPILED = True


# ------------------------------------------------------------------------------------------------
# the batched forward model
# ------------------------------------------------------------------------------------------------
def make_context(session: Session, obs: Observations) -> Context:
    vals = obs.values
    comp = obs.compared
    has_time = bool(np.isfinite(vals[:, 0]).any())
    has_x = bool(np.isfinite(vals[:, 1]).any())
    qe = np.array([s.quadrant_elevation for s in session.shots])
    units = {fx.angle_unit_of(s.qe_text) for s in session.shots}
    atm = session.atmosphere
    _, a0 = atm.density_and_sound_speed(np.array([atm.altitude_m]))
    mv = np.array([s.muzzle_velocity for s in session.shots])
    mach_ref = float(np.mean(mv) / a0[0])
    tw = session.projectile.twist or 0.0
    max_t = float(np.nanmax(vals[:, 0])) if has_time else float(np.nanmax(np.nan_to_num(vals[:, 1], nan=0.0))
                                                                     / max(np.mean(mv), 1.0) * 1.3)
    return Context(
        has_motor=session.motor is not None, has_time=has_time, has_x=has_x,
        has_v=bool(comp[:, 4].any()), has_lateral=bool(comp[:, 3].any()), has_twist=bool(tw),
        twist_sign=float(np.sign(tw)) if tw else 0.0,
        n_elevations=int(np.unique(np.round(qe, 6)).size), qe_spread=float(np.ptp(qe)),
        qe_units=units, latitude_known=session.launch.latitude is not None, mach_ref=mach_ref,
        max_t=max(max_t, 1e-3), max_x=float(np.nanmax(np.nan_to_num(vals[:, 1], nan=0.0))),
        elev_center=float(np.mean(qe)),
        mass_matters=session.projectile.bc is None and not session.projectile.bc_bands)


class Evaluator:
    """Predicts every observation for a list of configs ({effect name: parameter vector}) in one batch."""

    def __init__(self, session: Session, obs: Observations | None = None, dt: float | None = None,
                 keep: np.ndarray | None = None):
        self.session = session
        self.obs = obs if obs is not None else session.observations
        # ``keep``: the rows that define the flight (context, how far to integrate); excluded rows are still
        # predicted (NaN where the path does not reach them), so every array stays aligned with the session's rows
        o = self.obs if keep is None else self.obs.subset(keep)
        self.ctx = make_context(session, o)
        self.S = len(session.shots)
        self.n_runs = 0
        kind = o.anchor
        av = o.anchor_value()
        self._need_t = np.zeros(self.S)
        self._need_x = np.zeros(self.S)
        self._need_yd = np.full(self.S, np.inf)
        self._need_asc = np.zeros(self.S, bool)
        for j in range(self.S):
            m = o.shot == j
            kt = m & (kind == 0)
            kx = m & (kind == 1)
            kd = m & (kind == 2)
            if kt.any():
                self._need_t[j] = av[kt].max()
            if kx.any():
                self._need_x[j] = av[kx].max()
            if kd.any():
                self._need_yd[j] = av[kd].min()
            if (m & (kind == 3)).any():
                self._need_asc[j] = True
        yvals = o.values[:, 2]
        low = np.nanmin(yvals) if np.isfinite(yvals).any() else 0.0
        self._floor = min(low, -session.launch.muzzle_height, 0.0) - 50.0
        if dt is None:
            dt = session.dt
        if dt is None:
            if session.motor is not None:
                dt = 0.2
            else:
                est = max(self.ctx.max_t, 0.05)
                dt = float(np.clip(est / 100.0, 0.002, 0.02))
        self.dt = dt
        self.dt_boost = 0.01
        mvs = [sh.muzzle_velocity for sh in session.shots]
        self._per_shot_mv = len(set(mvs)) > 1 or len(mvs) == 1

    def shot_error_columns(self, rows, qs) -> np.ndarray:
        """(n, 3 S) sensitivities of the compared values to each shot's own muzzle velocity, elevation and
        azimuth error, times their sigmas (the shot-level part of the measurement covariance)."""
        if not hasattr(self, "_sens"):
            h = {"muzzle_velocity_offset": 0.1, "launch_angle_bias": 2e-5, "azimuth_bias": 2e-5}
            if self.session.motor is not None:
                h["thrust_factor"] = 1e-3
            P = self.predict([{}] + [{k: np.array([v])} for k, v in h.items()])
            self._sens = [(P[i + 1] - P[0]) / v for i, v in enumerate(h.values())]
        sg = self.session.sigma
        s_mv = sg.shot_velocity
        if s_mv is None:
            s_mv = 0.5 if self._per_shot_mv else 3.0
        sigmas = (s_mv, sg.shot_angle, sg.shot_angle, sg.shot_thrust)
        cols = []
        shot_of = self.obs.shot[rows]
        for j in range(self.S):
            m = shot_of == j
            for k, D in enumerate(self._sens):
                if k >= len(sigmas):
                    break
                if sigmas[k] <= 0:
                    continue
                c = np.where(m, D[rows, qs], 0.0) * sigmas[k]
                cols.append(np.nan_to_num(c))
        return np.stack(cols, 1) if cols else np.zeros((rows.size, 0))

    # -- one batch ------------------------------------------------------------------------------
    def setup(self, configs: list[dict]) -> Setup:
        st = Setup.for_session(self.session, len(configs), self.ctx.mach_ref)
        for c, cfg in enumerate(configs):
            sel = np.arange(c * self.S, (c + 1) * self.S)
            for name, v in cfg.items():
                CATALOGUE[name].apply(st, sel, np.atleast_1d(np.asarray(v, float)), self.ctx)
        return st

    def predict(self, configs: list[dict], obs: Observations | None = None) -> np.ndarray:
        """(C, R, 5) predicted t, x, y, z, v for every observation row (in the units the rows are read in)."""
        with np.errstate(all="ignore"):   # a candidate far from the data may diverge: it is then penalised
            return self._predict(configs, obs)

    def _predict(self, configs: list[dict], obs: Observations | None = None) -> np.ndarray:
        obs = obs if obs is not None else self.obs
        s = self.session
        st = self.setup(configs)
        model = ExtendedPointMass(s.projectile, s.atmosphere, s.wind, s.gravity, st, s.motor)
        sh = st.shot
        need_t = self._need_t[sh] - st.t_shift + 2 * self.dt
        need_x = self._need_x[sh] * st.x_scale + 0.5
        need_yd = self._need_yd[sh]
        has_yd = np.isfinite(need_yd)
        need_asc = self._need_asc[sh]
        floor = self._floor
        y0 = st.initial_state(body_axis=s.motor is not None)
        arrays = model.compiled() if COMPILED else "COMPILED is off"
        if not isinstance(arrays, str):   # the compiled engine: the same integration and reading of the rows
            from reconstruct.flight.solvers import extended_point_mass_fast as xf
            tb = None if s.motor is None else s.motor.burn_time
            res = xf.observe(arrays, y0, dt=self.dt, t_end=600.0,
                             boost=None if tb is None else (tb, tb / math.ceil(tb / self.dt_boost)),
                             need_t=need_t, need_x=need_x, need_yd=need_yd, need_asc=need_asc, floor=floor,
                             shot=sh, config=st.config, n_configs=len(configs), obs_shot=obs.shot, kind=obs.anchor,
                             value=obs.anchor_value(), t_shift=st.t_shift, x_scale=st.x_scale, v_scale=st.v_scale)
            self.n_runs += 1
            self.last_stop = (res.stop_t, res.stop_y, res.stop_event)
            return res.pred
        # the numpy path: for what the kernels do not hold (arrays is the reason: no numba, an unknown wind or
        # atmosphere class) and as the reference the compiled path is tested against (tests/test_extended_compiled.py)

        def g_done(t, y, idx):
            g = np.minimum(t - need_t[idx], y[:, 0] - need_x[idx])
            yd = np.where(y[:, 4] < 0, need_yd[idx] - 0.5 - y[:, 1], -1.0)
            g = np.where(has_yd[idx], np.minimum(g, yd), g)
            g = np.where(need_asc[idx], np.minimum(g, np.where(y[:, 4] < 0, 1.0, -1.0)), g)
            return g

        def g_blowup(t, y, idx):   # a diverging candidate (NaN or absurd speed) stops at once
            sp = np.abs(y[:, 3]) + np.abs(y[:, 4]) + np.abs(y[:, 5])
            return np.where(np.isfinite(sp) & (sp < 3e4), -1.0, 1.0)

        events = [Event("done", g_done, terminal=True, direction=1),
                  Event("blowup", g_blowup, terminal=True, direction=1),
                  Event("floor", lambda t, y, idx: y[:, 1] - floor, terminal=True, direction=-1)]
        if s.motor is None:
            sol = integrate(model, 0.0, y0, 600.0, method="rk4", dt=self.dt, events=events, record=True)
        else:  # boost with a fine step that ends exactly at burn-out, then the coast with a coarser one
            tb = s.motor.burn_time
            b = integrate(model, 0.0, y0, tb, method="rk4", dt=tb / math.ceil(tb / self.dt_boost), record=True)
            sol = integrate(model, tb, b.y, 600.0, method="rk4", dt=self.dt, events=events, record=True)
            sol.ts = np.concatenate([b.ts, sol.ts[1:]])
            sol.ys = np.concatenate([b.ys, sol.ys[1:]])
        self.n_runs += 1
        # where each trajectory of this batch stopped (t, state, event index: 0 done, 1 blowup, 2 floor, -1 time)
        self.last_stop = (sol.t.copy(), sol.y[:, :6].copy(), sol.terminal_event.copy())
        return self._interpolate(sol, model, st, obs, len(configs))

    def _interpolate(self, sol, model, st, obs, C) -> np.ndarray:
        ts, ys = sol.ts, sol.ys          # (K, N), (K, N, 6)
        K = ts.shape[0]
        R = len(obs)
        traj = (np.arange(C)[:, None] * self.S + obs.shot[None, :]).ravel()      # (C*R,)
        kind = np.tile(obs.anchor, C)
        av = np.tile(obs.anchor_value(), C)
        target = av.copy()
        target = np.where(kind == 0, av - st.t_shift[traj], target)
        target = np.where(kind == 1, av * st.x_scale[traj], target)
        s_idx = np.zeros(traj.size, int)
        valid = np.zeros(traj.size, bool)
        tgrid = ts.max(axis=1)
        m = kind == 0
        if m.any():
            si = np.clip(np.searchsorted(tgrid, target[m], side="right") - 1, 0, K - 2)
            tr = traj[m]
            t0, t1 = ts[si, tr], ts[si + 1, tr]
            ok = (t1 > t0) & (target[m] >= t0) & (target[m] <= t1 + 1e-12)
            # a target beyond the last step of a stopped trajectory
            s_idx[m], valid[m] = si, ok
        for kcode, comp in ((1, 0), (2, 1), (3, 1)):
            m = kind == kcode
            if not m.any():
                continue
            tr = traj[m]
            seq = ys[:, tr, comp]                       # (K, M)
            moving = ts[1:, tr] > ts[:-1, tr]
            tg = target[m][None, :]
            if kcode == 1:
                cross = (seq[:-1] < tg) & (seq[1:] >= tg) & moving
            elif kcode == 2:
                cross = (seq[:-1] >= tg) & (seq[1:] < tg) & (ys[1:, tr, 4] < 0) & moving
            else:
                cross = (seq[:-1] < tg) & (seq[1:] >= tg) & (ys[1:, tr, 4] > 0) & moving
            s_idx[m] = np.argmax(cross, axis=0)
            valid[m] = cross.any(axis=0)
        out = np.full((C * R, 5), np.nan)
        v = np.nonzero(valid)[0]
        if v.size:
            tr, si = traj[v], s_idx[v]
            t0, t1 = ts[si, tr], ts[si + 1, tr]
            y0, y1 = ys[si, tr], ys[si + 1, tr]
            f = model(np.concatenate([t0, t1]), np.concatenate([y0, y1]), np.concatenate([tr, tr]))
            f0, f1 = f[: v.size], f[v.size:]
            h = t1 - t0
            kd = kind[v]
            tg = target[v]
            theta = np.where(kd == 0, (tg - t0) / np.where(h > 0, h, 1.0), 0.5)
            sp = kd != 0
            if sp.any():
                comp = np.where(kd[sp] == 1, 0, 1)
                lo, hi = np.zeros(sp.sum()), np.ones(sp.sum())
                a0 = y0[sp, comp] - tg[sp]
                for _ in range(40):
                    mid = 0.5 * (lo + hi)
                    val = _herm1(y0[sp], f0[sp], y1[sp], f1[sp], h[sp], mid, comp) - tg[sp]
                    same = np.sign(val) == np.sign(a0)
                    lo = np.where(same, mid, lo)
                    hi = np.where(same, hi, mid)
                theta[sp] = 0.5 * (lo + hi)
            theta = np.clip(theta, 0.0, 1.0)
            state = _hermite(y0, f0, y1, f1, h, theta)
            out[v, 0] = t0 + theta * h + st.t_shift[tr]
            out[v, 1] = state[:, 0] / st.x_scale[tr]
            out[v, 2] = state[:, 1]
            out[v, 3] = state[:, 2]
            out[v, 4] = np.linalg.norm(state[:, 3:6], axis=1) / st.v_scale[tr]
        return out.reshape(C, R, 5)


def _hermite(y0, f0, y1, f1, h, th):
    th = th[:, None]
    h = h[:, None]
    return ((2 * th**3 - 3 * th**2 + 1) * y0 + (th**3 - 2 * th**2 + th) * h * f0
            + (-2 * th**3 + 3 * th**2) * y1 + (th**3 - th**2) * h * f1)


def _herm1(y0, f0, y1, f1, h, th, comp):
    r = np.arange(th.size)
    a, b, c, d = y0[r, comp], f0[r, comp], y1[r, comp], f1[r, comp]
    return ((2 * th**3 - 3 * th**2 + 1) * a + (th**3 - 2 * th**2 + th) * h * b
            + (-2 * th**3 + 3 * th**2) * c + (th**3 - th**2) * h * d)


# ------------------------------------------------------------------------------------------------
# residual vectors and fits
# ------------------------------------------------------------------------------------------------
class Problem:
    """Whitened residual vectors of an evaluator's observations, optionally restricted to some rows.

    Rows of one shot share that shot's own muzzle-velocity error and launch-angle jitter (both planes): their
    effect on every observation (the sensitivities at the nominal model) enters the covariance,
    C = diag(1) + sum_shots sum_k sigma_k^2 a_k a_k^T in sigma-normalised units, and residuals are whitened by
    its Cholesky factor (generalised least squares). chi2 = r^T C^-1 r.
    """

    def __init__(self, ev: Evaluator, row_mask: np.ndarray | None = None, *, shot_errors: bool = True):
        self.ev = ev
        o = ev.obs
        r, q = o.residual_index()
        keep = np.ones(r.size, bool) if row_mask is None else row_mask[r]
        self.rows, self.qs = r[keep], q[keep]
        self.obs_vals = o.values[self.rows, self.qs]
        self.sig = o.sigmas[self.rows, self.qs]
        self.n = self.rows.size
        self.L = None
        self.A = None        # shot-error columns in sigma units: C = I + A A^T
        if shot_errors:
            cols = ev.shot_error_columns(self.rows, self.qs) / self.sig[:, None]
            if cols.shape[1]:
                C = np.eye(self.n) + cols @ cols.T
                self.L = np.linalg.cholesky(C)
                self.A = cols

    def raw(self, pred_c: np.ndarray) -> np.ndarray:
        return self.obs_vals - pred_c[self.rows, self.qs]

    def plain(self, pred_c: np.ndarray) -> np.ndarray:
        r = self.raw(pred_c) / self.sig
        return np.where(np.isfinite(r), r, PENALTY)

    def whiten(self, r: np.ndarray) -> np.ndarray:
        if self.L is None:
            return r
        from scipy.linalg import solve_triangular  # deferred: heavy (scipy)
        return solve_triangular(self.L, r.T if r.ndim == 2 else r, lower=True).T

    def norm(self, pred_c: np.ndarray) -> np.ndarray:
        return self.whiten(self.plain(pred_c))

    def standardized(self, pred_c: np.ndarray) -> np.ndarray:
        """Per value: the residual less what the shot-level errors explain, over its own standard deviation.

        z_i = (C^-1 r)_i / sqrt((C^-1)_ii), the standardized error of predicting r_i from all other values of
        the session (order-independent, unlike the whitened vector); without shot errors z = r. Woodbury:
        C^-1 = I - A (I + A^T A)^-1 A^T. NaN where the path never reaches the value."""
        r = self.raw(pred_c) / self.sig
        bad = ~np.isfinite(r)
        r = np.where(bad, 0.0, r)
        if self.A is None:
            return np.where(bad, np.nan, r)
        A = self.A
        M = np.eye(A.shape[1]) + A.T @ A
        e = r - A @ np.linalg.solve(M, A.T @ r)
        d = 1.0 - np.einsum("ij,ij->i", A, np.linalg.solve(M, A.T).T)
        return np.where(bad, np.nan, e / np.sqrt(np.clip(d, 1e-12, None)))

    def residuals(self, configs) -> np.ndarray:
        P = self.ev.predict(configs)
        return self.whiten(np.stack([self.plain(P[c]) for c in range(len(configs))]))


@dataclass
class Spec:
    """A model: effect names, continuous parameter layout, fixed discrete options."""

    names: tuple
    discrete: dict       # name -> option index

    def layout(self, ctx) -> list:
        out, off = [], 0
        for n in self.names:
            if n in self.discrete:
                continue
            k = len(CATALOGUE[n].param_list(ctx))
            out.append((n, off, k))
            off += k
        return out

    def n_cont(self, ctx) -> int:
        return sum(k for _, _, k in self.layout(ctx))

    def n_params(self, ctx) -> int:
        return self.n_cont(ctx) + len(self.discrete)

    def config(self, p, ctx) -> dict:
        cfg = {n: np.array([float(i)]) for n, i in self.discrete.items()}
        for n, off, k in self.layout(ctx):
            cfg[n] = np.asarray(p[off:off + k], float)
        return cfg

    def bounds(self, ctx):
        lo, hi, st = [], [], []
        for n, _, _ in self.layout(ctx):
            for par in CATALOGUE[n].param_list(ctx):
                lo.append(par.lo); hi.append(par.hi); st.append(par.step)
        return np.array(lo), np.array(hi), np.array(st)


@dataclass
class Fit:
    spec: Spec
    p: np.ndarray
    se: np.ndarray
    chi2: float
    n: int
    refined: bool
    resid: np.ndarray | None = None
    # the whitened residuals (of a linearised fit: at its linear solution) and the Jacobian there, for the
    # bootstrap of the selection (stability.py): a resample is a weighted linear refit around this fit
    lin_r: np.ndarray | None = None
    jac: np.ndarray | None = None

    @property
    def k(self) -> int:
        return len(self.p) + len(self.spec.discrete)

    @property
    def bic(self) -> float:
        return self.chi2 + self.k * math.log(max(self.n, 2))


def fd_configs(spec: Spec, p, ctx):
    lo, hi, step = spec.bounds(ctx)
    cfgs = [spec.config(p, ctx)]
    hs = []
    for j in range(len(p)):
        q = np.array(p, float)
        h = step[j] if q[j] + step[j] <= hi[j] else -step[j]
        q[j] += h
        hs.append(h)
        cfgs.append(spec.config(q, ctx))
    return cfgs, np.array(hs)


def fit_spec(prob: Problem, spec: Spec, p0, *, max_nfev: int = 20) -> Fit:
    ctx = prob.ev.ctx
    lo, hi, step = spec.bounds(ctx)
    p0 = np.clip(np.asarray(p0, float), lo, hi) if len(p0) else np.zeros(0)
    if len(p0) == 0:
        r = prob.residuals([spec.config(p0, ctx)])[0]
        return Fit(spec, p0, np.zeros(0), float(r @ r), prob.n, True, r, r)
    cache = {}

    def both(p):
        key = p.tobytes()
        if key not in cache:
            cfgs, hs = fd_configs(spec, p, ctx)
            R = prob.residuals(cfgs)
            J = (R[1:] - R[0]).T / hs
            cache.clear()
            cache[key] = (R[0], J)
        return cache[key]

    try:
        res = least_squares(lambda p: both(p)[0], p0, jac=lambda p: both(p)[1], bounds=(lo, hi),
                            x_scale=step * 10, method="trf", max_nfev=max_nfev, xtol=1e-10, ftol=1e-10, gtol=1e-10)
        p = res.x
    except ValueError:
        p = p0
    r, J = both(np.asarray(p, float))
    chi2 = float(r @ r)
    dof = max(prob.n - len(p) - len(spec.discrete), 1)
    try:
        cov = np.linalg.pinv(J.T @ J)
        se = np.sqrt(np.clip(np.diag(cov), 0, None)) * max(1.0, math.sqrt(chi2 / dof))
    except np.linalg.LinAlgError:
        se = np.full(len(p), np.nan)
    return Fit(spec, np.asarray(p, float), se, chi2, prob.n, True, r, r, J)


def screen(prob: Problem, base: Fit, candidates: list[str]) -> dict:
    """Linearised fits of base + each candidate from one batch. Returns name -> (Fit, start vector)."""
    ctx = prob.ev.ctx
    cfgs, hs = fd_configs(base.spec, base.p, ctx)
    n_base = len(cfgs)
    plan = []      # (name, kind, start/option, slice of configs, hs)
    for name in candidates:
        e = CATALOGUE[name]
        if e.discrete:
            for i, _ in enumerate(e.options(ctx)):
                spec = Spec(base.spec.names + (name,), {**base.spec.discrete, name: i})
                plan.append((name, "option", i, len(cfgs), None, spec))
                cfgs.append(spec.config(base.p, ctx))
            continue
        starts = e.starts(ctx)
        spec = Spec(base.spec.names + (name,), dict(base.spec.discrete))
        for s0 in starts:
            p = np.concatenate([base.p, s0])
            c2, h2 = fd_configs(spec, p, ctx)
            k_e = len(s0)
            # base columns reuse the base Jacobian; only the candidate's own columns are new
            sub = [c2[0]] + c2[1 + len(base.p):]
            plan.append((name, "cont", p, len(cfgs), h2[len(base.p):], spec))
            cfgs.extend(sub)
    R = prob.residuals(cfgs)
    r_b = R[0]
    J_b = (R[1:n_base] - r_b).T / hs if len(hs) else np.zeros((prob.n, 0))
    out = {}
    for name, kind, val, at, h_e, spec in plan:
        if kind == "option":
            r = R[at]
            chi2 = float(r @ r)
            fit = Fit(spec, base.p.copy(), base.se.copy(), chi2, prob.n, True, r, r, J_b)
            if name not in out or chi2 < out[name][0].chi2:
                out[name] = (fit, base.p.copy())
            continue
        r0 = R[at]
        k_e = len(h_e)
        J_e = (R[at + 1:at + 1 + k_e] - r0).T / h_e
        J = np.hstack([J_b, J_e])
        lo, hi, _ = spec.bounds(ctx)
        p = val
        if not np.all(np.isfinite(r0)) or np.max(np.abs(r0)) >= PENALTY:
            continue
        try:
            sol = lsq_linear(J, -r0, bounds=(lo - p, hi - p + 1e-300), method="bvls" if J.shape[1] <= 12 else "trf")
            d = sol.x
        except Exception:
            d = np.linalg.lstsq(J, -r0, rcond=None)[0]
        rl = r0 + J @ d
        chi2 = float(rl @ rl)
        fit = Fit(spec, np.clip(p + d, lo, hi), np.full(len(p), np.nan), chi2, prob.n, False, None, rl, J)
        if name not in out or chi2 < out[name][0].chi2:
            out[name] = (fit, p + d)
    return out


# ------------------------------------------------------------------------------------------------
# pattern of the residuals
# ------------------------------------------------------------------------------------------------
def _distance(obs: Observations, pred: np.ndarray) -> np.ndarray:
    x = obs.values[:, 1]
    return np.where(np.isfinite(x), x, pred[:, 1])


def _time(obs: Observations, pred: np.ndarray) -> np.ndarray:
    t = obs.values[:, 0]
    return np.where(np.isfinite(t), t, pred[:, 0])


def pattern(session: Session, obs: Observations, pred: np.ndarray) -> dict:
    """Bias, trends against range and time, growth law, Mach trend, vertical against lateral, per quantity."""
    r, q = obs.residual_index()
    raw = obs.values[r, q] - pred[r, q]
    sig = obs.sigmas[r, q]
    dist = _distance(obs, pred)[r]
    tim = _time(obs, pred)[r]
    out = {}
    atm = session.atmosphere
    for j, name in enumerate(QUANTITIES):
        m = (q == j) & np.isfinite(raw)
        if not m.any():
            continue
        e, s, d, t = raw[m], sig[m], dist[m], tim[m]
        w = 1 / s**2
        info = {"n": int(m.sum()), "rms": float(np.sqrt(np.mean(e**2))), "bias": float(np.sum(w * e) / np.sum(w)),
                "bias_sigma": float(1 / math.sqrt(np.sum(w))), "chi2": float(np.sum((e / s) ** 2)),
                "unit": {"t": "s", "v": "m/s"}.get(name, "m")}
        for label, xv in (("range", d), ("time", t)):
            ok = np.isfinite(xv)
            if ok.sum() >= 3 and np.ptp(xv[ok]) > 0:
                A = np.stack([np.ones(ok.sum()), xv[ok]], 1) * np.sqrt(w[ok])[:, None]
                coef, *_ = np.linalg.lstsq(A, e[ok] * np.sqrt(w[ok]), rcond=None)
                info[f"slope_per_{label}"] = float(coef[1])
        ok = np.isfinite(d) & (d > 0)
        if ok.sum() >= 3 and np.unique(np.round(d[ok])).size >= 3:
            best = None
            for pw in np.arange(0.5, 3.51, 0.25):
                b = d[ok] ** pw
                a = np.sum(w[ok] * b * e[ok]) / np.sum(w[ok] * b * b)
                ssr = np.sum(w[ok] * (e[ok] - a * b) ** 2)
                if best is None or ssr < best[0]:
                    best = (ssr, pw)
            info["growth_exponent_vs_range"] = float(best[1])
        if name == "v":
            rows = r[m]
            alt = atm.altitude_m + pred[rows, 2]
            _, a = atm.density_and_sound_speed(np.nan_to_num(alt))
            mach = pred[rows, 4] / a
            okm = np.isfinite(mach)
            if okm.sum() >= 3 and np.ptp(mach[okm]) > 0.02:
                A = np.stack([np.ones(okm.sum()), mach[okm]], 1) * np.sqrt(w[okm])[:, None]
                coef, *_ = np.linalg.lstsq(A, e[okm] * np.sqrt(w[okm]), rcond=None)
                info["slope_per_mach"] = float(coef[1])
                info["mach_range"] = [float(mach[okm].min()), float(mach[okm].max())]
        out[COLUMN_OF[name]] = info
    if "y_m" in out and "z_m" in out:
        out["vertical_vs_lateral"] = {"rms_vertical_m": out["y_m"]["rms"], "rms_lateral_m": out["z_m"]["rms"]}
    return out


def pattern_sentences(pat: dict) -> list[str]:
    lines = []
    for col, info in pat.items():
        if col == "vertical_vs_lateral":
            v, l = info["rms_vertical_m"], info["rms_lateral_m"]
            lines.append(f"vertical RMS {v:.3g} m against lateral RMS {l:.3g} m: the discrepancy is mostly "
                         f"{'vertical' if v > 1.5 * l else 'lateral' if l > 1.5 * v else 'in both planes'}")
            continue
        chi = info["chi2"] / max(info["n"], 1)
        s = (f"{col}: {info['n']} values, RMS {info['rms']:.3g} {info['unit']} ({chi:.1f}× the stated variance), "
             f"bias {info['bias']:+.3g} ± {info['bias_sigma']:.2g} {info['unit']}")
        if "slope_per_range" in info:
            s += f", trend {info['slope_per_range'] * 100:+.3g} {info['unit']} per 100 m"
        if "slope_per_time" in info:
            s += f", {info['slope_per_time']:+.3g} {info['unit']} per s"
        if "growth_exponent_vs_range" in info:
            s += f", grows about as range^{info['growth_exponent_vs_range']:.2f}"
        if "slope_per_mach" in info:
            s += f", {info['slope_per_mach']:+.3g} m/s per Mach over Mach {info['mach_range'][0]:.2f}-{info['mach_range'][1]:.2f}"
        lines.append(s)
    return lines


# ------------------------------------------------------------------------------------------------
# the diagnosis
# ------------------------------------------------------------------------------------------------
def search_round(prob: Problem, current: Fit, remaining: list[str], cand_names: list[str], threshold: float,
                 refine_top: int, say=lambda m: None) -> dict:
    """One round of the search from ``current``: every remaining candidate's fit (name -> Fit), the most promising
    continuous ones refined, the rest linearised."""
    scr = screen(prob, current, remaining)
    order = sorted(scr, key=lambda n: (scr[n][0].bic, cand_names.index(n)))
    fits = {}
    cont = [n for n in order if not CATALOGUE[n].discrete]
    # refine the most promising continuous candidates, unless even their linearised fit is far from
    # significant (the linearisation is good for the small effects left after the first round)
    # an exact twin of a chosen candidate (the same linearised fit: air_density beside drag_scale in one air) is
    # refined too, but does not take one of the refine_top places: a different effect would never be refined
    to_refine, seen = [], []
    for n in cont:
        f = scr[n][0]
        if len(seen) == refine_top or current.bic - f.bic <= 0.3 * threshold:
            break
        to_refine.append(n)
        if not any(k == f.k and abs(c - f.chi2) <= 1e-9 * max(1.0, abs(c)) for c, k in seen):
            seen.append((f.chi2, f.k))
    for n in order:
        if CATALOGUE[n].discrete:
            fits[n] = scr[n][0]
    for n in to_refine:
        f_lin, p_start = scr[n]
        say(f"  fitting {n}")
        base_p = np.concatenate([current.p, np.zeros(len(f_lin.p) - len(current.p))])
        f1 = fit_spec(prob, f_lin.spec, f_lin.p)
        if n in ("coriolis",) or f1.chi2 > current.chi2:
            f2 = fit_spec(prob, f_lin.spec, base_p) if f1.chi2 > current.chi2 else f1
            f1 = f1 if f1.chi2 <= f2.chi2 else f2
        fits[n] = f1
    for n in order:
        if n not in fits:
            fits[n] = scr[n][0]
    return fits


def _applicable(ev: Evaluator, effects: list[str] | None) -> tuple[list[str], dict]:
    names = list(effects) if effects else list(CATALOGUE)
    ok, skipped = [], {}
    for n in names:
        if n not in CATALOGUE:
            raise KeyError(f"unknown effect {n!r}; known: {', '.join(CATALOGUE)}")
        a, why = CATALOGUE[n].ok(ev.ctx)
        (ok.append(n) if a else skipped.__setitem__(n, why))
    return ok, skipped


def spin_drift_at(ev: Evaluator, fit: Fit) -> float | None:
    """Lateral drift (m) of the fitted spin-drift term for the first shot at the longest time of flight."""
    s = ev.session
    try:
        probe = parse_observation_rows([{"shot": s.shots[0].id, "t_s": ev.ctx.max_t, "z_m": 0.0}], s.shot_ids,
                                       s.sigma, source="probe")
        cfg = fit.spec.config(fit.p, ev.ctx)
        P = ev.predict([cfg, {k: v for k, v in cfg.items() if k != "spin_drift"}], obs=probe)
        return float(P[0, 0, 3] - P[1, 0, 3])
    except Exception:
        return None


def _params_json(fit: Fit, name: str, ctx, ev: Evaluator | None = None) -> tuple[dict, dict, dict, str]:
    e = CATALOGUE[name]
    if name == "spin_drift" and ev is not None and fit.refined:
        ctx.spin_drift_m = spin_drift_at(ev, fit)
    elif name == "spin_drift":
        ctx.spin_drift_m = None
    if e.discrete:
        i = fit.spec.discrete[name]
        opt = e.options(ctx)[i]
        return ({"option": opt.label, "factor": opt.factor, "target": opt.target}, {}, {"factor": ""},
                e.sentence(np.array([i]), None, ctx))
    for n, off, k in fit.spec.layout(ctx):
        if n == name:
            v = fit.p[off:off + k]
            se = fit.se[off:off + k] if fit.se is not None and len(fit.se) == len(fit.p) else np.full(k, np.nan)
            pl = e.param_list(ctx)
            se_ok = None if not np.all(np.isfinite(se)) else se
            return ({p.name: float(x) for p, x in zip(pl, v, strict=True)},
                    {p.name: (float(s) if np.isfinite(s) else None) for p, s in zip(pl, se, strict=True)},
                    {p.name: p.unit for p in pl}, e.sentence(v, se_ok, ctx))
    raise KeyError(name)


def _rms(x):
    x = np.asarray(x, float)
    return float(np.sqrt(np.mean(x**2))) if x.size else None


def _gain_block(prob: Problem, raw_nom, raw_ext) -> dict:
    """RMS of the residuals in sigma units (per row) and per quantity in its own unit, nominal against extended."""
    zn = np.nan_to_num(raw_nom / prob.sig, nan=PENALTY)
    ze = np.nan_to_num(raw_ext / prob.sig, nan=PENALTY)
    out = {"rms_normalized_nominal": _rms(zn), "rms_normalized_extended": _rms(ze)}
    if out["rms_normalized_nominal"]:
        out["reduction_percent"] = 100.0 * (1 - out["rms_normalized_extended"] / out["rms_normalized_nominal"])
    per = {}
    for j, q in enumerate(QUANTITIES):
        m = prob.qs == j
        if m.any():
            a, b = _rms(np.nan_to_num(raw_nom[m])), _rms(np.nan_to_num(raw_ext[m]))
            per[COLUMN_OF[q]] = {"rms_nominal": a, "rms_extended": b,
                                 "reduction_percent": 100 * (1 - b / a) if a else None}
    out["per_quantity"] = per
    return out


# ------------------------------------------------------------------------------------------------
# the result: dataclasses, turned into the documented JSON (docs/diagnose.md, "Outputs") by to_json()
# ------------------------------------------------------------------------------------------------
def _record(obj) -> dict:
    return asdict(obj)


@dataclass(kw_only=True)
class SessionSummary:
    title: str
    source: str | None
    shots: int
    observations: int        # rows kept
    values: int              # compared values
    model: str
    integration_step_s: float


@dataclass(kw_only=True)
class NominalSummary:
    rms: dict                # per quantity column, in its unit
    rms_normalized: float | None
    chi2: float
    n: int
    bic: float
    chi2_per_dof: float
    per_shot: dict
    pattern: dict
    pattern_text: list


@dataclass(kw_only=True)
class ExtendedSummary:
    chi2: float
    bic: float
    chi2_per_dof: float


@dataclass(kw_only=True)
class Candidate:
    """One effect tried in one round (on top of ``with_effects``)."""

    effect: str
    round: int
    with_effects: list
    parameters: dict         # SI
    standard_errors: dict
    units: dict
    chi2: float
    k: int
    bic: float
    delta_bic: float         # = the evidence: the BIC decrease against the round's base model
    refined: bool
    sentence: str

    def to_json(self) -> dict:
        return {"effect": self.effect, "round": self.round, "with": list(self.with_effects),
                "parameters": self.parameters, "standard_errors": self.standard_errors, "units": self.units,
                "chi2": self.chi2, "k": self.k, "bic": self.bic, "delta_bic": self.delta_bic,
                "evidence": self.delta_bic, "refined": self.refined, "sentence": self.sentence}


@dataclass(kw_only=True)
class SelectedEffect:
    effect: str
    parameters: dict
    standard_errors: dict
    units: dict
    sentence: str
    drift_m: float | None = None     # spin drift only: the drift of the fitted law at at_t_s
    at_t_s: float | None = None

    def to_json(self) -> dict:
        out = {"effect": self.effect, "parameters": self.parameters, "standard_errors": self.standard_errors,
               "units": self.units, "sentence": self.sentence}
        if self.effect == "spin_drift":
            out.update(drift_m=self.drift_m, at_t_s=self.at_t_s)
        return out


@dataclass(kw_only=True)
class Indistinguishable:
    effects: list
    round: int
    delta_bic: dict          # name -> BIC above the winner's
    separate_by: str


@dataclass(kw_only=True)
class Confounded:
    """Two selected effects the session fixes only together: what they do jointly is measured, the share of each
    is not (the partial canonical correlation of their parameters in the best model, the others held out)."""

    effects: list
    correlation: float
    se_inflation: float      # 1 / sqrt(1 - correlation^2): each one's standard error against its own alone
    separate_by: str


@dataclass(kw_only=True)
class StepCheck:
    """The numerics check: the nominal run against one at half the RK4 step."""

    integration_step_s: float
    stated_in_session: bool
    half_step_change_sigma: float
    tolerance_sigma: float
    refined_from_s: float | None = None


@dataclass(kw_only=True)
class FitQuality:
    chi2: float
    dof: int
    chi2_per_dof: float
    p_value: float
    explained: bool
    rule: str


@dataclass(kw_only=True)
class Outlier:
    file: str
    line: int
    shot: str
    quantity: str
    residual: float
    unit: str
    standardized: float
    limit: float


@dataclass(kw_only=True)
class Duplicate:
    file: str
    line: int
    shot: str
    same_as_line: int


@dataclass(kw_only=True)
class UnplacedRow:
    """A row whose point the best model's path never reaches."""

    file: str
    line: int
    shot: str
    at: str
    column: str
    value: float
    reason: str
    text: str


@dataclass(kw_only=True)
class Diagnosis:
    """The result of ``diagnose``: what the JSON holds (``to_json()``), and the run behind it (``evaluator``,
    ``final``, ``nominal_prediction``, ``extended_prediction``) that the report's plots and the recording use."""

    session: SessionSummary
    nominal: NominalSummary
    candidates: list         # Candidate, every effect tried in every round
    not_applicable: dict     # name -> why not
    selected: list           # names
    selected_detail: list    # SelectedEffect
    indistinguishable: list  # Indistinguishable
    threshold_delta_bic: float
    extended: ExtendedSummary
    candidates_tried: list
    placement: dict
    numerics: StepCheck
    fit_quality: FitQuality
    outliers: list           # Outlier, worst first
    duplicates: list         # Duplicate
    excluded_rows: list      # UnplacedRow
    unreached_rows: list     # UnplacedRow
    verdict: str = ""
    conclusion: str = ""
    warnings: list = field(default_factory=list)
    gain: dict = field(default_factory=dict)
    confounded: list = field(default_factory=list)           # Confounded, pairs of selected effects
    unexplained: dict = field(default_factory=dict)           # unexplained.assess: structure left, flagged rows
    selection_stability: dict = field(default_factory=dict)   # stability.bootstrap_selection
    provenance: dict | None = None   # set by the command that ran it
    # the run (not in the JSON)
    evaluator: Evaluator = field(repr=False)
    final: Fit = field(repr=False)
    nominal_prediction: np.ndarray = field(repr=False)     # (rows, 5) t, x, y, z, v
    extended_prediction: np.ndarray = field(repr=False)

    @property
    def predictions(self) -> tuple[np.ndarray, np.ndarray]:
        return self.nominal_prediction, self.extended_prediction

    def to_json(self) -> dict:
        out = {"session": _record(self.session), "nominal": _record(self.nominal),
               "candidates": [c.to_json() for c in self.candidates], "not_applicable": dict(self.not_applicable),
               "selected": list(self.selected), "selected_detail": [d.to_json() for d in self.selected_detail],
               "indistinguishable": [_record(g) for g in self.indistinguishable],
               "confounded": [_record(c) for c in self.confounded],
               "threshold_delta_bic": self.threshold_delta_bic, "extended": _record(self.extended),
               "candidates_tried": list(self.candidates_tried), "placement": self.placement,
               "numerics": _record(self.numerics), "fit_quality": _record(self.fit_quality),
               "outliers": [_record(o) for o in self.outliers], "duplicates": [_record(d) for d in self.duplicates],
               "excluded_rows": [_record(u) for u in self.excluded_rows],
               "unreached_rows": [_record(u) for u in self.unreached_rows],
               "verdict": self.verdict, "conclusion": self.conclusion, "warnings": list(self.warnings),
               "gain": self.gain, "unexplained": self.unexplained,
               "selection_stability": self.selection_stability}
        if self.provenance is not None:
            out["provenance"] = self.provenance
        return out


def check_candidate_effects(session: Session) -> None:
    """The session's ``candidate_effects`` are catalogue names (checked here, before any work, and not where the
    session is read: inputs/ does not import diagnosis/)."""
    for j, c in enumerate(session.candidate_effects or []):
        if c not in CATALOGUE:
            raise InputError(session.source, f"candidate_effects[{j}]", "one of " + ", ".join(CATALOGUE), c)


def diagnose(session: Session, *, effects: list[str] | None = None, threshold: float = DEFAULT_THRESHOLD,
             max_effects: int = 3, refine_top: int = 3, loso: bool = True, progress=None,
             seed: int | None = None, bootstrap: int = DEFAULT_B, _excluded: list | None = None, _keep: np.ndarray | None = None,
             _step: StepCheck | None = None) -> Diagnosis:
    """The full diagnosis of a session (see the module docstring); ``to_json()`` of the result is the JSON.

    ``_excluded`` / ``_keep`` / ``_step`` are internal: the rows a first pass excluded (beyond the best model's
    path), the mask of the rows kept, and its step check, when the search is redone without those rows."""
    say = progress or (lambda msg: None)
    if isinstance(threshold, float) and math.isnan(threshold):   # NaN would accept every candidate
        check_threshold(threshold)
    check_candidate_effects(session)
    if _step is None:
        ev, step = check_step(session, say)
    else:
        step = _step
        ev = Evaluator(session, dt=step.integration_step_s, keep=_keep)
    ctx = ev.ctx
    prob = Problem(ev, _keep)
    cand_names, skipped = _applicable(ev, effects or session.candidate_effects)
    say(f"nominal run: {len(session.shots)} shots, {prob.n} measured values")
    P0 = ev.predict([{}])[0]
    r_nom = prob.norm(P0)
    kept = np.ones(len(session.observations), bool) if _keep is None else _keep
    if np.isfinite(P0[kept, 0]).any():
        ctx.max_t = float(np.nanmax(np.where(np.isfinite(session.observations.values[kept, 0]),
                                             session.observations.values[kept, 0], P0[kept, 0])))
    nominal = Fit(Spec((), {}), np.zeros(0), np.zeros(0), float(r_nom @ r_nom), prob.n, True, r_nom, r_nom)
    obs = session.observations
    P0_kept = np.where(kept[:, None], P0, np.nan)      # the pattern of the rows the fit uses
    pat = pattern(session, obs, P0_kept)
    rr, qq = prob.rows, prob.qs
    raw_nom = obs.values[rr, qq] - P0[rr, qq]
    per_shot = {}
    for j, s in enumerate(session.shots):
        m = obs.shot[rr] == j
        per_shot[s.id] = {COLUMN_OF[QUANTITIES[k]]: _rms(raw_nom[m & (qq == k)])
                          for k in range(5) if (m & (qq == k)).any()}
        per_shot[s.id]["rms_normalized"] = _rms(r_nom[m])
    rms_q = {COLUMN_OF[QUANTITIES[k]]: _rms(raw_nom[qq == k]) for k in range(5) if (qq == k).any()}

    candidates_json = []
    selected: list[tuple[str, Fit]] = []
    indist = []
    current = nominal
    rounds = []
    record = {}          # names selected before a round -> (its base fit, every candidate's fit): for the bootstrap
    remaining = list(cand_names)
    for rnd in range(max_effects):
        if not remaining:
            break
        say(f"round {rnd + 1}: screening {len(remaining)} candidate effects")
        fits = search_round(prob, current, remaining, cand_names, threshold, refine_top, say)
        record[tuple(x for x, _ in selected)] = (current, fits)
        ranked = sorted(fits, key=lambda n: (round(fits[n].bic, 6), cand_names.index(n)))
        # a refined fit is needed to accept; re-rank refined ones
        refined = [n for n in ranked if fits[n].refined]
        stage = []
        for n in ranked:
            f = fits[n]
            par, se, units, sent = _params_json(f, n, ctx, ev)
            stage.append(Candidate(effect=n, round=rnd + 1, with_effects=[x for x, _ in selected], parameters=par,
                                   standard_errors=se, units=units, chi2=f.chi2, k=f.k, bic=f.bic,
                                   delta_bic=current.bic - f.bic, refined=f.refined, sentence=sent))
        candidates_json.extend(stage)
        rounds.append({"round": rnd + 1, "base": [x for x, _ in selected], "base_bic": current.bic,
                       "best": refined[0] if refined else None})
        if not refined:
            break
        win = refined[0]
        fw = fits[win]
        if current.bic - fw.bic < threshold:
            break
        for simpler in NESTS.get(win, ()):   # an extra parameter must earn its place against its nested form
            if simpler in fits and fits[simpler].refined and fits[simpler].bic - fw.bic < threshold:
                win, fw = simpler, fits[simpler]
                refined.remove(win)
                refined.insert(0, win)
                break
        # "the winner, not that one" is claimed on the evidence an effect needs to be claimed at all: a rival that
        # explains the data within the threshold of the winner (and is not the winner's superset) is reported
        ties = [n for n in refined[1:] if fits[n].bic - fw.bic < threshold
                and current.bic - fits[n].bic >= threshold and win not in NESTS.get(n, ())]
        if ties:
            grp = [win] + ties
            indist.append(Indistinguishable(effects=grp, round=rnd + 1,
                                            delta_bic={n: fits[n].bic - fw.bic for n in ties},
                                            separate_by=_separation(ev, grp, fits)))
        selected.append((win, fw))
        current = fw
        remaining = [n for n in remaining if n != win]
        say(f"  selected {win} (ΔBIC {rounds[-1]['base_bic'] - fw.bic:.1f})")

    sel_names = [n for n, _ in selected]
    final = current
    P_ext = ev.predict([final.spec.config(final.p, ctx)])[0] if selected else P0
    # rows the best model's path never reaches: named; while they are a few, excluded and the search redone
    unplaced = _unplaced_rows(obs, P_ext) & kept
    unplaced_info = []
    if unplaced.any():
        ev.predict([final.spec.config(final.p, ctx)])       # sets ev.last_stop for the best model
        unplaced_info = [_describe_unplaced(session, ev, i) for i in np.nonzero(unplaced)[0]]
        keep = ~unplaced
        every_shot = np.unique(obs.shot[keep]).size == len(session.shots)
        if _excluded is None and unplaced.sum() <= MAX_EXCLUDED_FRACTION * len(obs) and every_shot:
            for u in unplaced_info:
                say(f"excluded: {u.text}")
            return diagnose(session, effects=effects, threshold=threshold, max_effects=max_effects,
                            refine_top=refine_top, loso=loso, progress=progress, seed=seed,
                            bootstrap=bootstrap, _excluded=unplaced_info, _keep=keep, _step=step)
    dof = max(prob.n - final.k, 1)
    details = []
    for n, _ in selected:
        par, se, units, sent = _params_json(final, n, ctx, ev)
        spin = n == "spin_drift"
        details.append(SelectedEffect(effect=n, parameters=par, standard_errors=se, units=units, sentence=sent,
                                      drift_m=ctx.spin_drift_m if spin else None, at_t_s=ctx.max_t if spin else None))
    result = Diagnosis(
        session=SessionSummary(title=session.title, source=session.source, shots=len(session.shots),
                               observations=int(kept.sum()), values=prob.n,
                               model="point-mass rocket proxy" if session.motor else "point mass",
                               integration_step_s=ev.dt),
        nominal=NominalSummary(rms=rms_q, rms_normalized=_rms(r_nom), chi2=nominal.chi2, n=prob.n, bic=nominal.bic,
                               chi2_per_dof=nominal.chi2 / max(prob.n, 1), per_shot=per_shot, pattern=pat,
                               pattern_text=pattern_sentences(pat)),
        candidates=candidates_json, not_applicable=skipped, selected=sel_names, selected_detail=details,
        indistinguishable=indist, threshold_delta_bic=threshold,
        extended=ExtendedSummary(chi2=final.chi2, bic=final.bic, chi2_per_dof=final.chi2 / dof),
        candidates_tried=list(cand_names), placement=placement_summary(session, obs), numerics=step,
        fit_quality=judge_fit(final.chi2, prob.n, final.k), outliers=find_outliers(session, prob, P_ext),
        duplicates=duplicate_rows(session, obs), excluded_rows=list(_excluded or []), unreached_rows=unplaced_info,
        evaluator=ev, final=final, nominal_prediction=P0, extended_prediction=P_ext)
    result.confounded = confounded_pairs(ev, final)
    say("residual structure after the best model")
    result.unexplained = assess_unexplained(session, prob, final, P_ext, fit_spec,
                                            lambda cfg: ev.predict([cfg])[0])
    if bootstrap and len(session.shots) >= 2 and record:
        say(f"selection stability: {bootstrap} bootstrap resamples of the shots")
        result.selection_stability = bootstrap_selection(
            prob, record, nominal, cand_names, threshold=threshold, max_effects=max_effects, nests=NESTS,
            search_round=search_round, refine_top=refine_top, B=bootstrap, seed=0 if seed is None else seed)
    else:
        result.selection_stability = {"B": 0, "note": "needs two or more shots and a candidate" if bootstrap
                                      else "not asked for"}
    result.verdict = _verdict(result)
    result.conclusion = _conclusion(result)
    result.warnings = _warnings(result)
    say("gain: in-sample and leave-one-shot-out")
    gain = {"in_sample": _gain_block(prob, prob.raw(P0), prob.raw(P_ext))}
    if loso and selected and len(session.shots) >= 2:
        gain["held_out"] = _loso(ev, final, prob.raw(P0), keep=_keep)
    elif selected:
        gain["held_out"] = {"note": "needs two or more shots"}
    else:
        gain["held_out"] = {"note": "nothing selected: the extended model is the nominal one"}
    result.gain = gain
    return result


# ------------------------------------------------------------------------------------------------
# the diagnosis judges its own fit
# ------------------------------------------------------------------------------------------------
def check_threshold(threshold) -> float:
    """The BIC decrease that accepts an effect: a finite positive number (nan, inf, 0, -1 are refused)."""
    try:
        t = float(threshold)
    except (TypeError, ValueError):
        t = math.nan
    if isinstance(threshold, bool) or not (math.isfinite(t) and t > 0):
        raise InputError("command line", "--threshold",
                         "a finite positive BIC decrease (10 = very strong evidence, 6 = strong, 2 = positive)",
                         threshold)
    return t


def check_step(session: Session, say=lambda m: None) -> tuple[Evaluator, StepCheck]:
    """Compare the nominal run with one at half the RK4 step: the numerics must not move any compared value by
    STEP_TOLERANCE_SIGMA sigmas. A step stated in the session ([model] dt) that fails is refused (InputError
    naming model.dt); the automatic step is halved (up to three times) until it passes."""
    ev = Evaluator(session)
    obs = ev.obs
    r, q = obs.residual_index()

    def moved(e: Evaluator) -> float:
        half = Evaluator(session, dt=e.dt / 2)
        half.dt_boost = e.dt_boost / 2
        a, b = e.predict([{}])[0][r, q], half.predict([{}])[0][r, q]
        fa, fb = np.isfinite(a), np.isfinite(b)
        if (fa != fb).any():          # one run reaches a value the other does not
            return math.inf
        return float(np.max(np.abs(a - b)[fa] / obs.sigmas[r, q][fa])) if fa.any() else 0.0

    z = moved(ev)
    info = StepCheck(integration_step_s=ev.dt, stated_in_session=session.dt is not None, half_step_change_sigma=z,
                     tolerance_sigma=STEP_TOLERANCE_SIGMA)
    if z <= STEP_TOLERANCE_SIGMA:
        return ev, info
    if session.dt is not None:
        auto = Evaluator(replace(session, dt=None)).dt
        raise InputError(session.source, "model.dt",
                         f"an integration step fine enough for this flight: halving {ev.dt:g} s moves the model by "
                         f"{z:.3g} sigmas (at most {STEP_TOLERANCE_SIGMA:g} allowed); leave model.dt out (the "
                         f"automatic step here is {auto:g} s) or state a smaller one",
                         f"{ev.dt:g} s")
    first = ev.dt
    for _ in range(3):
        ev = Evaluator(session, dt=ev.dt / 2)
        z = moved(ev)
        if z <= STEP_TOLERANCE_SIGMA:
            break
    say(f"numerics: the automatic step {first:g} s moved the model by more than {STEP_TOLERANCE_SIGMA:g} sigma "
        f"when halved; using {ev.dt:g} s")
    info = replace(info, integration_step_s=ev.dt, half_step_change_sigma=z, refined_from_s=first)
    return ev, info


def judge_fit(chi2: float, n: int, k: int) -> FitQuality:
    """Is the best model's chi2 consistent with the stated sigmas? (NOT_EXPLAINED_P and _FACTOR.)"""
    dof = max(n - k, 1)
    ratio = chi2 / dof if math.isfinite(chi2) else math.inf
    p = float(chdtrc(dof, chi2)) if math.isfinite(chi2) else 0.0
    explained = not (p < NOT_EXPLAINED_P and ratio > NOT_EXPLAINED_FACTOR)
    return FitQuality(chi2=chi2, dof=dof, chi2_per_dof=ratio, p_value=p, explained=explained,
                      rule=f"not explained when p < {NOT_EXPLAINED_P:g} (chi2 with {dof} degrees of freedom) "
                           f"and chi2/dof > {NOT_EXPLAINED_FACTOR:g}")


def _row_id(session: Session, obs: Observations, i: int) -> dict:
    return {"file": obs.source, "line": int(obs.line[i]), "shot": session.shots[int(obs.shot[i])].id}


def find_outliers(session: Session, prob: Problem, pred: np.ndarray) -> list[Outlier]:
    """Values whose standardized residual after the best fit stands out (OUTLIER_Z, robust scale), worst first."""
    z = prob.standardized(pred)
    ok = np.isfinite(z)
    if not ok.any():
        return []
    scale = 1.4826 * float(np.median(np.abs(z[ok])))
    limit = OUTLIER_Z * max(1.0, scale)
    idx = np.nonzero(ok & (np.abs(z) > limit))[0]
    obs = prob.ev.obs
    raw = prob.raw(pred)
    out = []
    for i in idx[np.argsort(-np.abs(z[idx]))]:
        row = int(prob.rows[i])
        col = COLUMN_OF[QUANTITIES[prob.qs[i]]]
        out.append(Outlier(**_row_id(session, obs, row), quantity=col, residual=float(raw[i]),
                           unit=UNIT_OF[QUANTITIES[prob.qs[i]]], standardized=float(z[i]), limit=limit))
    return out


def duplicate_rows(session: Session, obs: Observations) -> list[Duplicate]:
    """Rows that repeat an earlier row exactly (shot, placement, every value and sigma)."""
    if len(obs) < 2:
        return []
    key = np.column_stack([obs.shot, obs.anchor, np.nan_to_num(obs.values, nan=-np.inf),
                           np.nan_to_num(obs.sigmas, nan=-np.inf)])
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = np.ravel(inverse)
    out = []
    for i in range(len(obs)):
        j = int(first[inverse[i]])
        if j != i:
            out.append(Duplicate(**_row_id(session, obs, i), same_as_line=int(obs.line[j])))
    return out


def placement_summary(session: Session, obs: Observations) -> dict:
    """Per shot: how many rows are placed by each coordinate, and how that was decided."""
    out = {}
    how = obs.placement if obs.placement is not None else np.full(len(obs), "at column", dtype=object)
    for j, s in enumerate(session.shots):
        groups = {}
        for i in np.nonzero(obs.shot == j)[0]:
            k = (ANCHORS[obs.anchor[i]], str(how[i]))
            groups[k] = groups.get(k, 0) + 1
        out[s.id] = [{"at": a, "rows": c, "decided_by": h} for (a, h), c in groups.items()]
    return out


def _unplaced_rows(obs: Observations, pred: np.ndarray) -> np.ndarray:
    """Rows with something to compare whose point the model path never reaches (all predictions NaN)."""
    comp = obs.compared
    return comp.any(axis=1) & ~(np.isfinite(pred) & comp).any(axis=1)


_STOP_WHY = {0: "it reached every other observation of the shot", 1: "the path diverged",
             2: "it fell 50 m below the lowest observed height", -1: "at the 600 s limit"}


def _describe_unplaced(session: Session, ev: Evaluator, i: int) -> UnplacedRow:
    obs = ev.obs
    j = int(obs.shot[i])
    t_end, y_end, why = ev.last_stop
    kind = ANCHORS[obs.anchor[i]]
    col = {"t": "t_s", "x": "x_m", "y_desc": "y_m", "y_asc": "y_m"}[kind]
    value = float(obs.anchor_value()[i])
    label = {"t": "beyond the simulated flight time", "x": "beyond the simulated range"}.get(
        kind, "a height the simulated path never crosses " + ("going down" if kind == "y_desc" else "going up"))
    rid = _row_id(session, obs, i)
    text = (f"{rid['file']} line {rid['line']} (shot {rid['shot']}, {col} = {value:.6g}): {label} — the best model's "
            f"path of shot {rid['shot']} ends at t = {t_end[j]:.3g} s, x = {y_end[j, 0]:.5g} m, y = {y_end[j, 1]:.4g} m "
            f"({_STOP_WHY.get(int(why[j]), 'stopped')})")
    return UnplacedRow(**rid, at=kind, column=col, value=value, reason=label, text=text)


def _loso(ev: Evaluator, final: Fit, raw_nom, iterations: int = 3, keep: np.ndarray | None = None) -> dict:
    """Leave one shot out: refit the selected effects on the other shots, predict the shot left out.

    All folds are refitted together: each Gauss-Newton iteration (bounded, from the full fit) is one batch
    holding every fold's model and its finite-difference columns.
    """
    o = ev.obs
    ctx = ev.ctx
    spec = final.spec
    kept = np.ones(len(o), bool) if keep is None else keep
    full = Problem(ev, keep, shot_errors=False)
    S = len(ev.session.shots)
    folds = [Problem(ev, kept & (o.shot != j)) for j in range(S)]
    lo, hi, _ = spec.bounds(ctx)
    ps = [final.p.copy() for _ in range(S)]
    k = len(final.p)
    for _ in range(iterations if k else 0):
        cfgs, hss = [], []
        for j in range(S):
            c, h = fd_configs(spec, ps[j], ctx)
            cfgs.extend(c)
            hss.append(h)
        P = ev.predict(cfgs)
        for j in range(S):
            base = j * (k + 1)
            R = folds[j].whiten(np.stack([folds[j].plain(P[base + i]) for i in range(k + 1)]))
            J = (R[1:] - R[0]).T / hss[j]
            try:
                d = lsq_linear(J, -R[0], bounds=(lo - ps[j], hi - ps[j] + 1e-300)).x
            except Exception:
                d = np.zeros(k)
            ps[j] = np.clip(ps[j] + d, lo, hi)
    P = ev.predict([spec.config(ps[j], ctx) for j in range(S)])
    held_ext = np.full(full.n, np.nan)
    per_shot = {}
    for j, s in enumerate(ev.session.shots):
        m = o.shot[full.rows] == j
        held_ext[m] = full.raw(P[j])[m]
        per_shot[s.id] = {"rms_normalized_nominal": _rms(np.nan_to_num(raw_nom[m] / full.sig[m], nan=PENALTY)),
                          "rms_normalized_extended": _rms(np.nan_to_num(held_ext[m] / full.sig[m], nan=PENALTY))}
    blk = _gain_block(full, raw_nom, held_ext)
    blk["per_shot"] = per_shot
    return blk


def _separation(ev: Evaluator, grp: list[str], fits: dict | None = None) -> str:
    """What measurement would separate the winner grp[0] from each other member: the catalogue's hint for a known
    pair and (given ``fits``, each member's own fit) where outside the measured points their fitted models differ."""
    a = grp[0]
    parts = []
    for b in grp[1:]:
        hint = fx.separation_hint(a, b)
        probe = _probe_difference(ev, fits[a], fits[b]) if fits is not None else None
        if probe:
            parts.append(f"{a} / {b}: {probe}" + (f"; or {hint}" if hint else ""))
        elif hint:
            parts.append(f"{a} / {b}: {hint}")
        else:
            parts.append(f"{a} / {b}: their fitted models agree wherever this session measured; a measurement "
                         f"where their signatures differ ({CATALOGUE[a].signature}; against: {CATALOGUE[b].signature})")
    return " | ".join(parts)


def partial_canonical_correlation(J: np.ndarray, a: slice, b: slice) -> float:
    """The largest canonical correlation between the column blocks a and b of J with every other column
    projected out: 1 when some combination of b's columns is one of a's, 0 when the data separate them."""
    rest = np.ones(J.shape[1], bool)
    rest[a] = rest[b] = False
    A, B = J[:, a], J[:, b]
    if rest.any():
        Q, _ = np.linalg.qr(J[:, rest])
        A, B = A - Q @ (Q.T @ A), B - Q @ (Q.T @ B)
    sa, sb = np.linalg.svd(A, full_matrices=False), np.linalg.svd(B, full_matrices=False)
    # orthonormal bases of what is left of each block (directions with no signal left dropped)
    qa = sa[0][:, sa[1] > 1e-12 * max(sa[1].max(initial=0.0), 1e-300)]
    qb = sb[0][:, sb[1] > 1e-12 * max(sb[1].max(initial=0.0), 1e-300)]
    if qa.shape[1] == 0 or qb.shape[1] == 0:
        return 1.0      # one of them has nothing the others do not: it cannot be told from them at all
    return float(min(1.0, np.linalg.svd(qa.T @ qb, compute_uv=False)[0]))


def confounded_pairs(ev: Evaluator, final: Fit) -> list[Confounded]:
    """Pairs of selected effects whose parameters the best model's Jacobian cannot separate
    (partial canonical correlation >= CONFOUNDED_CORRELATION); a discrete effect (a unit slip) has no column."""
    if final.jac is None or len(final.spec.names) < 2:
        return []
    lay = final.spec.layout(ev.ctx)
    out = []
    for i, (a, oa, ka) in enumerate(lay):
        for b, ob, kb in lay[i + 1:]:
            rho = partial_canonical_correlation(final.jac, slice(oa, oa + ka), slice(ob, ob + kb))
            if rho >= CONFOUNDED_CORRELATION:
                sep = _separation(ev, [a, b])   # one fit holds both: the catalogue's hint
                out.append(Confounded(effects=[a, b], correlation=round(rho, 6),
                                      se_inflation=round(1.0 / math.sqrt(max(1.0 - rho * rho, 1e-12)), 3),
                                      separate_by=sep))
    return out


def _probe_difference(ev: Evaluator, fa: Fit, fb: Fit) -> str | None:
    """Where (beyond what was measured) the two fitted models differ most, in units of the default sigmas."""
    s = ev.session
    xmax = max(ev.ctx.max_x, ev.ctx.max_t * np.mean([sh.muzzle_velocity for sh in s.shots]) * 0.7, 1.0)
    rows = []
    for sh in s.shots[:1]:
        for f in (0.25, 0.5, 1.0, 1.5):
            rows.append({"shot": sh.id, "x_m": f * xmax, "y_m": 0.0, "z_m": 0.0, "v_mps": 1.0, "t_s": 0.0, "at": "x"})
    try:
        probe = parse_observation_rows(rows, s.shot_ids, s.sigma, source="probe")
        P = ev.predict([fa.spec.config(fa.p, ev.ctx), fb.spec.config(fb.p, ev.ctx)], obs=probe)
    except Exception:
        return None
    d = np.abs(P[0] - P[1])
    best = None
    for i in range(len(rows)):
        x = rows[i]["x_m"]
        for j, q in enumerate(QUANTITIES):
            if q == "x" or not np.isfinite(d[i, j]):
                continue
            sg = s.sigma.for_quantity(q, np.array([P[0, i, j]]), np.array([x]))[0]
            z = d[i, j] / sg
            if best is None or z > best[0]:
                best = (z, q, x, d[i, j])
    if best is None or best[0] < 3:
        return None
    z, q, x, diff = best
    return (f"measure the {LABEL_OF[q]} at {x:.0f} m downrange: the two fitted models differ there by {diff:.3g} "
            f"{UNIT_OF[q]} ({z:.0f} default sigmas)")


def p_text(p: float) -> str:
    return "p < 1e-300" if p == 0 else f"p = {p:.2g}"


def _verdict(res: Diagnosis) -> str:
    """no_candidate | not_explained | explained | no_discrepancy."""
    if not res.candidates_tried:
        return "no_candidate"
    if not res.fit_quality.explained:
        return "not_explained"
    return "explained" if res.selected else "no_discrepancy"


def _outlier_text(o: Outlier) -> str:
    return (f"{o.file} line {o.line} (shot {o.shot}, {o.quantity}: residual {o.residual:+.4g} "
            f"{o.unit}, standardized {o.standardized:+.3g})")


def _conclusion(res: Diagnosis) -> str:
    fq = res.fit_quality
    fit_text = (f"χ²/dof = {fq.chi2_per_dof:.4g} for n = {res.nominal.n} values ({p_text(fq.p_value)})")
    verdict = res.verdict
    if verdict == "no_candidate":
        skipped = "; ".join(f"{k}: {v}" for k, v in res.not_applicable.items()) or "none were asked for"
        s = (f"No candidate effect could be tried, so nothing was tested ({skipped}). The nominal model leaves "
             f"{fit_text}.")
        if not fq.explained:
            s += " The data are not explained by the nominal model."
    elif verdict == "not_explained":
        model = "the nominal model" + (" + " + " + ".join(res.selected) if res.selected else "")
        s = (f"The data are not explained by the model or any catalogue effect: the best model ({model}) still "
             f"leaves {fit_text}, far above 1 ({fq.rule}). Either the data hold gross errors, the sigmas are "
             f"far too small, or the cause is not in the catalogue.")
        if res.selected:
            s += (" The effects the search accepted are therefore not a reliable explanation: "
                  + "; ".join(d.sentence for d in res.selected_detail) + ".")
        if res.unreached_rows:
            s += (f" The best model's path does not reach {len(res.unreached_rows)} of "
                  f"{res.session.observations} rows (e.g. {res.unreached_rows[0].text}).")
    elif verdict == "no_discrepancy" and (res.unexplained or {}).get("remains"):
        s = (f"No effect in the catalogue lowers the BIC by {res.threshold_delta_bic:g} or more (nominal χ²/n = "
             f"{res.nominal.chi2_per_dof:.2f}), but the residuals are not noise.")
    elif verdict == "no_discrepancy":
        chi = res.nominal.chi2_per_dof
        s = (f"No significant discrepancy: no effect in the catalogue lowers the BIC by {res.threshold_delta_bic:g} "
             f"or more (nominal χ²/n = {chi:.2f}).")
        if chi > 3:
            s += (" The residuals are nevertheless larger than the stated sigmas: either the sigmas are too small, "
                  "or the cause is not in the catalogue.")
    else:
        parts = [d.sentence for d in res.selected_detail]
        s = "The measured data show " + "; and ".join(parts) + "."
        for g in res.indistinguishable:
            s += (f" These data cannot tell {' from '.join(g.effects)} apart (ΔBIC < {res.threshold_delta_bic:g}); "
                  f"to separate them: {g.separate_by}.")
        for c in res.confounded:
            a, b = c.effects
            s += (f" {a} and {b} are confounded in these data (partial correlation {c.correlation:.3f} of their "
                  f"fitted parameters, each standard error {c.se_inflation:.1f}× its own alone): the data fix what "
                  f"the two do together, not the share of each, so neither is a finding by itself; to separate "
                  f"them: {c.separate_by}.")
    un = res.unexplained
    if un and (un.get("remains") or un.get("flagged_rows")):
        s += (" The effects named are not a complete explanation. " if res.selected and verdict != "not_explained"
              else " ") + un["text"]
    out = res.outliers
    if out:
        s += (f" {len(out)} outlying value{'s' if len(out) > 1 else ''} after the best fit (|standardized "
              f"residual| > {out[0].limit:.3g}): " + "; ".join(_outlier_text(o) for o in out[:3])
              + ("; …" if len(out) > 3 else "") + ".")
    if res.excluded_rows:
        s += (f" Excluded {len(res.excluded_rows)} row{'s' if len(res.excluded_rows) > 1 else ''} the model "
              "cannot place: " + "; ".join(u.text for u in res.excluded_rows[:3])
              + ("; …" if len(res.excluded_rows) > 3 else "") + ".")
    if res.duplicates:
        d = res.duplicates
        s += (f" Warning: {len(d)} observation row{'s are' if len(d) > 1 else ' is an'} exact duplicate"
              f"{'s' if len(d) > 1 else ''} of earlier rows (e.g. line {d[0].line} = line {d[0].same_as_line}):"
              " if a measurement was entered twice, n is inflated and the standard errors would be understated.")
    return s


def _warnings(res: Diagnosis) -> list[str]:
    w = []
    if res.verdict == "no_candidate":
        w.append("no candidate effect could be tried: " + ("; ".join(f"{k} ({v})" for k, v in
                                                                  res.not_applicable.items()) or "none asked for"))
    if res.verdict == "not_explained":
        fq = res.fit_quality
        w.append(f"the data are not explained by the model or any catalogue effect (χ²/dof = {fq.chi2_per_dof:.4g},"
                 f" {p_text(fq.p_value)})")
    for u in res.excluded_rows:
        w.append("excluded " + u.text)
    if res.duplicates:
        d = res.duplicates
        w.append(f"{len(d)} observation rows repeat earlier rows exactly (" + ", ".join(
            f"line {x.line} = line {x.same_as_line}" for x in d[:5]) + (", …" if len(d) > 5 else "")
            + "): the standard errors would be understated if they are the same measurements")
    if res.outliers:
        w.append(f"{len(res.outliers)} outlying values: " + "; ".join(_outlier_text(o) for o in res.outliers[:5]))
    st = res.numerics
    if st.refined_from_s:
        w.append(f"the automatic integration step {st.refined_from_s:g} s was too coarse for these data "
                 f"(halving it moved the model by more than {st.tolerance_sigma:g} sigma); used "
                 f"{st.integration_step_s:g} s"
                 + (f" (still {st.half_step_change_sigma:.2g} sigma: the numerics limit these data)"
                    if st.half_step_change_sigma > st.tolerance_sigma else ""))
    return w


def to_json(result: Diagnosis | dict) -> dict:
    """The documented JSON of a diagnosis (a dict already in that form is returned as it is)."""
    return result.to_json() if isinstance(result, Diagnosis) else dict(result)


# ------------------------------------------------------------------------------------------------
# for `validate`: a table of observed values the model cannot reproduce
# ------------------------------------------------------------------------------------------------
def diagnose_table(rows: list[dict], *, session: dict, source: str = "table", base_dir=None,
                   effects: list[str] | None = None, threshold: float = DEFAULT_THRESHOLD,
                   loso: bool = False, progress=None) -> dict:
    """Diagnose measured values given as rows instead of a CSV file.

    ``session`` is a session document as TOML would parse it (bullet or [projectile], [launch], [atmosphere],
    optional [wind], [motor], [sigma], and [[shots]] with id and quadrant_elevation; no ``observations`` key):
    units as strings, as in a session file. ``rows`` are dicts with the CSV columns of docs/diagnose.md:
    ``shot`` and any of t_s, x_m, y_m, z_m, v_mps (floats, SI), sigma_* and ``at``.
    Returns the diagnosis (as ``diagnose(...)``, without internals); ``result["selected"]`` are the effect names,
    ``result["conclusion"]`` the sentence naming the cause.
    """
    doc = {k: v for k, v in session.items() if k != "observations"}
    ses = session_from_dict(doc, source, base_dir, rows=rows)
    return to_json(diagnose(ses, effects=effects, threshold=threshold, loso=loso, progress=progress))
