"""Hidden-effect sessions whose truth is NOT the fitted model (issue 13 item 1): what bench_hidden_independent.py and
tests/test_diagnose_independent.py diagnose.

``independent_case(effect, rng)`` returns what ``reconstruct.diagnosis.synthetic.hidden_effect_case`` returns
({"session", "rows", "truth"}), the session as TOML would parse it and the observation rows measured by synthetic's
own measuring (``measure_bullet_rows``, ``measure_rocket_rows``: the same boards, radar times and noise), from a
truth of another model family:

- ``sixdof-mccoy``, ``sixdof-m80`` (spin_drift): the 6-DOF rigid body (flight/solvers/six_dof.py, its numba RK4
  engine at 25 steps per fast-mode cycle) with McCoy's 168 gr set or the BRL MR 1833 M80 spark-range set (the
  bullets_db entries ``mccoy-308-168-m852-6dof`` / ``m80-762x51-147-ball-6dof``; the session states that entry, whose
  point-mass drag is the set's CD0). Spin drift, yaw drag, lift, Magnus, spin decay by Clp and the aerodynamic jump
  of a per-shot muzzle yaw rate (0-12 rad/s, random direction: a first maximum yaw up to about 1 deg) are whatever
  the rigid body does; nothing is the fitted law. Tracked by a radar (positions at 0.1 m, speeds) to 1.4 s
  (McCoy's set: its bullet is dynamically unstable below Mach 1, yaw grows to tens of degrees after 2 s) or 4 s
  (M80). Equivalent size: the 6-DOF's mean lateral departure from the point mass with the same CD0 and the same
  launch, at the last tracked time (``truth["values"]["spin_drift"]["drift_m"]``), compared with the fitted law's
  drift there.
- ``rocket6dof`` (thrust_factor, lift_factor, drag_factor_vs_elevation; boost_attitude_lag: the 6-DOF with its
  factors 1, whose body lags its path as in every rocket truth, named only): the 122 mm rocket of bullets_db
  (``rocket-122mm-cargo``: motor, power-on/-off axial force, normal force, centre of pressure, damping, mass and
  inertia burning down) on the rocket 6-DOF (``run_rocket_batch``), its fitting factors F_b, F_l, K as the hidden
  effect; the session states what a user would give the point-mass rocket proxy for that rocket (its power-off
  Cd, the motor's mean thrust, burn time and propellant, boost_lift_coefficient 0.005 as synthetic does).
  Equivalent sizes: thrust fraction F_b - 1 (thrust is thrust in both models), K's k0, k1 as drawn (both models
  scale the coast drag); F_l has no equivalent (the 6-DOF scales a normal force of the angle of attack, the proxy a
  lift law of its own): named only. F_l is drawn 4-10 (in calm air the boost has little angle of attack: F_l = 5
  moves the burn-out height 1.5 m and the range 46 m at 25 deg).
- ``drag-table`` (drag_scale, drag_mach_shape, air_density), on synthetic's .308 range (G7 BC stated):
  drag_scale: the true Cd is the stated curve shifted in Mach (dM drawn +-0.1) and scaled; equivalent = the
  constant factor that gives the fitted model the truth's mean speed at the last radar time.
  drag_mach_shape: the true Cd is ANOTHER standard table's shape (G1, G2, GS or RA4, drawn) with a form factor
  that matches the stated curve on average over the flown Mach band; equivalent = the least-squares slope per Mach
  of true / stated Cd over the Mach numbers of the flight (the tables also curve, which the law cannot).
  air_density: the true air is 8-25 K warmer or colder than stated and its pressure is set so the density differs
  by the drawn fraction: the speed of sound (the Mach numbers of the drag curve) changes as well, which a density
  factor does not model; equivalent = the true density ratio - 1 at the muzzle.
- ``layered-wind`` (crosswind, range_wind, vertical_wind): a range-layered wind with shear (linear from
  (1 - s) to (1 + s) times the mean over 1 km, s drawn 0.2-0.6), layers of +-25 % every 125 m, and a gust of each
  shot's own (N(0, 0.15 |mean|)); equivalent = the constant wind that gives the fitted model the truth's mean
  deflection (cross: z, vertical: y) or mean speed (range wind) at the last radar time.
- ``other-base`` (the remaining bullet effects: muzzle velocity offset, angle biases, clock offset, unit slips,
  Coriolis): the catalogue's own hiding on a base flight that is not the stated one: the true Cd shifted in Mach by
  dM drawn +-0.02 (a drag description from another source) in calm but turbulent air (layers +-0.3 m/s on each
  axis every 250 m); equivalent = the catalogue value (a drag effect found as well is present in the truth).
- nulls (``null_case``): nothing from the catalogue hidden: the .308 range and the .50 BMG track in the calm,
  turbulent air above (the stated drag), and the rocket 6-DOF with F_b = F_l = K = 1.

``truth`` holds "effects", "values" (equivalent sizes in the catalogue's parameterisation), "family", "model" (a
sentence) and "present" (catalogue effects that are physically in the truth besides the hidden one, which are not
a false alarm when named); where the air is turbulent (nulls, other-base) also "turbulence": the equivalent constant
wind of the layers on each axis (``wind_equivalents``), against which a named wind is judged: its mean over the path
is real air, so a wind of that size named is a detection, one of another size a false alarm.
"""

