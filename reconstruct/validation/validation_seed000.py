"""Seed 000 (122 mm cargo rocket, fitting factors) against this project, for `reconstruct validate`.

Rows: Table 4 "Sim." burn-out velocity (reproduced within 3 % with the Table 1 motor and our ESTIMATED
aerodynamics), burn-out altitude and separation range (not reproducible without the paper's DATCOM deck and
its measured thrust curve, shown with the size of the miss), Table 6 from Table 5 (theta in rad), and our
own fitting factors fitted to Table 4 "Exp." beside the paper's Table 5.
"""

from __future__ import annotations

import numpy as np

from reconstruct.validation.group import NOT_COMPARED, Group
from reconstruct.physics.atmosphere import StandardAtmosphere
from reconstruct.firing.fitting_factors import TABLE4, TABLE5, TABLE6, FACTOR_NAMES, find_theta_unit, seed000_comparison, table6_from_table5
from reconstruct.projectiles.bullets import seed000_rocket
from reconstruct.flight.solvers.six_dof import Environment, run_rocket_batch


def group_seed000():
    g = Group("seed000", "122 mm cargo rocket: burn-out (Table 4), fitting factors (Tables 5, 6)",
              ["Table 1 mass properties, mean thrust 17 600 N constant over 2.3 s from the launcher exit (Figure 2's "
               "measured curve is not in the text), V0 = 26.7 m/s, p0 = 36 rad/s, US Standard Atmosphere, no wind",
               "aerodynamics: our engineering estimate (bullets_db/rocket-122mm-cargo.toml), NOT the paper's Missile "
               "DATCOM deck, which is not published",
               "separation (time fuse): fuse time = when our nominal model reaches the paper's Sim. separation range; "
               "K is fitted so the fitted model reaches the Exp. range at that time"],
              "burn-out velocity 3 %; Table 6 coefficients 0.1 % (the paper rounds Table 5)")
    rk = seed000_rocket()
    env = Environment.from_shot_parts(StandardAtmosphere(), None, z_span=(-1000.0, 40000.0), dz=5.0)
    th = np.array(list(TABLE4))
    T4 = np.array(list(TABLE4.values()))
    res = run_rocket_batch(rk, env, np.radians(th), heights=[("up2350", 2350.0, 1), ("down2350", 2350.0, -1)])
    vbo = np.linalg.norm(res["burnout"][:, 3:6], axis=1)
    for i, t in enumerate(th):
        g.add(f"{t:g} deg: burn-out velocity (Sim.)", T4[i, 0], float(vbo[i]), "m/s", rel_tol=0.03)
    for i, t in enumerate(th):
        g.add(f"{t:g} deg: burn-out altitude (Sim.)", T4[i, 2], float(res["burnout"][i, 1]), "m", rel_tol=0.03,
              note="needs the measured thrust curve (Figure 2) and DATCOM deck: the paper's altitudes imply a burn "
                   "path of >= 800-850 m, a constant 17.6 kN burn from 26.7 m/s covers ~700-780 m")
    branch = {45.6: ("down2350", "descending"), 25.3: (None, None), 28.7: ("up2350", "ascending")}
    for i, t in enumerate(th):
        key, word = branch[float(t)]
        ours = float(res[key][i, 0]) if key and np.isfinite(res[key][i, 0]) else None
        note = (f"paper's fuse times not given; ours = range where our path crosses 2350 m {word}" if ours is not None
                else f"paper's fuse time not given; our apex ({res['apex'][i, 1]:.0f} m) is below the stated 2350 m")
        g.add(f"{t:g} deg: range at separation (Sim.)", T4[i, 4], ours, "m", rel_tol=0.03, note=note)
    q = table6_from_table5("rad")
    for name in FACTOR_NAMES:
        for j in range(3):
            ours = (q[name].a0, q[name].a1, q[name].a2)[j]
            g.add(f"Table 6 {name} a{j} (theta in rad)", TABLE6[name][j], ours, "", rel_tol=1e-3)
    unit = find_theta_unit()
    g.notes.append("Table 6 is the quadratic through Table 5 with theta in RADIANS (worst coefficient difference "
                   + ", ".join(f"{u}: {100 * v:.3g} %" for u, v in unit["worst_rel_diff"].items()) + ")")
    cmp = seed000_comparison(rk, env)
    fit = cmp["fit"]
    for i, t in enumerate(th):
        for name, j in zip(FACTOR_NAMES, range(3), strict=True):
            g.add(f"{t:g} deg: {name} fitted to Exp. (paper Table 5 | ours)", TABLE5[float(t)][j], float(fit[name][i]), "",
                  note="ours absorb OUR estimated aerodynamics, the paper's absorb its DATCOM deck: side by side, not "
                       "expected to agree", status=NOT_COMPARED)
    for i, t in enumerate(th):
        g.add(f"{t:g} deg: burn-out velocity, fitted model vs Exp.", T4[i, 1], float(fit["v_bo"][i]), "m/s", abs_tol=0.1)
        g.add(f"{t:g} deg: burn-out altitude, fitted model vs Exp.", T4[i, 3], float(fit["z_bo"][i]), "m", abs_tol=1.0,
              note="" if fit["converged_z"][i] else "out of reach of F_l (bounded 0..100): see notes")
        g.add(f"{t:g} deg: separation range, fitted model vs Exp.", T4[i, 5], float(fit["r_sep"][i]), "m", abs_tol=5.0)
    for name, qq in cmp["ours_quadratic"].items():
        g.notes.append(f"our {name}(theta rad) = {qq.a0:.6g} + {qq.a1:.6g} theta + {qq.a2:.6g} theta^2 "
                       f"(paper: {TABLE6[name][0]:g} + {TABLE6[name][1]:g} theta + {TABLE6[name][2]:g} theta^2)")
    g.notes.append("fuse times used (s): " + ", ".join(f"{t:g} deg {f:.2f}" for t, f in zip(th, cmp["fuse_time_s"], strict=True)))
    g.notes.extend(fit["notes"])
    g.notes.append("F_l acts on the boost-phase normal force only; with no wind the axis barely leaves the path, so "
                   "burn-out altitude moves ~0.25 m per unit F_l: the altitude shortfall comes from the burn path "
                   "length (thrust curve), which no lift factor can supply")
    return g


if __name__ == "__main__":  # pragma: no cover
    from rich.console import Console  # only for running this module as a script
    from reconstruct.validation.group import print_results
    print_results([group_seed000()], Console())
