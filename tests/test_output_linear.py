"""Output linear in its size (issue 14 item 3): Trajectory.points(), to_json and the JSON text grow like the rows,
a writer that reads ``speed[i]`` row by row computes the speed once, and the 6-DOF's every-step record (states
only, no derivatives, grown from the expected step count) gives the same flight as the full record."""

import math
import time
from dataclasses import replace

import numpy as np
import pytest

from reconstruct.flight.solvers import six_dof as S
from reconstruct.flight.trajectory import Trajectory
from reconstruct.inputs.shot import Launch, ModelSettings, Shot
from reconstruct.output import report
from reconstruct.physics import aero as aeromod
from reconstruct.physics.atmosphere import StandardAtmosphere
from reconstruct.projectiles import bullets

EXTRA = ("alpha_total_deg", "spin_rps", "pitch_deg", "yaw_deg", "roll_deg", "alpha_deg", "beta_deg", "q_rad_s", "r_rad_s")


def _trajectory(n: int, seed: int = 0) -> Trajectory:
    """n rows with the 6-DOF's columns (the widest output)."""
    rng = np.random.default_rng(seed)
    return Trajectory(np.linspace(0.0, 2.0, n), rng.normal(size=(n, 3)), rng.normal(800.0, 5.0, (n, 3)),
                      rng.uniform(1.0, 2.5, n), {"range_m": 1000.0}, "6dof",
                      extra={k: rng.normal(size=n) for k in EXTRA})


def _best_time(f, reps: int = 3) -> float:
    best = math.inf
    for _ in range(reps):
        t0 = time.process_time()
        f()
        best = min(best, time.process_time() - t0)
    return best


# 16 times the rows must cost well under 40 times the time: linear work gives ~16x, work quadratic in the rows
# (the speed recomputed over all rows for every row) gave ~250x. CPU time, best of three: load-independent enough.
SMALL, LARGE, MAX_RATIO = 1_000, 16_000, 40.0


@pytest.mark.parametrize("what", ["points", "to_json", "json text"])
def test_output_cost_grows_linearly_with_rows(what):
    small, large = _trajectory(SMALL), _trajectory(LARGE)
    work = {"points": lambda tr: tr.points(), "to_json": lambda tr: tr.to_json(),
            "json text": lambda tr: report.dumps(tr.to_json())}[what]
    work(small)   # first-call costs out of the way
    ratio = _best_time(lambda: work(large)) / max(_best_time(lambda: work(small)), 1e-6)
    assert ratio < MAX_RATIO, f"{what}: {LARGE // SMALL}x the rows took {ratio:.0f}x the time"


def test_points_hold_every_column_of_every_row():
    tr = _trajectory(50)
    pts = tr.points()
    assert len(pts) == 50
    assert list(pts[0]) == ["t_s", "x_m", "y_m", "z_m", "v_mps", "mach", *EXTRA]
    i = 17
    assert pts[i]["x_m"] == tr.pos[i, 0] and pts[i]["z_m"] == tr.pos[i, 2] and pts[i]["mach"] == tr.mach[i]
    assert pts[i]["v_mps"] == float(np.linalg.norm(tr.vel[i]))
    assert pts[i]["beta_deg"] == tr.extra["beta_deg"][i]
    assert all(type(v) is float for v in pts[i].values())