from __future__ import annotations

import math

import numpy as np

from reconstruct.constants import G0
from reconstruct.diagnosis.effects import CATALOGUE
from reconstruct.diagnosis.synthetic import (BulletTruth, LayeredWind, bullet_session_doc, hidden_effect_case,
                                             measure_bullet_rows, measure_rocket_rows)
from reconstruct.flight.integrate import integrate
from reconstruct.flight.solvers import six_dof
from reconstruct.flight.solvers.point_mass import PointMass
from reconstruct.physics import drag as dragmod
from reconstruct.physics.atmosphere import StandardAtmosphere, StationAtmosphere
from reconstruct.physics.environment import Environment
from reconstruct.physics.wind import ConstantWind
from reconstruct.projectiles.bullets import aero_for_projectile, load, load_rocket, raw
from reconstruct.projectiles.rocket import Factors

SIXDOF_SETS = {"sixdof-mccoy": ("mccoy-308-168-m852-6dof", 1.4, 0.1),    # bullet, last tracked time, step (s)
               "sixdof-m80": ("m80-762x51-147-ball-6dof", 4.0, 0.2)}
SHAPE_TABLES = ("G1", "G2", "GS", "RA4")
DRAG_FAMILY = ("drag_scale", "drag_mach_shape", "air_density")
WIND_FAMILY = ("crosswind", "range_wind", "vertical_wind")
ROCKET_FAMILY = ("thrust_factor", "lift_factor", "drag_factor_vs_elevation")
#: the rocket 6-DOF's body lags its path in every flight: the row of boost_attitude_lag is the 6-DOF itself
ROCKET_ROWS = ROCKET_FAMILY + ("boost_attitude_lag",)
OTHER_FAMILY = tuple(e for e in CATALOGUE if e not in DRAG_FAMILY + WIND_FAMILY + ROCKET_ROWS + ("spin_drift",))
NULL_KINDS = ("range", "tracking", "rocket6dof")
_DRAG_PRESENT = ("drag_scale", "drag_mach_shape", "air_density")


def families(effect: str) -> list[str]:
    """The independent-truth families that hide ``effect`` (spin drift: both 6-DOF coefficient sets)."""
    if effect == "spin_drift":
        return list(SIXDOF_SETS)
    if effect in ROCKET_ROWS:
        return ["rocket6dof"]
    if effect in DRAG_FAMILY:
        return ["drag-table"]
    if effect in WIND_FAMILY:
        return ["layered-wind"]
    if effect in OTHER_FAMILY:
        return ["other-base"]
    raise ValueError(f"no independent truth for {effect!r}")


# ------------------------------------------------------------------------------------------------ helpers
def _turbulence(rng, amplitude=0.3, length=250.0, extent=12000.0):
    """Calm but real air: range layers of zero mean, +-amplitude on each axis."""
    starts = tuple(float(s) for s in np.arange(0.0, extent, length))
    vecs = tuple(tuple(float(v) for v in rng.uniform(-amplitude, amplitude, 3)) for _ in starts)
    return LayeredWind("range", starts, vecs)


