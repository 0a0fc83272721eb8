""""None of these is an answer": is there structure left in the residuals of the best catalogue model?

After the search (diagnose.py) the best model's residuals are tested for what no catalogue effect took up:

1. **Residuals.** Per value the standardized residual z (diagnose.Problem.standardized: the residual less what
   its shot's own muzzle-velocity and angle errors explain, over its standard deviation, from the observation
   sigmas and the shot-level covariance); per quantity, the values of all shots ordered along range (along time
   for a quantity whose rows are placed by time: a radar series), ties by shot.
2. **Tests** per quantity: the Wald-Wolfowitz runs test on the signs (too few runs: one-sided) and the Ljung-Box
   test of the (uncentred, so an offset counts) autocorrelations at lags 1..h, h = min(10, n // 5). All p-values
   of the session (two per quantity) are combined by Holm's step-down correction at a family-wise ALPHA; a
   quantity whose corrected test rejects has structure left, unless what remains is below MIN_SIZE_SIGMA sigmas
   (RMS of its smooth fit): a detectable but negligible remainder is reported, not called unexplained.
3. **Groups.** Every shot and every board (rows placed at one x_m) is a row group: the mean standardized residual
   per quantity (sqrt(m) x mean z, N(0, 1) without structure) summed in squares is chi2 with one degree per
   quantity; Bonferroni over the groups at ALPHA. A flagged group is named with its rows; when leaving the
   flagged groups out removes the structure, it is one group's (a mis-surveyed board, a shot with another load).
4. **Discrepancy** (Kennedy & O'Hagan 2001) where structure remains: a Gaussian process per such quantity over
   its ordering coordinate (Matern 5/2; amplitude and length scale by maximum marginal likelihood, with the
   measurement covariance as the noise), fitted together with the physical parameters by ALTERNATION: the
   process's hyperparameters at the current parameters, then the physical parameters by generalised least
   squares with the process in the covariance (C + K), twice. Reported: how far each physical parameter moves
   (in its standard error), the size (RMS and peak of the process's mean, in the quantity's unit) and growth
   (power law against range, "constant", or "localised near ...") of what remains, and the held-out gain: for
   every shot, the process's prediction from the other shots' residuals (the physical parameters held at the
   full fit), RMS in sigmas with and without it.
"""

from __future__ import annotations

import copy
import math

import numpy as np
from scipy.linalg import cho_factor, cho_solve
from scipy.optimize import minimize
# scipy.special, not scipy.stats (0.3-0.5 s of import): chi2.sf is chdtrc(k, x) and norm.cdf is ndtr, the same routines
from scipy.special import chdtrc, ndtr

from reconstruct.diagnosis.effects import CATALOGUE
from reconstruct.inputs.observations import ANCHORS, COLUMN_OF, LABEL_OF, QUANTITIES, UNIT_OF

#: family-wise error rate of the structure tests (Holm) and of the group test (Bonferroni)
ALPHA = 0.01
#: what remains must be at least this many sigmas (RMS of its smooth fit) to be called unexplained structure
MIN_SIZE_SIGMA = 0.3
MIN_VALUES = 10
MAX_LAGS = 10
ALTERNATIONS = 2


# ------------------------------------------------------------------------------------------------ tests
def runs_test(z: np.ndarray) -> tuple[float | None, float]:
    """Wald-Wolfowitz runs test on the signs of z: (standard normal statistic, one-sided p of too few runs)."""
    s = np.sign(z[z != 0])
    n1, n2 = int((s > 0).sum()), int((s < 0).sum())
    n = n1 + n2
    if n1 == 0 or n2 == 0:
        return None, (0.0 if n >= MIN_VALUES else 1.0)   # one sign throughout: no run test needed
    runs = 1 + int((s[1:] != s[:-1]).sum())
    mu = 2.0 * n1 * n2 / n + 1.0
    var = 2.0 * n1 * n2 * (2.0 * n1 * n2 - n) / (n * n * (n - 1.0))
    stat = (runs - mu) / math.sqrt(var) if var > 0 else 0.0
    return float(stat), float(ndtr(stat))


