"""The diagnosis as a Markdown report in plain words, with the numbers and a terminal-friendly plot."""

from __future__ import annotations

import numpy as np

from reconstruct.diagnosis.diagnose import p_text
from reconstruct.inputs.observations import COLUMN_OF, QUANTITIES, UNIT_OF


def ascii_plot(xs, series: dict, *, width: int = 64, height: int = 14, xlabel: str = "", ylabel: str = "") -> str:
    """Scatter plot in characters: series name -> (marker, y values); a zero line; axis labels with the ranges."""
    xs = np.asarray(xs, float)
    ys_all = np.concatenate([np.asarray(v, float) for _, v in series.values()] + [np.zeros(1)])
    ok = np.isfinite(ys_all)
    if not ok.any() or not np.isfinite(xs).any():
        return "(nothing to plot)"
    lo, hi = float(np.min(ys_all[ok])), float(np.max(ys_all[ok]))
    if hi - lo < 1e-12:
        hi, lo = hi + 1, lo - 1
    x0, x1 = float(np.nanmin(xs)), float(np.nanmax(xs))
    if x1 - x0 < 1e-12:
        x1 = x0 + 1
    grid = [[" "] * width for _ in range(height)]
    zr = int(round((hi - 0) / (hi - lo) * (height - 1)))
    if 0 <= zr < height:
        grid[zr] = ["·"] * width
    for marker, ys in series.values():
        for x, y in zip(xs, np.asarray(ys, float), strict=True):
            if not (np.isfinite(x) and np.isfinite(y)):
                continue
            c = int(round((x - x0) / (x1 - x0) * (width - 1)))
            r = int(round((hi - y) / (hi - lo) * (height - 1)))
            grid[r][c] = marker
    lines = [f"{ylabel}"]
    for i, row in enumerate(grid):
        lab = f"{hi:+9.3g} |" if i == 0 else (f"{lo:+9.3g} |" if i == height - 1 else " " * 10 + "|")
        lines.append(lab + "".join(row))
    lines.append(" " * 10 + "+" + "-" * width)
    lines.append(" " * 11 + f"{x0:<10.4g}{xlabel:^{max(width - 20, 1)}}{x1:>10.4g}")
    lines.append("   " + "   ".join(f"{m} {name}" for name, (m, _) in series.items()))
    return "\n".join(lines)


def residual_plots(result) -> list[tuple[str, str]]:
    """(title, plot) per observed quantity of a Diagnosis: residual (observed - model) against range or time,
    nominal and extended."""
    ev = result.evaluator
    P0, P1 = result.predictions
    obs = ev.obs
    r, q = obs.residual_index()
    out = []
    for j, name in enumerate(QUANTITIES):
        m = q == j
        if not m.any():
            continue
        rows = r[m]
        x = np.where(np.isfinite(obs.values[rows, 1]), obs.values[rows, 1], P0[rows, 1])
        xlabel = "downrange distance (m)"
        if not np.isfinite(x).any() or np.nanmax(x) <= 0:
            x = np.where(np.isfinite(obs.values[rows, 0]), obs.values[rows, 0], P0[rows, 0])
            xlabel = "time (s)"
        e0 = obs.values[rows, j] - P0[rows, j]
        e1 = obs.values[rows, j] - P1[rows, j]
        series = {"nominal": ("x", e0)}
        if result.selected:
            series["extended"] = ("o", e1)
        out.append((f"{COLUMN_OF[name]} residual (observed − model, {UNIT_OF[name]})",
                    ascii_plot(x, series, xlabel=xlabel, ylabel=f"{COLUMN_OF[name]} residual ({UNIT_OF[name]})")))
    return out


def _f(v, spec=".3g"):
    return "—" if v is None else format(v, spec)