def _mach_shifted(curve: dragmod.DragCurve, dm: float, factor: float = 1.0) -> dragmod.DragCurve:
    m = np.arange(curve.grid_cd.size) * dragmod.GRID_STEP
    return dragmod.DragCurve(curve.cd(np.clip(m - dm, 0.0, None)) * factor,
                             f"{curve.label} shifted {dm:+.3f} in Mach x {factor:.4f}", curve.cd_alpha2)


def _fly(case, proj, drag, *, wind=None, wind_offset=None, air=None, latitude=None, times=None):
    """The truth's shots again, noise-free, on the core point mass (for the equivalent sizes): states at ``times``."""
    f = case["truth"]["flight"]
    atm = StationAtmosphere(*(air or f["air"]))
    mv, qe, az = (np.asarray(f[k]) for k in ("mv", "qe", "az"))
    kw = {} if wind_offset is None else {"wind_offset": np.asarray(wind_offset, float)}
    model = PointMass(proj.with_drag(drag), atm, wind or ConstantWind(), G0, latitude, math.radians(f["azimuth_deg"]),
                      **kw)
    y0 = np.zeros((mv.size, 6))
    y0[:, 3] = mv * np.cos(qe) * np.cos(az)
    y0[:, 4] = mv * np.sin(qe)
    y0[:, 5] = mv * np.cos(qe) * np.sin(az)
    sol = integrate(model, 0.0, y0, float(max(times)) + 0.05, method="dopri5", rtol=1e-9, atol=1e-9, max_step=0.02,
                    record=True)
    return np.stack([sol.sample(i, times) for i in range(mv.size)])     # (shots, times, 6)


def _radar_last(case):
    return max(float(r["t_s"]) for r in case["rows"] if "v_mps" in r)


def _speed(states):
    return np.linalg.norm(states[..., 3:6], axis=-1)


def _finish(case, effect, family, model, values, present=()):
    t = case["truth"]
    t["effects"] = [effect] if effect else []
    t["values"] = {effect: values} if effect else {}
    t["family"] = family
    t["model"] = model
    t["present"] = sorted(set(present) - {effect})
    case["session"]["title"] = f"hidden {effect or 'nothing'} (independent truth: {family})"
    return case


# ------------------------------------------------------------------------------------------------ drag family
def _drag_case(effect, rng):
    state = {}
    if effect == "drag_scale":
        f = CATALOGUE["drag_scale"].draw(rng)
        dm = float(rng.uniform(-0.1, 0.1))

        def hook(tr, proj, _rng):
            state["told"] = tr.drag
            tr.drag = _mach_shifted(tr.drag, dm, 1 + f)
            state["true"], state["proj"] = tr.drag, proj
            return {}
        model = f"the stated Cd shifted {dm:+.3f} in Mach and scaled by {1 + f:.3f}"
    elif effect == "drag_mach_shape":
        table = str(rng.choice(SHAPE_TABLES))

        def hook(tr, proj, _rng):
            m = np.linspace(1.2, 2.35, 47)          # the range scenario's Mach band (790 m/s to 1000 m)
            other = dragmod.standard(table)
            i_form = float(np.mean(tr.drag.cd(m) / other.cd(m)))   # the form factor that matches on average
            state["told"] = tr.drag
            tr.drag = dragmod.DragCurve(other.grid_cd * i_form, f"{table} x {i_form:.3f}")
            state["true"], state["proj"] = tr.drag, proj
            return {}
        model = f"the {table} standard table's shape (form factor matching the stated G7 curve on average)"
    else:   # air_density
        frac = CATALOGUE["air_density"].draw(rng)
        dT = float(rng.uniform(8.0, 25.0)) * float(rng.choice([-1.0, 1.0]))

        def hook(tr, proj, _rng):
            # warmer or colder air; the pressure set for about the drawn density (rho ~ p / T; the realised
            # fraction, humidity included, is computed below and is the equivalent size)
            tr.temperature_offset = dT
            tr.pressure = tr.pressure * (1 + frac) * (1 + dT / 288.15)
            return {}
        model = None
    case = hidden_effect_case(None, rng, scenario="range", _truth_hook=hook)
    tl = _radar_last(case)
    if effect == "drag_scale":
        times = np.array([tl])
        v_true = _speed(_fly(case, state["proj"], state["true"], times=times)).mean()
        v_nom = _speed(_fly(case, state["proj"], state["told"], times=times)).mean()
        v_try = _speed(_fly(case, state["proj"], state["told"].scaled(1 + f), times=times)).mean()
        values = {"fraction": float(f * (v_true - v_nom) / (v_try - v_nom))}
        values["_drawn"] = f
    elif effect == "drag_mach_shape":
        times = np.linspace(0.0, tl, 30)
        st = _fly(case, state["proj"], state["told"], times=times)
        alt, p, T, rh = case["truth"]["flight"]["air"]
        a = float(StationAtmosphere(alt, p, T, rh).density_and_sound_speed(np.array([alt]))[1][0])
        mach = (_speed(st) / a).ravel()
        ratio = state["true"].cd(mach) / state["told"].cd(mach)
        slope, icpt = np.polyfit(mach - 2.0, ratio, 1)
        values = {"slope_per_mach": float(slope / icpt), "_table": table}
    else:
        alt, p, T, rh = case["truth"]["flight"]["air"]
        p_told = 100.0 * float(case["session"]["atmosphere"]["pressure"].split()[0])
        rho_t, a_t = (float(v[0]) for v in StationAtmosphere(alt, p, T, rh).density_and_sound_speed(np.array([alt])))
        rho_s, a_s = (float(v[0]) for v in
                      StationAtmosphere(alt, p_told, T - dT, rh).density_and_sound_speed(np.array([alt])))
        values = {"fraction": rho_t / rho_s - 1, "_dT_K": dT, "_sound_speed_ratio": a_t / a_s}
        model = (f"true air {dT:+.1f} K from the stated temperature, pressure set for a density {rho_t / rho_s - 1:+.1%}:"
                 f" the speed of sound differs by {a_t / a_s - 1:+.2%} too")
    # every drag-table truth changes the drag curve (a Mach shift, another table, another speed of sound)
    return _finish(case, effect, "drag-table", model, values, present=_DRAG_PRESENT)


