"""The report of a scene with several bullet paths (reconstruct.inverse.origins): each path's answer in brief, then
which paths came from one position, how sure that is, how it moves with the prior, and the joint region."""

from __future__ import annotations

def _pos(p) -> str:
    return f"E {p[0]:.2f} m, N {p[1]:.2f} m" + (f", U {p[2]:.2f} m" if len(p) > 2 else "")


def _p(x) -> str:
    return "—" if x is None else (f"{x:.3f}" if x >= 0.001 else "< 0.001")


def hypotheses_table(origin: dict) -> list[str]:
    """The groupings with their Bayes factors and probabilities, and how they move with the prior's area (Markdown
    rows): the report and the recording's origin panel show this one table."""
    L = ["| grouping of the paths into shooter positions | log10 Bayes factor vs. independent | probability | "
         "with the admissible area ×0.25 | ×4 |", "|---|---|---|---|---|"]
    for h in origin["hypotheses"]:
        g = "; ".join(" + ".join(x) for x in h["groups"])
        bf = h["log10_bayes_factor_vs_independent"]
        ps = h["prior_sensitivity"]
        L.append(f"| {g} | {'—' if bf is None else f'{bf:.2f}'} | {_p(h['posterior_probability'])} | "
                 f"{_p(ps.get('area_x0.25'))} | {_p(ps.get('area_x4'))} |")
    return L


def joint_region_lines(origin: dict) -> list[str]:
    """One sentence per joint region of the best grouping: where, how large, and how much smaller than each path's."""
    L = []
    for jr in origin.get("joint_regions", []):
        ratios = ", ".join(f"{k}: {v:.2f}" for k, v in jr["area_ratio_to_path"].items() if v is not None)
        L.append(f"Joint position of {' + '.join(jr['paths'])}: around {_pos(jr['position_m'])}; 95 % region "
                 f"{jr['region']['area_m2']:.1f} m² in {len(jr['region']['parts'])} part(s), 50 % region "
                 f"{jr['region_50']['area_m2']:.1f} m² — its area over each path's own 95 % region: {ratios}.")
    return L


def _figures_section(links: dict[str, str]) -> list[str]:
    L = ["## Figures", "",
         "Drawn to scale from the solutions above: each path's evidence items, a few of its candidate paths and its "
         "95 % and 50 % regions in its own colour, each joint region of the most probable grouping as a thick black "
         "outline (95 %; 50 % dashed), the obstacles and the area every path's region limits admit."]
    png, svg = links.get("plan.png"), links.get("plan.svg")
    if png or svg:
        L += ["", f"![Plan view]({png or svg})"]
        if png and svg:
            L += ["", f"Plan view: [PNG]({png}), [SVG]({svg})."]
    return L


def scene_markdown(scene, provenance: dict, figures: dict[str, str] | None = None) -> str:
    """The report. ``figures``: figure file name (figures.SCENE_FIGURE_FILES) -> its link relative to the report."""
    s = scene.summary
    case = scene.case
    o = s["origin"]
    L = [f"# Shooting reconstruction: {case.title}", "", f"Case `{case.id}` ({case.source}). {case.description}".rstrip(),
         "", "## Question",
         f"The scene holds {len(s['paths'])} bullet paths. Where was the muzzle for each shot, and did the shots come "
         "from one position, from several, or each from its own?", "", "## Result", ""]
    L.append(f"**{o.get('verdict', '')}.**")
    L.append("")
    if o.get("hypotheses"):
        L += hypotheses_table(o) + [""]
        L.append(f"Prior: the shooter positions are {o['prior']['meaning']}; {o['prior']['groupings_prior']}. A Bayes "
                 "factor for a shared position grows in proportion to the admissible area (the prior's spread): the "
                 "last two columns show the probabilities had that area been four times smaller or larger.")
        L.append("")
        for line in joint_region_lines(o):
            L += [line, ""]
        bad = [f["id"] for f in o.get("path_fit", []) if not f["fits_others"]]
        if bad and any(len(g) > 1 for g in o["best"]["groups"]):
            L.append(f"Path(s) {', '.join(bad)} fit no other path's position (probability of sharing one below 5 %).")
            L.append("")
    L.append("## Each path on its own")
    L.append("")
    for ps in s["paths"]:
        pid = ps["path"]
        if ps["status"] != "ok":
            L.append(f"- **{pid}**: contradiction — " + "; ".join(ps["contradiction"]["reasons"]))
            continue
        sh = ps["shooter"]
        rr = sh["intervals"]["range_m"]["95"]
        L.append(f"- **{pid}** ({ps['projectile']['name']}): around {_pos(sh['position_m'])}, range "
                 f"{sh['range_m']:.1f} m (95 %: {rr[0]:.1f}–{rr[1]:.1f} m); 95 % region {sh['region']['area_m2']:.1f} m²")
    L.append("")
    if figures:
        L += _figures_section(figures) + [""]
    L.append("## Method and limits")
    L.append("")
    L.append("Each path is solved on its own (the one-path method of the report of a single path: docs/solve.md). Its "
             "posterior density of the plan position is a kernel estimate from its weighted solutions; the evidence "
             "for a group of paths sharing one position is the integral of the product of their densities over the "
             "scene prior (Monte Carlo over the pooled solutions), each shot keeping its own elevation, azimuth and "
             "muzzle height. A shooter who moved between shots is not modelled: such shots count as separate "
             "positions, or share one only if the movement was small against the regions.")
    L.append("")
    L.append("## Assumptions (each path)")
    for a in scene.paths[0].summary["assumptions"]:
        L.append(f"- {a}")
    L.append("")
    L.append("## Provenance")
    L.append("")
    L.append(f"reconstruct {provenance.get('version')}, seed {provenance.get('seed')}, command "
             f"`{provenance.get('command')}`, {provenance.get('time_utc')}.")
    for path, h in (provenance.get("inputs_sha256") or {}).items():
        L.append(f"- `{path}`: sha256 `{h}`")
    return "\n".join(L) + "\n"
