"""What `reconstruct bullets show` reports about one bullet."""

from __future__ import annotations

import numpy as np
from rich.markup import escape

from reconstruct.projectiles import bullets

from reconstruct.physics import drag
from reconstruct.units import FT, GRAIN, INCH
from rich.table import Table

SHOW_MACH = (0.5, 0.8, 0.9, 1.0, 1.1, 1.2, 1.5, 2.0, 2.5, 3.0)


def bullet_details(bullet_id: str) -> dict:
    p = bullets.load(bullet_id, source="command line", field="ID")
    d = bullets.raw(bullet_id)
    info = {
        "id": bullets.resolve_id(bullet_id),
        "name": p.name,
        "calibre": d.get("calibre"),
        "aliases": d.get("aliases", []),
        "mass_kg": p.mass, "mass_gr": p.mass / GRAIN,
        "diameter_m": p.diameter, "diameter_in": p.diameter / INCH,
        "length_m": p.length,
        "twist_m": p.twist,
        "sectional_density_lb_in2": p.sectional_density,
        "drag_function": p.drag_function,
        "bc": p.bc,
        "bc_bands": [{"bc": b.bc, "min_velocity_mps": b.min_velocity, "min_velocity_fps": b.min_velocity / FT,
                      "form_factor": p.sectional_density / b.bc} for b in p.bc_bands],
        "drag": p.drag.label,
        "bc_sigma": getattr(p, "bc_sigma", None),
        "bc_sigma_meaning": "relative standard uncertainty of the BC (drag); `solve` samples it",
        "sources": list(d.get("sources", [])),
        "notes": d.get("notes", ""),
        "file": str(bullets.entry_path(bullet_id)),
    }
    mach = np.array(SHOW_MACH)
    rows = []
    paper = None
    if p.drag_function == "G1" and (p.bc_bands or p.bc):
        paper = bullets.load(bullet_id, bc_conversion="seed002")
    for m in mach:
        row = {"mach": float(m), "cd": float(p.drag.cd(m)), "i7": float(drag.g7_form_factor(p.drag, m)),
               "i1": float(p.drag.form_factor("G1", m))}
        if paper is not None:
            row["cd_seed002_mode"] = float(paper.drag.cd(m))
        rows.append(row)
    info["cd_vs_mach"] = rows
    info["average_cd_mach_0_4"] = p.drag.average_cd(4.0)
    if paper is not None:
        info["average_cd_mach_0_4_seed002_mode"] = paper.drag.average_cd(4.0)
        diff = (paper.drag.average_cd(4.0) / p.drag.average_cd(4.0) - 1) * 100
        info["seed002_comment"] = (
            f"Seed 002 applies these {p.drag_function} BCs to the G7 table. Read correctly against G1, the "
            f"average Cd over Mach 0-4 is {p.drag.average_cd(4.0):.4f}; the paper's reading gives "
            f"{paper.drag.average_cd(4.0):.4f} ({diff:+.0f} %). The G7 form factor of the correct curve is not "
            f"constant: i7 = {rows[0]['i7']:.3f} at Mach {rows[0]['mach']:g} and {rows[-3]['i7']:.3f} at Mach "
            f"{rows[-3]['mach']:g}.")
    return bullets.tidy(info)


def print_details(info: dict, console) -> None:
    console.print(f"[bold]{escape(info['name'])}[/]  ({escape(info['id'])}; {escape(str(info['calibre']))}; "
                  f"aliases {escape(', '.join(info['aliases'])) or '—'})")
    console.print(f"file {escape(info['file'])}", highlight=False)
    console.print(f"mass {info['mass_gr']:.1f} gr ({info['mass_kg'] * 1000:.3f} g), diameter {info['diameter_in']:.3f} in, "
                  f"sectional density {info['sectional_density_lb_in2']:.4f} lb/in²")
    if info["length_m"]:
        console.print(f"length {info['length_m'] / INCH:.3f} in")
    if info["twist_m"]:
        console.print(f"usual twist 1:{abs(info['twist_m']) / INCH:.1f} in ({'right' if info['twist_m'] > 0 else 'left'}-hand)")
    if info["bc_bands"]:
        t = Table(title=f"BC bands ({info['drag_function']})")
        for c in ("from (ft/s)", "BC (lb/in²)", f"form factor i ({info['drag_function']})"):
            t.add_column(c, justify="right")
        for b in info["bc_bands"]:
            t.add_row(f"{b['min_velocity_fps']:.0f}", f"{b['bc']:.3f}", f"{b['form_factor']:.4f}")
        console.print(t)
    elif info["bc"]:
        console.print(f"BC {info['bc']:.3f} lb/in² ({info['drag_function']})")
    if info["bc_sigma"] is None:
        console.print("BC uncertainty (bc_sigma): not stated — a solve takes the drag as exact")
    else:
        console.print(f"BC uncertainty (bc_sigma): {100 * info['bc_sigma']:.1f} % relative, one standard deviation "
                      "(sampled by `solve`)")
    t = Table(title=f"Cd and form factors against Mach — {info['drag']}")
    cols = ["Mach", "Cd", "i7 (vs G7)", "i1 (vs G1)"]
    if "cd_seed002_mode" in info["cd_vs_mach"][0]:
        cols.append("Cd, seed 002 reading")
    for c in cols:
        t.add_column(c, justify="right")
    for r in info["cd_vs_mach"]:
        vals = [f"{r['mach']:.2f}", f"{r['cd']:.4f}", f"{r['i7']:.4f}", f"{r['i1']:.4f}"]
        if "cd_seed002_mode" in r:
            vals.append(f"{r['cd_seed002_mode']:.4f}")
        t.add_row(*vals)
    console.print(t)
    console.print(f"average Cd over Mach 0–4 (seed 002 Table 3 quantity): {info['average_cd_mach_0_4']:.4f}")
    if "seed002_comment" in info:
        console.print(info["seed002_comment"])
    console.print("[bold]Sources[/]")
    for j, s in enumerate(info["sources"], 1):
        console.print(f"[{j}] {escape(str(s.get('what', '')))}", highlight=False)
        for key in ("citation", "author", "title", "year", "report", "doi", "url", "notes"):
            if s.get(key):
                console.print(f"    {key}: {escape(str(s[key]))}", highlight=False)
    if info["notes"]:
        console.print(f"notes: {escape(str(info['notes']))}", highlight=False)