# ------------------------------------------------------------------------------------------------ wind family
def _wind_case(effect, rng):
    axis = {"range_wind": 0, "vertical_wind": 1, "crosswind": 2}[effect]
    mean = CATALOGUE[effect].draw(rng)
    shear = float(rng.uniform(0.2, 0.6)) * float(rng.choice([-1.0, 1.0]))
    starts = np.arange(0.0, 3000.0, 125.0)
    vecs = []
    for s in starts:
        v = [0.0, 0.0, 0.0]
        ramp = 1.0 + shear * (min(s, 1000.0) / 500.0 - 1.0)
        v[axis] = mean * ramp * (1 + 0.25 * rng.uniform(-1, 1))
        vecs.append(tuple(v))
    wind = LayeredWind("range", tuple(float(s) for s in starts), tuple(vecs))
    gusts = np.zeros((5, 3))
    gusts[:, axis] = rng.normal(0.0, 0.15 * abs(mean), 5)
    state = {}

    def hook(tr, proj, _rng):
        tr.wind = wind
        tr.wind_offset = gusts
        state["proj"], state["drag"] = proj, tr.drag
        return {}
    case = hidden_effect_case(None, rng, scenario="range", _truth_hook=hook)
    (name, eq), = wind_equivalents(case, state["proj"], state["drag"], wind, gusts, at=_radar_last(case),
                                   effects=(effect,))[effect].items()
    values = {name: eq, "_mean_drawn": mean, "_shear": shear}
    model = (f"range-layered {('tail', 'vertical', 'cross')[axis]} wind, mean {mean:+.2f} m/s, shear {shear:+.0%} over "
             f"1 km, layers +-25 % every 125 m, gusts of each shot's own")
    return _finish(case, effect, "layered-wind", model, values)


WIND_AXES = {"range_wind": ("tail", 0), "vertical_wind": ("vertical", 1), "crosswind": ("cross", 2)}