def _count_norms(monkeypatch):
    calls = []
    real = np.linalg.norm

    def counting(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(np.linalg, "norm", counting)
    return calls


def test_speed_read_row_by_row_is_computed_once(monkeypatch):
    """The rerun writer, the TUI and validate read ``tr.speed[i]`` in a loop over the rows."""
    tr = _trajectory(2_000)
    calls = _count_norms(monkeypatch)
    v = [float(tr.speed[i]) for i in range(tr.t.size)]
    tr.points()
    tr.to_json()
    assert len(calls) == 1
    np.testing.assert_allclose(v, np.sqrt(np.sum(tr.vel ** 2, axis=1)), rtol=1e-15)


def test_speed_follows_a_new_velocity_array_and_cannot_be_changed():
    tr = _trajectory(10)
    first = tr.speed.copy()
    with pytest.raises(ValueError):
        tr.speed[0] = 0.0
    tr.vel = tr.vel * 2.0
    np.testing.assert_allclose(tr.speed, 2.0 * first, rtol=1e-15)
    shorter = replace(tr, vel=tr.vel[:4])
    assert shorter.speed.shape == (4,)


# ---- the 6-DOF's record -------------------------------------------------------------------------------------------

AERO = aeromod.mccoy_308_168()


def _shot(max_range=300.0, **model):
    proj = replace(bullets.load("mccoy-308-168-sierra-m852"), diameter=AERO.diameter)
    return Shot(proj, StandardAtmosphere(), Launch(792.48, math.radians(0.6), muzzle_height=50.0),
                model=ModelSettings(max_range=max_range, **model))


def test_six_dof_record_without_derivatives_and_from_a_small_start_is_the_same_flight():
    r = S.prepare(_shot(), AERO, muzzle_yaw_rate=(25.0, 0.0))
    pk = S._pack(r.aero, r.mass, r.env)
    outs = []
    for mode, cap0 in ((2, 16), (1, 16), (1, S._expected_steps(r)), (0, 1)):
        ev_t, ev_y = np.full(3, np.nan), np.full((3, 12), np.nan)
        st, n, ts, ys, fs = S._run_one(r.y0[0], r.dt, r.t_max, r.x_max, r.h_ground, mode, *pk, ev_t, ev_y, cap0)
        outs.append((st, n, ts[:n].copy(), ys[:n].copy(), fs, ev_t, ev_y))
    full = outs[0]
    assert full[0] == 2 and full[1] > 1000          # to max_range, grown many times from 16 rows
    assert full[4].shape[0] >= full[1]              # derivatives kept for the dense output
    for o in outs[1:3]:
        assert o[0] == full[0] and o[1] == full[1]
        np.testing.assert_array_equal(o[2], full[2])
        np.testing.assert_array_equal(o[3], full[3])
        assert o[4].shape[0] == 1                   # no derivatives kept
    for o in outs[1:]:
        np.testing.assert_array_equal(o[5], full[5])
        np.testing.assert_array_equal(o[6][~np.isnan(o[6])], full[6][~np.isnan(full[6])])
    assert outs[3][1] == 0
    # the expected-step estimate covers the flight without a copy, without allocating far more than needed
    assert full[1] <= S._expected_steps(r) <= 3 * full[1]


def test_six_dof_every_step_output_equals_the_dense_record():
    shot = _shot()
    every = S.simulate_6dof(shot, AERO, muzzle_yaw_rate=(25.0, 0.0))
    st, ev, dense, t_end, y_end, rhs, ts, ys = S.run(S.prepare(shot, AERO, muzzle_yaw_rate=(25.0, 0.0)))
    assert dense is not None
    np.testing.assert_array_equal(every.t, ts)
    np.testing.assert_array_equal(every.pos, ys[:, 0:3])
    np.testing.assert_array_equal(dense(ts[::50]), ys[::50])        # the Hermite output is exact at the steps
    at = np.degrees(rhs.alpha_total(ys))
    np.testing.assert_array_equal(every.extra["alpha_total_deg"], at)
    assert every.summary["max_alpha_total_deg"] == float(at.max())
    u = rhs.air_velocity(ys)
    np.testing.assert_array_equal(every.mach, np.linalg.norm(u, axis=1) / rhs._atm(ys[:, 1])[1])
    _, _, no_dense, *_ = S.run(S.prepare(shot, AERO), dense=False)
    assert no_dense is None


def _first_max_loop(t, v):
    for i in range(1, len(v) - 1):
        if v[i] >= v[i - 1] and v[i] > v[i + 1]:
            return float(t[i]), float(v[i])
    return math.nan, math.nan


@pytest.mark.parametrize("v", [[0, 1, 2, 2, 1, 3, 0], [0, 1, 1, 1, 0], [3, 2, 1], [1, 2], [1], [0, 2, 2, 3, 1],
                               list(np.sin(np.linspace(0, 20, 400)) * np.linspace(1, 0, 400))])
def test_first_max_is_the_first_local_maximum(v):
    t = np.arange(len(v)) * 0.1
    got, want = S.first_max(t, np.asarray(v, float)), _first_max_loop(t, v)
    assert (math.isnan(got[0]) and math.isnan(want[0])) or got == want


@pytest.mark.parametrize("by", ["range", "height"])
def test_six_dof_kernel_tables_read_like_the_numpy_engine(by):
    """The compiled kernel reads every table from one flat array (_pack): layered wind by range or height, the
    air, the coefficient rows, the CMp_alpha yaw table, a CNp_alpha yaw table and Coriolis must give the numpy
    engine's flight (same equations, same RK4 steps)."""
    from reconstruct.physics.wind import LayeredWind
    starts = (0.0, 60.0, 150.0) if by == "range" else (-50.0, 0.3, 1.0)
    wind = LayeredWind(by, starts, ((1.0, 0.0, 3.0), (-2.0, 0.2, -4.0), (0.5, 0.0, 6.0)))
    aero = AERO
    if "CNp_alpha" not in aero.yaw_tables:   # a second yaw table, so that both lookups are read
        cm = aero.yaw_tables["CMp_alpha"]
        aero = replace(aero, yaw_tables={**aero.yaw_tables, "CNp_alpha": replace(cm, val=np.asarray(cm.val) * 0.05)})
    base = _shot(max_range=200.0)
    shot = replace(base, wind=wind, launch=replace(base.launch, latitude=math.radians(45.0), azimuth=math.radians(30.0)))
    r = S.prepare(shot, aero, muzzle_yaw_rate=(25.0, 5.0))
    assert r.env.wind_kind != 0 and r.env.coriolis
    P, T = S._pack(r.aero, r.mass, r.env)
    assert P[10] > 0 and P[11] > 0                                          # both yaw tables in use
    a = S.run(r, "numba")
    b = S.run(r, "numpy")
    np.testing.assert_allclose(a[7], b[7], rtol=1e-10, atol=1e-10)          # every step's state
    assert a[0] == b[0] == 2