def ljung_box(z: np.ndarray, lags: int | None = None) -> tuple[float, int, float]:
    """Ljung-Box Q of the uncentred autocorrelations of z at lags 1..h: (Q, h, p)."""
    n = z.size
    h = lags or max(1, min(MAX_LAGS, n // 5))
    den = float(z @ z)
    if den <= 0:
        return 0.0, h, 1.0
    rho = np.array([float(z[k:] @ z[:-k]) / den for k in range(1, h + 1)])
    q = n * (n + 2.0) * float(np.sum(rho**2 / (n - np.arange(1, h + 1))))
    return q, h, float(chdtrc(h, q))


def holm(pvalues: list[float], alpha: float = ALPHA) -> list[bool]:
    """Holm's step-down rejections at family-wise level alpha (in the order given)."""
    m = len(pvalues)
    order = np.argsort(pvalues)
    reject = [False] * m
    for rank, i in enumerate(order):
        if pvalues[i] <= alpha / (m - rank):
            reject[i] = True
        else:
            break
    return reject


# ------------------------------------------------------------------------------------------------ the process
def matern52(a: np.ndarray, b: np.ndarray, length: float) -> np.ndarray:
    r = np.abs(a[:, None] - b[None, :]) / length
    s5 = math.sqrt(5.0) * r
    return (1.0 + s5 + 5.0 / 3.0 * r * r) * np.exp(-s5)


def process_cov(xa, xb, same, amp, amp_shot, length):
    """A process common to all shots plus one of each shot's own, with one length scale (sigma units)."""
    M = matern52(xa, xb, length)
    return (amp * amp + amp_shot * amp_shot * same) * M


def _neg_log_marginal(theta, x, y, noise, same):
    amp, amp_shot, length = math.exp(theta[0]), math.exp(theta[1]), math.exp(theta[2])
    K = noise + process_cov(x, x, same, amp, amp_shot, length)
    try:
        cf = cho_factor(K, lower=True)
    except np.linalg.LinAlgError:
        return 1e30
    alpha = cho_solve(cf, y)
    return 0.5 * float(y @ alpha) + float(np.sum(np.log(np.diag(cf[0]))))


def fit_process(x: np.ndarray, y: np.ndarray, noise: np.ndarray, same: np.ndarray) -> tuple[float, float, float]:
    """Amplitudes (common, each shot's own) and length scale of a Matern 5/2 process for y (sigma units) over x,
    noise covariance given (``same``: 1 where two values belong to one shot): maximum marginal likelihood from a
    few starts (L-BFGS-B, log parameters)."""
    span = max(float(np.ptp(x)), 1e-9)
    ux = np.unique(x)
    step = float(np.min(np.diff(ux))) if ux.size > 1 else span
    amp_b = (math.log(1e-3), math.log(1e3))
    bounds = [amp_b, amp_b, (math.log(max(step, span * 1e-3)), math.log(3 * span))]
    best = None
    for l0 in (0.1, 0.3, 1.0):
        for a0, b0 in ((0.5, 0.05), (3.0, 0.05), (0.05, 3.0)):
            t0 = np.clip([math.log(a0), math.log(b0), math.log(l0 * span)], [b[0] for b in bounds],
                         [b[1] for b in bounds])
            r = minimize(_neg_log_marginal, t0, args=(x, y, noise, same), method="L-BFGS-B", bounds=bounds)
            if best is None or r.fun < best.fun:
                best = r
    return math.exp(best.x[0]), math.exp(best.x[1]), math.exp(best.x[2])


# ------------------------------------------------------------------------------------------------ helpers
def _coordinates(prob, pred):
    """Per compared value: range (m), time (s), and whether its row is placed by time."""
    obs = prob.ev.obs
    rows = prob.rows
    x = np.where(np.isfinite(obs.values[rows, 1]), obs.values[rows, 1], pred[rows, 1])
    t = np.where(np.isfinite(obs.values[rows, 0]), obs.values[rows, 0], pred[rows, 0])
    by_time = obs.anchor[rows] == ANCHORS.index("t")
    return x, t, by_time


def _order_of(prob, pred):
    """Per quantity index: (mask, ordering coordinate, name of the coordinate)."""
    x, t, by_time = _coordinates(prob, pred)
    out = {}
    for j in range(len(QUANTITIES)):
        m = prob.qs == j
        if not m.any():
            continue
        use_t = by_time[m].mean() > 0.5 and np.isfinite(t[m]).all()
        c = t if use_t else x
        out[j] = (m & np.isfinite(c), c, "time" if use_t else "range")
    return out


def _structure_tests(z, prob, orders, exclude=None):
    """Per quantity: the runs and Ljung-Box statistics on its standardized residuals in order."""
    shot = prob.ev.obs.shot[prob.rows]
    out = {}
    for j, (m, c, name) in orders.items():
        mm = m & np.isfinite(z) & (True if exclude is None else ~exclude)
        if mm.sum() < MIN_VALUES:
            continue
        idx = np.nonzero(mm)[0]
        idx = idx[np.lexsort((shot[idx], c[idx]))]
        zz = z[idx]
        rs, rp = runs_test(zz)
        q, h, qp = ljung_box(zz)
        out[j] = {"index": idx, "runs": (rs, rp), "ljung_box": (q, h, qp), "ordered_by": name}
    return out


def _rejected(tests) -> dict:
    keys = [(j, k) for j in tests for k in ("runs", "ljung_box")]
    ps = [tests[j][k][-1] for j, k in keys]
    rej = holm(ps) if ps else []
    out = {j: False for j in tests}
    for (j, _), r in zip(keys, rej, strict=True):
        out[j] = out[j] or r
    return out, dict(zip(keys, ps, strict=True))


def _growth(coord: np.ndarray, smooth: np.ndarray, name: str) -> tuple[str, float | None]:
    """The trend of the size of the smooth remainder against its coordinate: power-law exponent of |remainder|,
    'constant', or where it is largest when no power law fits (R^2 < 0.6)."""
    ok = np.isfinite(coord) & np.isfinite(smooth) & (coord > 0)
    if ok.sum() < 3 or not np.any(smooth[ok]):
        return "constant", 0.0
    c, s = coord[ok], np.abs(smooth[ok])
    best = None
    for p in np.arange(0.0, 3.51, 0.25):
        b = c**p
        a = float(b @ s / (b @ b))
        ssr = float(np.sum((s - a * b) ** 2))
        if best is None or ssr < best[0]:
            best = (ssr, p)
    ssr, p = best
    r2 = 1.0 - ssr / float(np.sum(s * s))
    unit = "m" if name == "range" else "s"
    if r2 < 0.6:
        at = float(c[np.argmax(np.abs(s))])
        return f"not as a power law: localised, largest near {name} {at:.4g} {unit}", None
    if p == 0:
        return "constant", 0.0
    return f"as {name}^{p:.2f}", float(p)


def _groups(session, prob, z, orders):
    """Row groups: every shot, and every board (rows placed at one x_m, several shots). (label, mask) pairs."""
    obs = prob.ev.obs
    rows = prob.rows
    out = []
    for j, s in enumerate(session.shots):
        m = obs.shot[rows] == j
        if m.any():
            out.append((f"shot {s.id}", "shot", m))
    at_x = obs.anchor[rows] == ANCHORS.index("x")
    xv = obs.values[rows, 1]
    for X in np.unique(xv[at_x & np.isfinite(xv)]):
        m = at_x & (xv == X)
        if np.unique(obs.shot[rows[m]]).size >= 2:
            out.append((f"board x_m = {X:g}", "board", m))
    return out


def _group_test(z, prob, groups):
    res = []
    for label, kind, m in groups:
        stat, dof = 0.0, 0
        for j in range(len(QUANTITIES)):
            mm = m & (prob.qs == j) & np.isfinite(z)
            if mm.sum() == 0:
                continue
            stat += float(np.sum(z[mm])) ** 2 / mm.sum()
            dof += 1
        if dof:
            res.append((label, kind, m, stat, dof, float(chdtrc(dof, stat))))
    return res


def _row_list(session, prob, m):
    obs = prob.ev.obs
    seen, out = set(), []
    for r in prob.rows[m]:
        if int(r) in seen:
            continue
        seen.add(int(r))
        out.append({"file": obs.source, "line": int(obs.line[r]), "shot": session.shots[int(obs.shot[r])].id})
    return out


# ------------------------------------------------------------------------------------------------ main
def assess(session, prob, final, pred, fit_spec, predict_config, *, discrepancy: bool = True) -> dict:
    """The ``unexplained`` block of the diagnosis (see the module docstring).

    ``prob`` is the diagnosis's Problem, ``final`` the best model's Fit, ``pred`` its predictions (rows, 5);
    ``fit_spec(prob, spec, p0)`` refits the physical parameters, ``predict_config(cfg)`` predicts (rows, 5)."""
    z = prob.standardized(pred)
    orders = _order_of(prob, pred)
    tests = _structure_tests(z, prob, orders)
    rejected, _ = _rejected(tests)
    groups = _group_test(z, prob, _groups(session, prob, z, orders))
    G = max(len(groups), 1)
    flagged = [g for g in groups if g[5] * G < ALPHA]
    flagged.sort(key=lambda g: g[5])
    sig = prob.sig
    per_q = {}
    smooth_all = np.zeros(prob.n)
    structured = [j for j, r in rejected.items() if r]
    K_of = {}
    if structured:
        r_plain = prob.raw(pred) / sig
        for j in structured:
            m, c, name = orders[j]
            mm = m & np.isfinite(r_plain)
            noise = _noise_block(prob, mm)
            same = _same_shot(prob, mm)
            amp, amp_shot, length = fit_process(c[mm], r_plain[mm], noise, same)
            K = process_cov(c[mm], c[mm], same, amp, amp_shot, length)
            mean = K @ cho_solve(cho_factor(noise + K, lower=True), r_plain[mm])
            smooth_all[mm] = mean
            K_of[j] = (mm, amp, amp_shot, length)
    remains_q = {}
    for j, t in tests.items():
        m, c, name = orders[j]
        col = COLUMN_OF[QUANTITIES[j]]
        rs, rp = t["runs"]
        q, h, qp = t["ljung_box"]
        info = {"quantity": col, "n": int(t["index"].size), "ordered_by": t["ordered_by"],
                "runs": {"statistic": rs, "p_value": rp}, "ljung_box": {"statistic": q, "lags": h, "p_value": qp},
                "statistic": q, "p_value": min(1.0, 2 * min(rp, qp)), "rejected": bool(rejected[j])}
        if j in K_of:
            mm = K_of[j][0]
            phys = smooth_all[mm] * sig[mm]
            size_sigma = float(np.sqrt(np.mean(smooth_all[mm] ** 2)))
            growth, expo = _growth(c[mm], phys, name)
            info.update(size_rms=float(np.sqrt(np.mean(phys**2))), size_peak=float(np.max(np.abs(phys))),
                        size_rms_sigma=size_sigma, unit=UNIT_OF[QUANTITIES[j]], growth=growth,
                        growth_exponent=expo, process={"kernel": "Matern 5/2", "amplitude_sigma": K_of[j][1],
                                                       "amplitude_per_shot_sigma": K_of[j][2],
                                                       "length_scale": K_of[j][3],
                                                       "length_unit": "m" if name == "range" else "s"})
            remains_q[j] = size_sigma >= MIN_SIZE_SIGMA
        else:
            remains_q[j] = False
        info["remains"] = bool(remains_q[j])
        per_q[col] = info
    # is the structure one group's? (leave the flagged groups out: does any test still reject?)
    single_group = False
    if flagged and any(remains_q.values()):
        excl = np.zeros(prob.n, bool)
        for g in flagged:
            excl |= g[2]
        rej2, _ = _rejected(_structure_tests(z, prob, orders, exclude=excl))
        single_group = not any(rej2.values()) and len(flagged) == 1
    remains = bool(any(remains_q.values()))
    flagged_json = [{"group": g[0], "kind": g[1], "statistic": g[3], "dof": g[4], "p_value": g[5],
                     "p_value_bonferroni": min(1.0, g[5] * G),
                     "mean_standardized": {COLUMN_OF[QUANTITIES[j]]: float(np.mean(z[g[2] & (prob.qs == j)]))
                                           for j in range(len(QUANTITIES)) if (g[2] & (prob.qs == j)).any()},
                     "rows": _row_list(session, prob, g[2])} for g in flagged]
    untested = [COLUMN_OF[QUANTITIES[j]] for j in orders if j not in tests]
    out = {"remains": remains, "tested": bool(tests), "untested": untested, "min_values": MIN_VALUES, "alpha": ALPHA,
           "correction": f"Holm over the {2 * len(tests)} tests (runs and Ljung-Box per quantity), family-wise "
                         f"{ALPHA:g}; remains where a rejected quantity's smooth remainder is ≥ "
                         f"{MIN_SIZE_SIGMA:g} sigma RMS",
           "residuals": "standardized (observation sigmas and each shot's muzzle-velocity and angle errors)",
           "per_quantity": per_q, "flagged_rows": flagged_json,
           "group_test": f"mean standardized residual per quantity of every shot and board, chi2; Bonferroni "
                         f"over {len(groups)} groups at {ALPHA:g}",
           "single_group": single_group, "discrepancy": None}
    if remains and discrepancy:
        out["discrepancy"] = _discrepancy(prob, final, pred, orders, K_of, fit_spec, predict_config)
    out["text"] = describe(out)
    return out


def _noise_block(prob, m):
    """The measurement covariance (sigma units) of the values m: I + A A^T (shot-level errors)."""
    n = int(m.sum())
    if prob.A is None:
        return np.eye(n)
    A = prob.A[m]
    return np.eye(n) + A @ A.T


def _same_shot(prob, m):
    shot = prob.ev.obs.shot[prob.rows[m]]
    return (shot[:, None] == shot[None, :]).astype(float)


def _process_cov(prob, K_of):
    """The discrepancy's covariance over all values (sigma units): one block per structured quantity."""
    K = np.zeros((prob.n, prob.n))
    for mm, amp, amp_shot, length in K_of.values():
        idx = np.nonzero(mm)[0]
        K[np.ix_(idx, idx)] = process_cov(prob._coord[idx], prob._coord[idx], _same_shot(prob, mm), amp,
                                          amp_shot, length)
    return K


def _discrepancy(prob, final, pred, orders, K_of, fit_spec, predict_config):
    """Kennedy & O'Hagan by alternation: process hyperparameters, then the physical parameters with the process
    in the covariance (C + K); twice. Returns the parameter shifts and the held-out gain."""
    coord = np.full(prob.n, np.nan)
    for m, c, _ in orders.values():
        coord[m] = c[m]
    gp = copy.copy(prob)
    gp._coord = coord
    C = np.eye(prob.n) + (prob.A @ prob.A.T if prob.A is not None else 0.0)
    fit = final
    cur_pred = pred
    K_cur = K_of
    for _ in range(ALTERNATIONS):
        K = _process_cov(gp, K_cur)
        gp.L = np.linalg.cholesky(C + K)
        if len(fit.p):
            fit = fit_spec(gp, final.spec, fit.p)
            cur_pred = predict_config(final.spec.config(fit.p, prob.ev.ctx))
        r = prob.raw(cur_pred) / prob.sig
        K_new = {}
        for j, (mm, *_) in K_cur.items():
            mm2 = mm & np.isfinite(r)
            K_new[j] = (mm2, *fit_process(coord[mm2], r[mm2], _noise_block(prob, mm2), _same_shot(prob, mm2)))
        K_cur = K_new
    ctx = prob.ev.ctx
    shifts = {}
    for n, off, _ in final.spec.layout(ctx):
        for i, par in enumerate(CATALOGUE[n].param_list(ctx)):
            a, b = float(final.p[off + i]), float(fit.p[off + i])
            se = float(final.se[off + i]) if final.se is not None and len(final.se) == len(final.p) else math.nan
            shifts[f"{n}.{par.name}"] = {"without": a, "with": b, "shift": b - a, "unit": par.unit,
                                         "shift_in_se": (b - a) / se if se and math.isfinite(se) else None}
    # held out: each shot's residuals predicted by the process from the other shots' residuals
    r = prob.raw(cur_pred) / prob.sig
    ok = np.isfinite(r)
    K = _process_cov(gp, K_cur)
    shot = prob.ev.obs.shot[prob.rows]
    without, with_ = [], []
    for j in np.unique(shot):
        te = (shot == j) & ok
        tr = (shot != j) & ok
        if not te.any() or not tr.any():
            continue
        Ktr = K[np.ix_(tr, tr)] + C[np.ix_(tr, tr)]
        mean = K[np.ix_(te, tr)] @ cho_solve(cho_factor(Ktr, lower=True), r[tr])
        without.append(r[te])
        with_.append(r[te] - mean)
    gain = None
    if without:
        a = float(np.sqrt(np.mean(np.concatenate(without) ** 2)))
        b = float(np.sqrt(np.mean(np.concatenate(with_) ** 2)))
        gain = {"rms_normalized_without": a, "rms_normalized_with": b,
                "reduction_percent": 100.0 * (1 - b / a) if a else None,
                "method": "leave one shot out: the process's mean for the shot from the other shots' residuals; "
                          "the physical parameters held at the joint fit"}
    return {"method": f"Kennedy & O'Hagan (2001): a Matern 5/2 Gaussian process per structured quantity over its "
                      f"ordering coordinate (common to the shots, plus a part of each shot's own), fitted with the physical parameters by alternation ({ALTERNATIONS} "
                      f"rounds: hyperparameters by marginal likelihood, then the parameters by generalised least "
                      f"squares with the process in the covariance)",
            "quantities": [COLUMN_OF[QUANTITIES[j]] for j in K_cur],
            "processes": {COLUMN_OF[QUANTITIES[j]]: {"amplitude_sigma": v[1], "amplitude_per_shot_sigma": v[2],
                                                     "length_scale": v[3]} for j, v in K_cur.items()},
            "chi2_with": fit.chi2, "parameter_shifts": shifts, "held_out": gain}


def describe(u: dict) -> str:
    """The finding in words."""
    per = u["per_quantity"]
    parts = []
    for col, i in per.items():
        if i.get("remains"):
            q = next(k for k in QUANTITIES if COLUMN_OF[k] == col)
            parts.append(f"unexplained structure remains in the {LABEL_OF[q]} ({col}), of size {i['size_rms']:.3g} "
                         f"{i['unit']} RMS (peak {i['size_peak']:.3g} {i['unit']}, {i['size_rms_sigma']:.2g} sigma), "
                         f"growing {i['growth']} (ordered by {i['ordered_by']}: runs p = {i['runs']['p_value']:.2g}, "
                         f"Ljung-Box p = {i['ljung_box']['p_value']:.2g})")
    if not per:
        s = (f"Not tested for remaining structure: no quantity has {u['min_values']} or more values, so what the best "
             "model leaves cannot be told from noise.")
    elif not parts:
        s = ("No structure remains in the residuals of the best model (runs and Ljung-Box tests per quantity, Holm "
             f"at {u['alpha']:g}).")
    else:
        s = "; ".join(parts)
        s = s[0].upper() + s[1:] + ": no catalogue effect accounts for it."
    if per and u["untested"]:
        s += f" Too few values (< {u['min_values']}) to test {', '.join(u['untested'])}."
    fl = u["flagged_rows"]
    if fl:
        g = fl[0]
        lines = ", ".join(str(r["line"]) for r in g["rows"][:12]) + (", …" if len(g["rows"]) > 12 else "")
        what = ("a mis-surveyed board" if g["kind"] == "board" else "a shot with a different load or an error of "
                "its own")
        lead = ("The remaining structure is one row group's" if u.get("single_group")
                else f"{len(fl)} row group{'s' if len(fl) > 1 else ''} stand{'s' if len(fl) == 1 else ''} out")
        s += (f" {lead}: {g['group']} (lines {lines}; Bonferroni p = {g['p_value_bonferroni']:.2g}), as "
              f"{what} would" + ("" if len(fl) == 1 else "; also " + ", ".join(x["group"] for x in fl[1:4])) + ".")
    d = u.get("discrepancy")
    if d:
        h = d.get("held_out")
        if h:
            s += (f" A discrepancy term (Gaussian process) improves the held-out prediction from "
                  f"{h['rms_normalized_without']:.3g} to {h['rms_normalized_with']:.3g} sigma RMS "
                  f"({h['reduction_percent']:+.1f} %).")
        moves = [f"{k} by {v['shift']:+.3g} {v['unit']}" + (f" ({v['shift_in_se']:+.2g} SE)"
                 if v["shift_in_se"] is not None else "") for k, v in d["parameter_shifts"].items()]
        if moves:
            s += " Fitted with it, the physical parameters move: " + "; ".join(moves) + "."
    return s