def wind_equivalents(case, proj, drag, wind, wind_offset=None, *, at=None, effects=tuple(WIND_AXES)) -> dict:
    """Per wind effect, the constant wind that gives the fitted model the truth's mean speed (range wind), height
    (vertical) or lateral position (cross) at time ``at`` (default the last measured time): {effect: {param: m/s}}."""
    times = np.array([at if at is not None else max(float(r["t_s"]) for r in case["rows"] if "t_s" in r)])
    o_true = _fly(case, proj, drag, wind=wind, wind_offset=wind_offset, times=times)
    o_calm = _fly(case, proj, drag, times=times)
    out = {}
    for effect in effects:
        name, axis = WIND_AXES[effect]
        o_unit = _fly(case, proj, drag, wind=ConstantWind(**{name: 1.0}), times=times)
        obs = _speed if axis == 0 else (lambda st, a=axis: st[..., a])
        out[effect] = {name: float((obs(o_true).mean() - obs(o_calm).mean()) / (obs(o_unit).mean() - obs(o_calm).mean()))}
    return out


# ------------------------------------------------------------------------------------------------ the other effects
def _other_case(effect, rng):
    dm = float(rng.uniform(-0.02, 0.02))
    turb = _turbulence(rng)
    state = {}

    def hook(tr, proj, _rng):
        tr.drag = _mach_shifted(tr.drag, dm)
        state["proj"], state["drag"], state["wind"] = proj, tr.drag, None
        if isinstance(tr.wind, ConstantWind) and tr.wind.is_calm:
            tr.wind = turb
            state["wind"] = turb
        return {}
    case = hidden_effect_case(effect, rng, _truth_hook=hook)
    values = dict(case["truth"]["values"][effect])
    model = f"catalogue hiding on a Cd shifted {dm:+.3f} in Mach, in calm turbulent air (+-0.3 m/s layers)"
    case = _finish(case, effect, "other-base", model, values, present=_DRAG_PRESENT)
    if state["wind"] is not None:
        case["truth"]["turbulence"] = wind_equivalents(case, state["proj"], state["drag"], state["wind"])
    return case


