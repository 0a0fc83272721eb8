"""Synthetic measured data with a hidden effect: what the diagnosis tests and benchmarks/bench_diagnose.py run on.

Not used by any command. ``hidden_effect_case(effect, rng)`` builds a session (as TOML would parse it) and its
observation rows from a truth computed by an independent, higher-fidelity path: the core PointMass derivative (not
the extended one of effects.py) integrated by DOPRI5 at rtol 1e-10, with the truth's own atmosphere (station air
that differs from what the session is told for air_density), range-layered winds around the drawn mean, earth
rotation from the core model for Coriolis, spin drift from the modified point mass (flight/solvers/mpm.py, spin
decaying by Clp, not the e^(-t/30 s) of the fitted law), per-shot muzzle-velocity and angular jitter, and
measurement noise at the stated sigmas. The rocket factors have no 6-DOF truth yet (issue 3): their truth is the
point-mass rocket proxy itself, integrated by DOPRI5 at tight tolerance, with layered winds.

How each effect changes the truth, and the magnitudes it is drawn from, is the effect's own (``Effect.hide``,
``Effect.magnitudes``, ``Effect.scenario`` in effects.py); this module holds the scenarios and the measuring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import replace as _replace

import numpy as np

from reconstruct.constants import G0
from reconstruct.diagnosis.effects import ANGLE_UNITS, CATALOGUE, ExtendedPointMass, Setup
from reconstruct.flight.integrate import Event, integrate
from reconstruct.flight.solvers.mpm import ModifiedPointMass
from reconstruct.flight.solvers.point_mass import PointMass
from reconstruct.physics import aero
from reconstruct.physics.atmosphere import StandardAtmosphere, StationAtmosphere
from reconstruct.physics.drag import DragCurve, from_table
from reconstruct.physics.motor import Motor
from reconstruct.physics.wind import ConstantWind, LayeredWind
from reconstruct.projectiles.bullets import load, projectile_from_table
from reconstruct.units import GRAIN, INCH

BULLET_EFFECTS = [n for n, e in CATALOGUE.items() if e.scenario != "rocket"]
ROCKET_EFFECTS = [n for n, e in CATALOGUE.items() if e.scenario == "rocket"]

# a .308 175 gr Mach/Cd curve (G7 BC 0.243 expressed as a table) for the cd-table (mass-slip) scenario
CD_308 = [[0.5, 0.1190], [0.8, 0.1213], [0.9, 0.1284], [0.95, 0.1456], [1.0, 0.1860], [1.05, 0.2146],
          [1.1, 0.2226], [1.2, 0.2215], [1.5, 0.2073], [2.0, 0.1833], [2.5, 0.1652], [3.0, 0.1509]]

ROCKET_CD = [[0.0, 0.30], [0.6, 0.30], [0.8, 0.32], [0.95, 0.40], [1.05, 0.48], [1.2, 0.47], [1.5, 0.42],
             [2.0, 0.36], [2.5, 0.31], [3.0, 0.28]]


def _layered_cross(mean, rng, spread=0.2, length=1000.0, vertical=0.0, tail=0.0):
    starts = tuple(float(s) for s in np.arange(0.0, 6.0 * length, length / 4))
    vecs = tuple((tail * (1 + spread * rng.uniform(-1, 1)), vertical * (1 + spread * rng.uniform(-1, 1)),
                  mean * (1 + spread * rng.uniform(-1, 1))) for _ in starts)
    return LayeredWind("range", starts, vecs)


@dataclass
class BulletTruth:
    """How the true flight of a bullet scenario differs from what its session states (Effect.hide sets it)."""

    drag: DragCurve
    pressure: float                  # true station pressure (Pa)
    mv_nominal: float                # what the session states (m/s)
    mv_mean: float                   # true mean muzzle velocity (m/s)
    azimuth_deg: float
    wind: object = None
    latitude: float | None = None    # rad; None = no earth rotation
    spin_lift_factor: float | None = None
    qe_bias: float = 0.0
    az_bias: float = 0.0
    t_offset: float = 0.0
    qe_unit: str = "deg"             # the unit the session writes the elevations in
    qe_factor: float = 1.0           # true unit / written unit
    x_factor: float = 1.0            # board distances: true = written x factor
    mv_unit: str = "m/s"             # the unit the session writes the muzzle velocities in
    mass_unit: str = "gr"
    wind_offset: np.ndarray | None = None   # (shots, 3) a wind of each shot's own (gusts; unlisted_effect_case)
    drag_scale: np.ndarray | None = None    # (shots,) a drag factor of each shot's own (another load)
    temperature_offset: float = 0.0  # K: the true air is this much warmer than the session states

    def set_layered_wind(self, rng, *, tail=0.0, vertical=0.0, cross=0.0):
        self.wind = _layered_cross(cross, rng, tail=tail, vertical=vertical)


@dataclass
class RocketTruth:
    """The true factors of the point-mass rocket proxy (Effect.hide sets them)."""

    thrust_f: float = 1.0
    lift_f: float = 1.0
    drag_k_poly: tuple | None = None     # (k0, k1): K = 1 + k0 + k1 (theta - mean theta)
    lag_length: float = 0.0              # m over which the body (thrust) axis follows the path; 0: along the path


def _hide(hidden, truth, rng, rocket: bool) -> dict:
    values = {}
    for e in hidden:
        eff = CATALOGUE[e]
        if (eff.scenario == "rocket") != rocket:
            raise ValueError(f"no {'rocket ' if rocket else ''}generator for {e!r}")
        values[e] = eff.hide(truth, rng)
    return values


def hidden_effect_case(effect: str | None, rng: np.random.Generator, *, scenario: str | None = None,
                       second: str | None = None, _truth_hook=None) -> dict:
    """A measured-data session with ``effect`` (and optionally ``second``) hidden in it.

    Returns {"session": TOML-like dict, "rows": observation rows, "truth": {...}} where truth holds the effect
    names and their true values in the catalogue's parameterisation (and, for spin drift, the true drift).
    """

    scen = scenario or (CATALOGUE[effect].scenario if effect else "range")
    if scen == "rocket":
        return _rocket_case(effect, rng, second)
    hidden = [e for e in (effect, second) if e]
    truth = {"effects": hidden, "scenario": scen, "values": {}}
    if scen == "range":
        bullet = "litz-308-175-smk-g7"
        proj = load(bullet)
        mv_nom = 790.0
        qes = np.radians(rng.uniform(0.05, 0.35, 5))
        boards = np.arange(100.0, 1001.0, 100.0)
        radar_t = np.arange(0.05, 1.5, 0.1)
        sig_pos = None
        n_shots = 5
    else:  # tracking: .50 BMG, tracking radar
        bullet = "m33-50bmg-ball"
        proj = load(bullet)
        mv_nom = 853.0
        n_shots = 4
        qes = np.radians(rng.uniform(4.5, 6.0, n_shots))
        boards = None
        radar_t = np.arange(0.5, 10.01, 0.5)
        sig_pos = 0.3
    use_cd_table = any(e in CATALOGUE and CATALOGUE[e].needs_cd_table for e in hidden)
    if use_cd_table:
        proj = proj.with_drag(from_table(np.array(CD_308)[:, 0], np.array(CD_308)[:, 1]))
    alt = float(rng.uniform(0, 600))
    T = 288.15 + rng.uniform(-10, 15)
    p = 101325.0 * math.exp(-alt / 8434.0) * (1 + rng.uniform(-0.01, 0.01))
    rh = float(rng.uniform(20, 80))
    told_atm = {"model": "station", "altitude": f"{alt:.1f} m", "pressure": f"{p / 100:.2f} hPa",
                "temperature": f"{T - 273.15:.2f} degC", "humidity": round(rh, 1)}
    tr = BulletTruth(drag=proj.drag, pressure=p, mv_nominal=mv_nom, mv_mean=mv_nom,
                     azimuth_deg=float(rng.uniform(0, 360)), wind=ConstantWind())
    truth["values"] = _hide(hidden, tr, rng, rocket=False)
    if _truth_hook is not None:     # an effect outside the catalogue (unlisted_effect_case) changes the truth
        truth["values"].update(_truth_hook(tr, proj, rng))
    azimuth = tr.azimuth_deg
    atm_true = StationAtmosphere(alt, tr.pressure, T + tr.temperature_offset, rh)
    S = n_shots
    mv_true = tr.mv_mean + rng.normal(0, 3.0, S)          # shot-to-shot spread
    mv_told = mv_true - (tr.mv_mean - mv_nom) + rng.normal(0, 0.3, S)   # chronograph, per shot
    jit_v = rng.normal(0, 0.05e-3, S)
    jit_h = rng.normal(0, 0.05e-3, S)
    model = PointMass(proj.with_drag(tr.drag), atm_true, tr.wind, G0, tr.latitude, math.radians(azimuth),
                      **({} if tr.wind_offset is None else {"wind_offset": tr.wind_offset}),
                      **({} if tr.drag_scale is None else {"drag_scale": tr.drag_scale}))
    rhs = model
    if tr.spin_lift_factor is not None:
        # A truth of higher fidelity than the fitted law: the project's modified point mass (yaw of repose with
        # Mach-dependent CM_alpha and CL_alpha, spin decaying by Clp along the path, yaw drag, Magnus) with McCoy's
        # .308 168 gr coefficient set scaled to this bullet (nondimensional coefficients, Ix = 0.108 m d^2 as for
        # the 168 gr), the bullet's own drag curve, and the drawn magnitude as STANAG's lift factor. The law takes
        # its Mach shape from the same set, so this tests its other approximations (spin decay, V^-1 scaling).
        a168 = aero.mccoy_308_168()
        m, d = proj.mass, proj.diameter
        ix = 0.108 * m * d * d
        scaled = _replace(a168, name=f"{a168.name} scaled to {proj.name}", diameter=d, ix=ix,
                          iy=a168.iy / a168.ix * ix, mass=m)
        rhs = ModifiedPointMass(scaled, m, atm_true, tr.wind, G0, tr.latitude, math.radians(azimuth),
                                lift_factor=tr.spin_lift_factor, drag_curve=tr.drag)
    qe_true = qes * 1.0 + tr.qe_bias + jit_v
    y0 = np.zeros((S, 6))
    az_t = tr.az_bias + jit_h
    y0[:, 3] = mv_true * np.cos(qe_true) * np.cos(az_t)
    y0[:, 4] = mv_true * np.sin(qe_true)
    y0[:, 5] = mv_true * np.cos(qe_true) * np.sin(az_t)
    t_end = 2.8 if scen == "range" else 10.2
    spinning = tr.spin_lift_factor is not None
    y_start = np.column_stack([y0, 2 * math.pi * mv_true / proj.twist]) if spinning else y0  # + spin
    sol = integrate(rhs, 0.0, y_start, t_end, method="dopri5", rtol=1e-10, atol=1e-10, max_step=0.01, record=True)
    rows = []
    if spinning:   # the same shots without the spin term: the true spin drift
        sol0 = integrate(model, 0.0, y0, t_end, method="dopri5", rtol=1e-10, atol=1e-10, max_step=0.01, record=True)
        dz = sol.sample(0, [radar_t[-1]])[0, 2] - sol0.sample(0, [radar_t[-1]])[0, 2]
        truth["values"]["spin_drift"] = {"drift_m": float(dz), "at_t_s": float(radar_t[-1])}
    rows += measure_bullet_rows(sol.sample, sol.trajectory, S, boards, radar_t, sig_pos, tr.t_offset, tr.x_factor,
                                rng)
    doc = bullet_session_doc(f"hidden {'+'.join(hidden) or 'nothing'} ({scen})", tr, qes, mv_told, mv_nom, azimuth,
                             told_atm, proj, None if (use_cd_table or tr.mass_unit != "gr") else bullet)
    truth["qe_true"] = qes.tolist()
    truth["jitter_mean_mrad"] = [float(np.mean(jit_v)) * 1e3, float(np.mean(jit_h)) * 1e3]
    truth["mv_told_error_mean"] = float(np.mean(mv_told - mv_true + (tr.mv_mean - mv_nom)))
    # what the truth flew (benchmarks/independent_sessions.py computes equivalent sizes from it)
    truth["flight"] = {"mv": mv_true.tolist(), "qe": qe_true.tolist(), "az": az_t.tolist(), "azimuth_deg": azimuth,
                       "air": [alt, tr.pressure, T + tr.temperature_offset, rh], "t_end": t_end}
    return {"session": doc, "rows": rows, "truth": truth}


def measure_bullet_rows(sample, trajectory, n_shots, boards, radar_t, sig_pos, t_off, x_factor, rng) -> list:
    """Observation rows of ``n_shots`` true flights (what a range measures, with noise at the stated sigmas).

    ``sample(i, times)`` gives shot i's states (rows x, y, z, vx, vy, vz, ...) at ``times``; ``trajectory(i)`` its
    recorded (ts, ys). Boards at ``boards`` (m, written divided by ``x_factor``; None: none) give drop, drift and
    time of flight; the radar at ``radar_t`` gives the speed and, with ``sig_pos``, the position. ``t_off`` shifts
    every measured time (a clock offset). The truth generators of benchmarks/independent_sessions.py share it."""
    rows = []
    for i in range(n_shots):
        ts, ys = trajectory(i)
        sid = str(i + 1)
        if boards is not None:
            tb = np.interp(boards, ys[:, 0], ts)
            for _ in range(4):
                st = sample(i, tb)
                tb = tb - (st[:, 0] - boards) / st[:, 3]
            st = sample(i, tb)
            for k, X in enumerate(boards):
                sy = 0.005 + 2e-4 * X
                rows.append({"shot": sid, "x_m": X / x_factor, "y_m": st[k, 1] + rng.normal(0, sy),
                             "z_m": st[k, 2] + rng.normal(0, sy), "t_s": tb[k] + t_off + rng.normal(0, 0.001),
                             "at": "x"})
        st = sample(i, radar_t)
        for k, t in enumerate(radar_t):
            v = float(np.linalg.norm(st[k, 3:6]))
            row = {"shot": sid, "t_s": t + t_off, "v_mps": v + rng.normal(0, 0.3 + 1e-3 * v)}
            if sig_pos is not None:
                row.update({"x_m": st[k, 0] + rng.normal(0, sig_pos), "y_m": st[k, 1] + rng.normal(0, sig_pos),
                            "z_m": st[k, 2] + rng.normal(0, sig_pos), "sigma_x_m": sig_pos, "sigma_y_m": sig_pos,
                            "sigma_z_m": sig_pos})
            rows.append(row)
    return rows


def bullet_session_doc(title, tr, qes, mv_told, mv_nom, azimuth, told_atm, proj, bullet=None) -> dict:
    """The session (as TOML would parse it) of a bullet scenario: per-shot elevations and muzzle velocities as
    written (in ``tr``'s units), the told atmosphere, and the bullets_db id ``bullet`` or, when None, the
    projectile inline with the CD_308 table (mass in ``tr.mass_unit``)."""
    shots = []
    for i in range(len(qes)):
        if tr.qe_unit != "deg":   # what the shooter wrote down: the true angles in the wrong unit
            q = qes[i] / ANGLE_UNITS[tr.qe_unit] / tr.qe_factor * 1
        else:
            q = math.degrees(qes[i])
        shots.append({"id": str(i + 1), "quadrant_elevation": f"{q:.5f} {tr.qe_unit}",
                      "muzzle_velocity": f"{mv_told[i]:.2f} {tr.mv_unit}"})
    doc = {"title": title,
           "launch": {"muzzle_velocity": f"{mv_nom:.1f} {tr.mv_unit}", "azimuth": f"{azimuth:.1f} deg"},
           "atmosphere": told_atm, "shots": shots}
    if bullet is None:
        mass = proj.mass / GRAIN
        doc["projectile"] = {"name": proj.name, "mass": f"{mass:.1f} {tr.mass_unit}",
                             "diameter": f"{proj.diameter / INCH:.3f} in", "cd_table": CD_308,
                             "length": f"{proj.length / INCH:.3f} in", "twist": f"{proj.twist / INCH:.2f} in"}
    else:
        doc["bullet"] = bullet
    return doc


def _rocket_case(effect, rng, second=None) -> dict:
    """Seed 000's 122 mm rocket on the point-mass proxy: burn-out radar, tracked positions, impact range."""

    hidden = [e for e in (effect, second) if e]
    truth = {"effects": hidden, "scenario": "rocket", "values": {}}
    proj_doc = {"name": "122 mm cargo rocket (point-mass proxy)", "mass": "70 kg", "diameter": "122 mm",
                "cd_table": ROCKET_CD, "length": "3.3 m"}
    proj = projectile_from_table(proj_doc, source="generator")
    motor = Motor.from_mean(17600.0, 2.3, 20.5, boost_lift_coefficient=0.005)
    elev_deg = np.array([25.0, 25.0, 35.0, 35.0, 45.0, 45.0])
    S = elev_deg.size
    qe = np.radians(elev_deg)
    tr = RocketTruth()
    truth["values"] = _hide(hidden, tr, rng, rocket=True)
    center = float(np.mean(qe))

    st = Setup.neutral(mv=np.full(S, 26.7), qe=qe.copy(), azimuth=np.zeros(S))
    st.thrust_f = np.full(S, tr.thrust_f)
    st.lift_f = np.full(S, tr.lift_f)
    if tr.drag_k_poly:
        st.drag_k = 1 + tr.drag_k_poly[0] + tr.drag_k_poly[1] * (qe - center)
    st.lag_length = np.full(S, tr.lag_length)
    st.thrust_f = st.thrust_f * (1 + rng.normal(0, 0.003, S))
    st.mv = 26.7 + rng.normal(0, 0.3, S)
    wind = _layered_cross(0.0, rng, length=4000.0, tail=0.0)
    model = ExtendedPointMass(proj, StandardAtmosphere(0.0), wind, G0, st, motor)
    y0 = st.initial_state(body_axis=tr.lag_length > 0)
    sol = integrate(model, 0.0, y0, 200.0, method="dopri5", rtol=1e-10, atol=1e-9, max_step=0.05, record=True,
                    events=[Event("ground", lambda t, y, i: y[:, 1], terminal=True, direction=-1)])
    rows = measure_rocket_rows(sol.sample, sol.t, sol.events["ground"].y[:, 0], S, rng)
    shots = [{"id": str(i + 1), "quadrant_elevation": f"{elev_deg[i]:.1f} deg"} for i in range(S)]
    doc = {"title": f"hidden {'+'.join(hidden) or 'nothing'} (rocket proxy)", "projectile": proj_doc,
           "launch": {"muzzle_velocity": "26.7 m/s"}, "atmosphere": {"model": "standard"},
           "motor": {"mean_thrust": "17600 N", "burn_time": "2.3 s", "propellant_mass": "20.5 kg",
                     "boost_lift_coefficient": 0.005},
           "shots": shots}
    return {"session": doc, "rows": rows, "truth": truth}


def measure_rocket_rows(sample, t_ground, x_ground, n_shots, rng) -> list:
    """Observation rows of ``n_shots`` rocket flights: radar speeds in the boost (0.5-2.3 s, the burn-out height
    too), tracked positions every 5 s until 2 s before the ground at ``t_ground[i]``, and the impact range
    ``x_ground[i]``; ``sample(i, times)`` gives shot i's states. Shared with benchmarks/independent_sessions.py."""
    rows = []
    for i in range(n_shots):
        sid = str(i + 1)
        tb = np.array([0.5, 1.0, 1.5, 2.0, 2.3])
        s = sample(i, tb)
        for k, t in enumerate(tb):
            v = float(np.linalg.norm(s[k, 3:6]))
            row = {"shot": sid, "t_s": t, "v_mps": v + rng.normal(0, 1.0), "sigma_v_mps": 1.0}
            if t == 2.3:
                row.update({"y_m": s[k, 1] + rng.normal(0, 2.0), "sigma_y_m": 2.0})
            rows.append(row)
        tt = np.arange(5.0, t_ground[i] - 2.0, 5.0)
        s = sample(i, tt)
        for k, t in enumerate(tt):
            rows.append({"shot": sid, "t_s": t, "x_m": s[k, 0] + rng.normal(0, 10), "y_m": s[k, 1] + rng.normal(0, 10),
                         "sigma_x_m": 10.0, "sigma_y_m": 10.0})
        gx = x_ground[i]
        rows.append({"shot": sid, "x_m": gx + rng.normal(0, 20.0), "y_m": 0.0, "at": "y_desc", "sigma_x_m": 20.0})
    return rows


# ------------------------------------------------------------------------------------------------
# effects NOT in the catalogue (issue 13 item 2): what the diagnosis must call "unexplained structure" (or name
# right, when a catalogue entry fits within its sigma), never a wrong cause with confidence
# ------------------------------------------------------------------------------------------------
UNLISTED_EFFECTS = ("transonic_drag_bump", "gusting_crosswind", "mis_surveyed_board", "radar_range_offset",
                    "different_load_shot")


def _drag_bump(drag: DragCurve, amplitude: float, mach: float, width: float) -> DragCurve:
    from reconstruct.physics.drag import GRID_STEP
    m = np.arange(drag.grid_cd.size) * GRID_STEP
    bump = 1.0 + amplitude * np.exp(-(((m - mach) / width) ** 2))
    return DragCurve(drag.grid_cd * bump, f"{drag.label} with a {amplitude:.0%} bump at Mach {mach:g}",
                     drag.cd_alpha2)


def unlisted_effect_case(kind: str, rng: np.random.Generator) -> dict:
    """A session (as hidden_effect_case returns it) whose truth holds an effect the catalogue does not have.

    - ``transonic_drag_bump``: the .50 BMG tracked to 10 s through Mach 1; the true Cd has a bump of 8-12 %
      (Gaussian, half-width 0.08 Mach) at Mach 1 that the bullet's table lacks;
    - ``gusting_crosswind``: the .308 range; the crosswind gusts, so each of the five shots flies in a crosswind of
      its own, drawn N(0, 2 m/s) (on top of the scenario's calm): no constant crosswind explains it;
    - ``mis_surveyed_board``: the .308 range; one board (300-900 m) stood 3 m farther than the range book says, so
      its rows (every shot) carry x_m 3 m short;
    - ``different_load_shot``: the .308 range; one of the five shots (drawn) is of another load whose drag is 6 %
      higher (its muzzle velocity is still measured);
    - ``radar_range_offset``: the .50 BMG tracked to 10 s by a radar whose range (x_m) reads 4-6 m long (at 2 m
      the offset is a time shift c/v to within the shot-level errors: time_offset takes it up).

    ``truth["unlisted"]`` names the effect and its size; ``truth["effects"]`` is empty (no catalogue effect).
    """
    if kind == "transonic_drag_bump":
        amp = float(rng.uniform(0.08, 0.12))

        def hook(tr, proj, _rng):
            tr.drag = _drag_bump(tr.drag, amp, 1.0, 0.08)
            return {}
        case = hidden_effect_case(None, rng, scenario="tracking", _truth_hook=hook)
        size = {"amplitude": amp, "mach": 1.0, "width": 0.08}
    elif kind == "gusting_crosswind":
        gusts = rng.normal(0.0, 2.0, 5)        # the range scenario's five shots, each in a gust of its own

        def hook(tr, proj, _rng):
            tr.wind_offset = np.column_stack([np.zeros(5), np.zeros(5), gusts])
            return {}
        case = hidden_effect_case(None, rng, scenario="range", _truth_hook=hook)
        size = {"cross_mps_per_shot": gusts.tolist()}
    elif kind == "mis_surveyed_board":
        board = float(rng.choice(np.arange(300.0, 901.0, 100.0)))
        dx = 3.0
        case = hidden_effect_case(None, rng, scenario="range")
        for r in case["rows"]:       # the truth was measured where the board stood; the book says dx nearer
            if r.get("at") == "x" and r["x_m"] == board:
                r["x_m"] = board - dx
        size = {"true_x_m": board, "written_x_m": board - dx}
    elif kind == "radar_range_offset":
        off = float(rng.uniform(4.0, 6.0))
        case = hidden_effect_case(None, rng, scenario="tracking")
        for r in case["rows"]:
            if "sigma_x_m" in r:
                r["x_m"] += off
        size = {"offset_m": off}
    elif kind == "different_load_shot":
        odd = int(rng.integers(0, 5))
        scale = np.ones(5)
        scale[odd] = 1.06

        def hook(tr, proj, _rng):
            tr.drag_scale = scale
            return {}
        case = hidden_effect_case(None, rng, scenario="range", _truth_hook=hook)
        size = {"shot": str(odd + 1), "drag_factor": 1.06}
    else:
        raise ValueError(f"no generator for {kind!r}; known: {', '.join(UNLISTED_EFFECTS)}")
    case["truth"]["unlisted"] = {"effect": kind, **size}
    case["session"]["title"] = f"hidden {kind} (not in the catalogue)"
    return case