def _self_judgement(result: dict) -> list[str]:
    """How the rows were placed, whether the best model explains the data, and what stands out."""
    L = []
    fq = result.get("fit_quality")
    if fq:
        L += ["## Does the best model explain the data?", "",
              f"Verdict: **{result.get('verdict', '')}**. Best model: χ² = {fq['chi2']:.4g} for {fq['dof']} degrees of "
              f"freedom, χ²/dof = {fq['chi2_per_dof']:.4g}, {p_text(fq['p_value'])} ({fq['rule']}): "
              + ("explained within the stated sigmas." if fq["explained"] else "**not explained**."), ""]
    st = result.get("numerics")
    if st:
        L += [f"Numerics: RK4 step {st['integration_step_s']:g} s "
              f"({'stated in the session' if st['stated_in_session'] else 'automatic'}"
              + (f", refined from {st['refined_from_s']:g} s" if st.get("refined_from_s") else "")
              + f"); halving it moves the model by {st['half_step_change_sigma']:.2g} sigma at most "
              f"(tolerance {st['tolerance_sigma']:g}).", ""]
    pl = result.get("placement")
    if pl:
        L += ["### Placement of the observations on the path", "",
              "| shot | placed by | rows | decided by |", "|---|---|---|---|"]
        for sid, groups in pl.items():
            for g in groups:
                L.append(f"| {sid} | {g['at']} | {g['rows']} | {g['decided_by']} |")
        L.append("")
    if result.get("outliers"):
        L += ["### Outlying values after the best fit", "",
              f"|standardized residual| > {result['outliers'][0]['limit']:.3g} (5 × max(1, 1.4826 × median |z|)).", "",
              "| file | line | shot | quantity | residual | standardized |", "|---|---|---|---|---|---|"]
        for o in result["outliers"][:30]:
            L.append(f"| {o['file']} | {o['line']} | {o['shot']} | {o['quantity']} | {o['residual']:+.4g} {o['unit']} | "
                     f"{o['standardized']:+.3g} |")
        if len(result["outliers"]) > 30:
            L.append(f"| … | {len(result['outliers']) - 30} more | | | | |")
        L.append("")
    for key, title in (("excluded_rows", "Rows excluded (the model cannot place them)"),
                       ("unreached_rows", "Rows the best model's path does not reach")):
        if result.get(key):
            L += [f"### {title}", ""] + [f"- {u['text']}" for u in result[key][:30]] + [""]
    if result.get("duplicates"):
        d = result["duplicates"]
        L += ["### Duplicated rows", "",
              f"{len(d)} rows repeat earlier rows exactly: " + ", ".join(f"line {x['line']} = {x['same_as_line']}"
                                                                        for x in d[:20])
              + (", …" if len(d) > 20 else "") + ". If they are the same measurements entered twice, n is inflated "
              "and the standard errors are understated.", ""]
    return L


def _unexplained_section(u: dict) -> list[str]:
    """Structure left after the best model (diagnosis/unexplained.py), in words and per quantity."""
    if not u:
        return []
    L = ["## Does structure remain?", "", u["text"], "", f"Residuals: {u['residuals']}; {u['correction']}.", "",
         "| quantity | n | ordered by | runs p | Ljung-Box Q (lags) | p | remains | size (RMS / peak) | growth |",
         "|---|---|---|---|---|---|---|---|---|"]
    for col, i in u["per_quantity"].items():
        size = (f"{_f(i['size_rms'])} / {_f(i['size_peak'])} {i['unit']}" if "size_rms" in i else "—")
        L.append(f"| {col} | {i['n']} | {i['ordered_by']} | {i['runs']['p_value']:.2g} | "
                 f"{i['ljung_box']['statistic']:.1f} ({i['ljung_box']['lags']}) | {i['ljung_box']['p_value']:.2g} | "
                 f"{'yes' if i['remains'] else 'no'} | {size} | {i.get('growth', '—')} |")
    L.append("")
    for g in u.get("flagged_rows", []):
        L.append(f"- flagged {g['group']} (Bonferroni p = {g['p_value_bonferroni']:.2g}): lines "
                 + ", ".join(str(r["line"]) for r in g["rows"][:30]) + (", …" if len(g["rows"]) > 30 else ""))
    if u.get("flagged_rows"):
        L.append("")
    d = u.get("discrepancy")
    if d:
        L += [f"Discrepancy term: {d['method']}.", ""]
        h = d.get("held_out")
        if h:
            L += [f"Held out ({h['method']}): {_f(h['rms_normalized_without'])} → {_f(h['rms_normalized_with'])} "
                  f"sigma RMS ({_f(h['reduction_percent'], '+.1f')} %).", ""]
        if d["parameter_shifts"]:
            L += ["| parameter | without | with | shift (SE) |", "|---|---|---|---|"]
            for k, v in d["parameter_shifts"].items():
                L.append(f"| {k} | {_f(v['without'], '.4g')} {v['unit']} | {_f(v['with'], '.4g')} {v['unit']} | "
                         f"{_f(v['shift_in_se'], '+.2g')} |")
            L.append("")
    return L


def _stability_section(st: dict) -> list[str]:
    if not st:
        return []
    if not st.get("B"):
        return ["## Stability of the selection", "", st.get("note", ""), ""]
    L = ["## Stability of the selection", "", st["text"], "", "| selection | resamples |", "|---|---|"]
    for k, v in st["selections"].items():
        L.append(f"| {k} | {v} of {st['B']} |")
    L += ["", f"Method: {st['method']} ({st['elapsed_s']:.1f} s).", ""]
    return L