# ------------------------------------------------------------------------------------------------ 6-DOF bullets
def _sixdof_case(family, rng):
    bullet, t_last, step = SIXDOF_SETS[family]
    proj = load(bullet)
    aero = aero_for_projectile(proj)
    mv_nom = float(raw(bullet).get("typical_muzzle_velocity", "790 m/s").split()[0])
    if "ft/s" in raw(bullet).get("typical_muzzle_velocity", ""):
        mv_nom *= 0.3048
    S = 5
    qes = np.radians(rng.uniform(1.0, 2.5, S))
    radar_t = np.arange(step, t_last + 1e-9, step)
    alt = float(rng.uniform(0, 600))
    T = 288.15 + rng.uniform(-10, 15)
    p = 101325.0 * math.exp(-alt / 8434.0) * (1 + rng.uniform(-0.01, 0.01))
    rh = float(rng.uniform(20, 80))
    told_atm = {"model": "station", "altitude": f"{alt:.1f} m", "pressure": f"{p / 100:.2f} hPa",
                "temperature": f"{T - 273.15:.2f} degC", "humidity": round(rh, 1)}
    azimuth = float(rng.uniform(0, 360))
    tr = BulletTruth(drag=proj.drag, pressure=p, mv_nominal=mv_nom, mv_mean=mv_nom, azimuth_deg=azimuth)
    mv_true = mv_nom + rng.normal(0, 3.0, S)
    mv_told = mv_true + rng.normal(0, 0.3, S)
    jit_v = rng.normal(0, 0.05e-3, S)
    jit_h = rng.normal(0, 0.05e-3, S)
    rate = rng.uniform(0.0, 12.0, S)
    rdir = rng.uniform(0, 2 * math.pi, S)
    atm = StationAtmosphere(alt, p, T, rh)
    env = Environment.from_shot_parts(atm, ConstantWind(), G0, None, math.radians(azimuth))
    qe_t, az_t = qes + jit_v, jit_h
    spin = 2 * math.pi * mv_true / proj.twist
    rho0 = float(atm.density_and_sound_speed(np.array([alt]))[0][0])
    dense, trajs = [], []
    for i in range(S):
        y0 = np.zeros((1, 12))
        y0[0, 3] = mv_true[i] * math.cos(qe_t[i]) * math.cos(az_t[i])
        y0[0, 4] = mv_true[i] * math.sin(qe_t[i])
        y0[0, 5] = mv_true[i] * math.cos(qe_t[i]) * math.sin(az_t[i])
        y0[0, 7], y0[0, 8], y0[0, 9] = qe_t[i], az_t[i], spin[i]
        y0[0, 10], y0[0, 11] = rate[i] * math.cos(rdir[i]), rate[i] * math.sin(rdir[i])
        dt = six_dof.auto_dt(aero, proj.mass, mv_true[i], spin[i], rho0)
        run = six_dof.SixDofRun(aero, proj.mass, env, y0, dt, t_last + 0.3, 0.0, 1e4)
        st, ev, d, t_end, y_end, rhs, ts, ys = six_dof.run(run, "auto")
        if st != 0 or not np.all(np.isfinite(ys)):
            raise RuntimeError(f"{family}: the 6-DOF truth of shot {i + 1} did not fly to {t_last} s (status {st})")
        dense.append(d)
        trajs.append((ts, ys))
    sample = lambda i, t: dense[i](np.asarray(t, float))   # noqa: E731
    rows = measure_bullet_rows(sample, lambda i: trajs[i], S, None, radar_t, 0.1, 0.0, 1.0, rng)
    doc = bullet_session_doc(f"hidden spin_drift (independent truth: {family})", tr, qes, mv_told, mv_nom, azimuth,
                             told_atm, proj, bullet)
    case = {"session": doc, "rows": rows,
            "truth": {"scenario": "tracking-6dof",
                      "flight": {"mv": mv_true.tolist(), "qe": qe_t.tolist(), "az": az_t.tolist(),
                                 "azimuth_deg": azimuth, "air": [alt, p, T, rh], "t_end": t_last}}}
    # the equivalent size: the 6-DOF's mean lateral departure from the point mass with the same CD0 and launch
    pm = _fly(case, proj, proj.drag, times=np.array([t_last]))
    dz = np.array([dense[i](np.array([t_last]))[0, 2] for i in range(S)]) - pm[:, 0, 2]
    yaw = [float(np.degrees(six_dof.SixDof(aero, proj.mass, env).alpha_total(ys)).max()) for _, ys in trajs]
    values = {"drift_m": float(dz.mean()), "at_t_s": float(t_last), "_max_yaw_deg": max(yaw),
              "_drift_per_shot_m": dz.tolist()}
    model = (f"6-DOF rigid body, {aero.name}, tracked to {t_last:g} s, muzzle yaw rates 0-12 rad/s "
             f"(max yaw {max(yaw):.1f} deg)")
    # the 6-DOF's yaw drag and lift change the speed and height a little, and its aerodynamic jump moves the line
    # of departure of each shot: present in the truth
    return _finish(case, "spin_drift", family, model, values,
                   present=("drag_scale", "air_density", "drag_mach_shape", "launch_angle_bias", "azimuth_bias"))


# ------------------------------------------------------------------------------------------------ 6-DOF rocket
ROCKET_ID = "rocket-122mm-cargo"


def _rocket_case(effect, rng):
    rk = load_rocket(ROCKET_ID)
    entry = raw(ROCKET_ID)
    elev_deg = np.array([25.0, 25.0, 35.0, 35.0, 45.0, 45.0])
    S = elev_deg.size
    qe = np.radians(elev_deg)
    center = float(np.mean(qe))
    Fb, Fl, K = np.ones(S), np.ones(S), np.ones(S)
    values, model = {}, "rocket 6-DOF (bullets_db rocket-122mm-cargo), calm standard air"
    if effect == "thrust_factor":
        f = CATALOGUE[effect].draw(rng)
        Fb = Fb * (1 + f)
        values = {"fraction": f}
        model += f", thrust factor F_b = {1 + f:.4f}"
    elif effect == "lift_factor":
        fl = float(rng.uniform(4.0, 10.0))
        Fl = Fl * fl
        values = {"_F_l": fl}
        model += f", lift factor F_l = {fl:.2f} on the 6-DOF normal force in the boost"
    elif effect == "drag_factor_vs_elevation":
        k0 = CATALOGUE[effect].draw(rng)
        k1 = float(rng.uniform(-0.3, 0.3))
        K = 1 + k0 + k1 * (qe - center)
        values = {"k0": k0, "k1_per_rad": k1}
        model += f", coast drag factor K = 1 {k0:+.3f} {k1:+.3f} (theta - {center:.3f})"
    elif effect == "boost_attitude_lag":
        values = {"_physical": "the 6-DOF body's own lag (benchmarks/rocket_proxy_lag.py: about 40 m)"}
    elif effect is not None:
        raise ValueError(effect)
    Fb = Fb * (1 + rng.normal(0, 0.003, S))
    v0 = 26.7 + rng.normal(0, 0.3, S)
    env = Environment.from_shot_parts(StandardAtmosphere(0.0), ConstantWind(), G0, None, 0.0,
                                      z_span=(-1000.0, 40000.0), dz=5.0)
    out = six_dof.run_rocket_batch(rk, env, qe, factors=Factors(Fb, Fl, K), launch_velocity=v0, stop="ground",
                                   record=True)
    s1, s2 = out["solutions"]
    tb = rk.motor.burn_time

    def sample(i, t):
        t = np.asarray(t, float)
        res = np.empty((t.size, 12))
        boost = t <= tb
        if boost.any():
            res[boost] = s1.sample(i, t[boost])
        if (~boost).any():
            res[~boost] = s2.sample(i, t[~boost])
        return res
    rows = measure_rocket_rows(sample, out["ground_t"], out["ground"][:, 0], S, rng)
    motor = entry["motor"]
    proj_doc = {"name": f"{entry['name']} (point-mass proxy of the bullets_db entry)", "mass": entry["mass"],
                "diameter": entry["diameter"], "cd_table": entry["cd_table"], "length": entry["length"]}
    doc = {"title": f"hidden {effect or 'nothing'} (independent truth: rocket6dof)", "projectile": proj_doc,
           "launch": {"muzzle_velocity": "26.7 m/s"}, "atmosphere": {"model": "standard"},
           "motor": {"mean_thrust": motor["mean_thrust"], "burn_time": motor["burn_time"],
                     "propellant_mass": motor["propellant_mass"], "boost_lift_coefficient": 0.005},
           "shots": [{"id": str(i + 1), "quadrant_elevation": f"{elev_deg[i]:.1f} deg"} for i in range(S)]}
    case = {"session": doc, "rows": rows, "truth": {"scenario": "rocket6dof"}}
    # the proxy is not the 6-DOF (thrust along the path, one Cd for boost and coast, its own boost lift): its three
    # factors exist to absorb that difference (seed 000), so each is physically present in every rocket truth
    # and the 6-DOF's body lags its path in the boost, which the proxy's boost_attitude_lag models (rocket_proxy_lag.py)
    return _finish(case, effect, "rocket6dof", model, values, present=ROCKET_ROWS)


# ------------------------------------------------------------------------------------------------ entry points
def independent_case(effect: str, rng: np.random.Generator, *, family: str | None = None) -> dict:
    """A session with ``effect`` hidden in a truth of another model (``family``: one of ``families(effect)``,
    default the first)."""
    fam = family or families(effect)[0]
    if fam not in families(effect):
        raise ValueError(f"{effect!r} has no family {fam!r}; it has {families(effect)}")
    if fam in SIXDOF_SETS:
        return _sixdof_case(fam, rng)
    if fam == "rocket6dof":
        return _rocket_case(effect, rng)
    if fam == "drag-table":
        return _drag_case(effect, rng)
    if fam == "layered-wind":
        return _wind_case(effect, rng)
    return _other_case(effect, rng)


def null_case(kind: str, rng: np.random.Generator) -> dict:
    """Nothing from the catalogue hidden, the truth from an independent model (``kind`` in NULL_KINDS)."""
    if kind == "rocket6dof":
        return _rocket_case(None, rng)
    if kind not in ("range", "tracking"):
        raise ValueError(f"null kind {kind!r}: one of {NULL_KINDS}")
    turb = _turbulence(rng)
    state = {}

    def hook(tr, proj, _rng):
        tr.wind = turb
        state["proj"], state["drag"] = proj, tr.drag
        return {}
    case = hidden_effect_case(None, rng, scenario=kind, _truth_hook=hook)
    case = _finish(case, None, f"null-{kind}", f"{kind} scenario, stated drag, calm turbulent air (+-0.3 m/s layers)",
                   {})
    case["truth"]["turbulence"] = wind_equivalents(case, state["proj"], state["drag"], turb)
    return case