def markdown(diagnosis) -> str:
    """The report of a Diagnosis (reconstruct.diagnosis.diagnose)."""
    result = diagnosis.to_json()
    s = result["session"]
    nom = result["nominal"]
    L = [f"# Diagnosis: {s['title']}", "",
         f"Session `{s.get('source')}`: {s['shots']} shots, {s['observations']} observation rows, {s['values']} "
         f"measured values; model: {s['model']} (RK4, step {s['integration_step_s'] * 1e3:.1f} ms).", "",
         "## Finding", "", result["conclusion"], ""]
    L += _self_judgement(result)
    L += ["## What the nominal model gets wrong", "",
          f"χ² = {nom['chi2']:.1f} for n = {nom['n']} values (χ²/n = {nom['chi2_per_dof']:.2f}; about 1 if the model "
          "explains the data within the stated sigmas).", "",
          "| quantity | RMS residual | bias | trend per 100 m | growth law |", "|---|---|---|---|---|"]
    for col, info in nom["pattern"].items():
        if col == "vertical_vs_lateral":
            continue
        L.append(f"| {col} | {_f(info['rms'])} {info['unit']} | {info['bias']:+.3g} ± {info['bias_sigma']:.2g} | "
                 f"{_f(info.get('slope_per_range', None) and info['slope_per_range'] * 100, '+.3g')} | "
                 f"{'range^%.2f' % info['growth_exponent_vs_range'] if 'growth_exponent_vs_range' in info else '—'} |")
    L.append("")
    for line in nom.get("pattern_text", []):
        L.append(f"- {line}")
    L.append("")
    L += ["### Per shot", "", "| shot | " + " | ".join(sorted({k for v in nom["per_shot"].values() for k in v})) + " |"]
    keys = sorted({k for v in nom["per_shot"].values() for k in v})
    L.append("|---|" + "---|" * len(keys))
    for sid, v in nom["per_shot"].items():
        L.append(f"| {sid} | " + " | ".join(_f(v.get(k)) for k in keys) + " |")
    L.append("")
    L += ["## Candidate causes", "",
          f"Each effect of the catalogue was fitted (least squares weighted by the sigmas, with each shot's own "
          f"muzzle-velocity and angle errors in the covariance). Evidence = BIC decrease against the model of that "
          f"round; an effect is accepted at ≥ {result['threshold_delta_bic']:g}.", "",
          "| round | effect | evidence (ΔBIC) | χ² | fitted | refined |", "|---|---|---|---|---|---|"]
    for c in result["candidates"]:
        if c["delta_bic"] < -50 and not c["refined"]:
            continue
        par = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in c["parameters"].items()
                        if k != "target")
        L.append(f"| {c['round']} | {c['effect']} | {c['delta_bic']:+.1f} | {c['chi2']:.1f} | {par} | "
                 f"{'yes' if c['refined'] else 'linearised'} |")
    L.append("")
    if result["not_applicable"]:
        L.append("Not applicable here: " + "; ".join(f"{k} ({v})" for k, v in result["not_applicable"].items()) + ".")
        L.append("")
    conf = result.get("confounded") or []
    if result["indistinguishable"] or conf:
        L += ["## What these data cannot tell apart", ""]
        for g in result["indistinguishable"]:
            L.append(f"- {', '.join(g['effects'])}: {g['separate_by']}")
        for c in conf:
            L.append(f"- {' and '.join(c['effects'])}, both selected, are confounded (partial correlation "
                     f"{c['correlation']:.3f}; each standard error {c['se_inflation']:.1f}x its own alone): the "
                     f"data fix what they do together, not the share of each. {c['separate_by']}")
        L.append("")
    g = result["gain"]
    L += ["## Gain of the extended model", "",
          "| | nominal | extended | reduction |", "|---|---|---|---|"]
    for label, blk in (("in-sample", g.get("in_sample", {})), ("held out (leave one shot out)", g.get("held_out", {}))):
        if "rms_normalized_nominal" in blk:
            L.append(f"| {label}: RMS in sigmas | {_f(blk['rms_normalized_nominal'])} | "
                     f"{_f(blk['rms_normalized_extended'])} | {_f(blk.get('reduction_percent'), '.1f')} % |")
            for col, v in blk.get("per_quantity", {}).items():
                L.append(f"| {label}: {col} RMS | {_f(v['rms_nominal'])} | {_f(v['rms_extended'])} | "
                         f"{_f(v['reduction_percent'], '.1f')} % |")
        elif "note" in blk:
            L.append(f"| {label} | {blk['note']} | | |")
    L.append("")
    L += _unexplained_section(result.get("unexplained") or {})
    L += _stability_section(result.get("selection_stability") or {})
    plots = residual_plots(diagnosis)
    if plots:
        L += ["## Residuals", "", "`x` nominal model, `o` extended model.", ""]
        for title, p in plots:
            L += [f"### {title}", "", "```", p, "```", ""]
    prov = result.get("provenance")
    if prov:
        L += ["## Provenance", "", "```"]
        for k, v in prov.items():
            L.append(f"{k}: {v}")
        L += ["```", ""]
    return "\n".join(L)
