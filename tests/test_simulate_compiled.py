"""simulate's compiled fast path (the default for point mass with a constant wind) against the integrator."""

import numpy as np
import pytest
from dataclasses import replace

from reconstruct.inputs.shot import load_shot
from reconstruct.flight.simulate import _compiled_eligible, replace_model, simulate
from reconstruct.flight.solvers import point_mass_fast as fast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.skipif(not fast.available(), reason="numba not installed")


@pytest.mark.parametrize("qe,step", [(0.0175, "range"), (0.3, "time"), (0.6, "steps")])
def test_compiled_path_equals_dopri5(qe, step):
    s = load_shot(ROOT / "cases" / "shot_308_175gr.toml")
    kw = {"range": dict(step_range=50.0, max_range=1000.0), "time": dict(step_range=None, step_time=0.25, max_range=None),
          "steps": dict(step_range=None, max_range=None)}[step]
    s = replace(replace_model(s, **kw), launch=replace(s.launch, quadrant_elevation=qe))
    assert _compiled_eligible(s)
    a = simulate(s)
    b = simulate(replace_model(s, method="dopri5"))
    for key in ("tof_s", "impact_velocity_mps", "impact_angle_deg", "drift_m", "apex_m", "end_x_m"):
        assert a.summary[key] == pytest.approx(b.summary[key], rel=1e-6, abs=1e-4), key
    assert (a.summary["range_m"] is None) == (b.summary["range_m"] is None)
    if step != "steps":  # same output points
        np.testing.assert_allclose(a.pos, b.pos, atol=2e-4)
        np.testing.assert_allclose(a.speed, b.speed, atol=1e-3)


def test_not_eligible_falls_back_to_the_reference_integrator():
    s = load_shot(ROOT / "cases" / "shot_308_175gr.toml")
    s = replace(s, launch=replace(s.launch, latitude=0.7))  # Coriolis: the compiled engine does not have it
    assert not _compiled_eligible(s)
    got = simulate(s)
    ref = simulate(replace_model(s, method="dopri5"))      # the Python integrator, asked for by name
    np.testing.assert_array_equal(got.t, ref.t)
    np.testing.assert_array_equal(got.pos, ref.pos)
    np.testing.assert_array_equal(got.speed, ref.speed)
    for key in ("tof_s", "impact_velocity_mps", "drift_m", "apex_m", "end_x_m"):
        assert got.summary[key] == ref.summary[key], key
    # and the Coriolis term it fell back for is in the path: fired east at 40 deg N, the bullet goes right and rises
    no_earth = simulate(replace(s, launch=replace(s.launch, latitude=None)))
    assert got.summary["drift_m"] - no_earth.summary["drift_m"] > 0.05
    assert got.summary["apex_m"] > no_earth.summary["apex_m"]


# ---- the compiled path (point_mass_fast.shot_path: steps, events, output points, Mach) against the numpy integrator --
# The same RK4 with the same step on the numpy integrator (reconstruct.flight.integrate: events by Illinois on the
# step's Hermite, output points by Newton on the dense output): the two differ only by rounding, so events are held
# to 1e-9 s and points to 1e-9 m.

def numpy_rk4(shot):
    """simulate's generic branch with the numpy RK4 integrator (what the compiled path replaces)."""
    from reconstruct.flight.integrate import integrate
    from reconstruct.flight.shot_path import muzzle_state, standard_events, to_trajectory
    from reconstruct.flight.simulate import build_model
    m = shot.model
    model = build_model(shot)
    sol = integrate(model, 0.0, muzzle_state(shot.launch.muzzle_velocity, shot.launch.quadrant_elevation), m.max_time,
                    method="rk4", dt=m.dt, events=standard_events(shot), record=True)
    return to_trajectory(shot, model, sol)


def variant(qe_deg=None, h=None, **model):
    s = load_shot(ROOT / "cases" / "shot_308_175gr.toml")
    if qe_deg is not None:
        s = replace(s, launch=replace(s.launch, quadrant_elevation=np.radians(qe_deg)))
    if h is not None:
        s = replace(s, launch=replace(s.launch, muzzle_height=h))
    return replace_model(s, **model) if model else s


VARIANTS = {
    "case file (to max_range, every 100 m)": variant(),
    "apex and level, no ground, every 50 m": variant(17.0, 0.0, step_range=50.0, max_range=None, dt=0.01),
    "ground before max_range": variant(-0.5, 1.5),
    "ranges, one beyond the ground": variant(0.3, 1.5, step_range=None, ranges=(0.0, 250.0, 600.0, 5000.0),
                                             max_range=None),
    "zero output points": variant(0.0, 1.5, step_range=None, ranges=(5000.0,), max_range=None),
    "every 0.25 s": variant(30.0, 0.0, step_range=None, step_time=0.25, max_range=None, dt=0.01),
    "every step": variant(5.0, 0.0, step_range=None, max_range=None),
    # a 45 s flight: on the way down the rounding of the two summation orders walks past 1e-9 m (at 2 ms steps to
    # 1.4e-9 m at 375 m height, 2e-11 relative), so its points are held to 5e-11 relative as well (RTOL below). The
    # two near-vertical flights take 10 ms steps: the comparison is step for step, and the numpy reference of 22 700
    # steps cost 7 s of the suite
    "near vertical (89.9 deg)": replace(variant(89.9, 0.0, step_range=None, step_time=1.0, max_range=None, dt=0.01),
                                        launch=replace(variant().launch, quadrant_elevation=np.radians(89.9),
                                                       muzzle_height=0.0, muzzle_velocity=400.0)),
    "near vertical, every 10 m": variant(88.0, 0.0, step_range=10.0, max_range=None, dt=0.01),
    "stopped at max_time": variant(10.0, 0.0, step_range=None, step_time=0.1, max_range=None, max_time=1.0),
    "15 ms step, depressed, no ground": variant(-1.0, 0.0, dt=0.015),
}
RTOL = {"near vertical (89.9 deg)": 5e-11}
TIME_KEYS = ("tof_s", "apex_t_s", "end_t_s")
LENGTH_KEYS = ("range_m", "drift_m", "apex_m", "apex_x_m", "end_x_m", "end_y_m")


@pytest.mark.parametrize("name", list(VARIANTS))
def test_compiled_path_equals_the_numpy_rk4_integrator(name):
    s = VARIANTS[name]
    assert _compiled_eligible(s)
    got, ref = simulate(s), numpy_rk4(s)
    assert got.t.shape == ref.t.shape
    np.testing.assert_allclose(got.t, ref.t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.pos, ref.pos, rtol=RTOL.get(name, 0.0), atol=1e-9)
    np.testing.assert_allclose(got.vel, ref.vel, rtol=RTOL.get(name, 0.0), atol=1e-9)
    np.testing.assert_allclose(got.mach, ref.mach, rtol=0, atol=1e-12)
    assert set(got.summary) == set(ref.summary)
    for key, want in ref.summary.items():
        have = got.summary[key]
        if key in TIME_KEYS + LENGTH_KEYS + ("impact_velocity_mps", "impact_angle_deg"):
            if want is None:
                assert have is None, key
            else:
                assert have == pytest.approx(want, rel=RTOL.get(name, 0.0), abs=1e-9), key
        else:
            assert have == want, key
    assert got.notes == ref.notes


def test_edge_cases_are_what_their_names_say():
    """The variants above reach the branches they are named for (so the comparison covers them)."""
    apex = simulate(VARIANTS["apex and level, no ground, every 50 m"]).summary
    assert apex["apex_m"] > 100 and apex["range_m"] is not None and apex["apex_x_m"] < apex["range_m"]
    ground = simulate(VARIANTS["ground before max_range"])
    assert ground.summary["end_y_m"] == pytest.approx(-1.5, abs=1e-9) and ground.summary["end_x_m"] < 1000
    assert "launch.muzzle_height" in ground.summary["end"]
    none = simulate(VARIANTS["zero output points"])
    assert none.t.size == 0 and none.summary["unreached_ranges_m"] == [5000.0]
    beyond = simulate(VARIANTS["ranges, one beyond the ground"])
    assert beyond.t.size == 3 and beyond.summary["unreached_ranges_m"] == [5000.0]
    up = simulate(VARIANTS["near vertical (89.9 deg)"])
    assert up.summary["apex_m"] > 1000 and up.summary["range_m"] < 50 and np.all(np.diff(up.pos[:, 0]) > 0)
    assert simulate(VARIANTS["stopped at max_time"]).notes == ["stopped at max_time 1 s"]


def test_a_path_that_turns_back_goes_to_the_adaptive_integrator():
    """x must grow at every step for the compiled path's range lookups; a headwind faster than the bullet turns it
    back, and simulate then gives exactly the DOPRI5 answer."""
    from reconstruct.physics.wind import ConstantWind
    s = replace(variant(20.0, 0.0, step_range=None, step_time=0.5, max_range=None), wind=ConstantWind(tail=-900.0))
    y0 = np.array([0.0, 0.0, 0.0, 792.0 * np.cos(0.35), 792.0 * np.sin(0.35), 0.0])
    r = fast.shot_path(s.projectile, s.atmosphere, y0, dt=s.model.dt, t_max=s.model.max_time, x_max=np.inf,
                       y_floor=0.0, mode=fast.OUT_STEP_TIME, step=0.5, wind=(-900.0, 0.0, 0.0))
    assert r.status == 2
    got, ref = simulate(s), simulate(replace_model(s, method="dopri5"))
    np.testing.assert_array_equal(got.pos, ref.pos)
    assert got.summary == ref.summary


def test_the_cd_cell_hint_gives_the_plain_lookup_bit_for_bit():
    """_cd_near reads Cd in the previous stage's cell or the one below without an integer conversion; for any hint
    the value is the plain lookup's cd[i] + (m - i) slope[i] exactly (also beyond the grid, where m is clamped)."""
    s = load_shot(ROOT / "cases" / "shot_308_175gr.toml")
    cd = np.ascontiguousarray(s.projectile.drag.grid_cd, float)
    slope = fast._slope_of(cd)
    rng = np.random.default_rng(3)
    top = cd.shape[0] - 1.000001
    ms = np.concatenate([rng.uniform(0.0, cd.shape[0] + 5.0, 4000), np.arange(0.0, 40.0, 0.5), [top, top + 1e-7]])
    for m in ms:
        mm = min(m, top)
        i = int(mm)
        want = cd[i] + (mm - i) * slope[i]
        for hint in {i, i + 1, max(i - 1, 0), 0, 7, cd.shape[0] - 2}:
            got, cell, fcell = fast._cd_near(m, hint, float(hint), cd, slope)
            assert got == want and cell == i and fcell == float(i), (m, hint)


# ---- the batch kernel (crossings: blocks in lock-step, structure of arrays) against the numpy RK4 integrator ----------

@pytest.mark.parametrize("n", [50, 300])     # 50: the serial kernel; 300: the parallel (fastmath) one
def test_batch_kernel_equals_the_numpy_rk4_at_the_same_step(n):
    """Same RK4 at the same 15 ms step: the stations' positions agree far below the step error (the batch reads the
    air as per-step lines from a reciprocal-sound-speed table, at most 1.4e-9 relative from the plain one)."""
    from reconstruct.flight.integrate import Event, integrate
    from reconstruct.flight.shot_path import muzzle_state
    from reconstruct.flight.solvers.point_mass import PointMass
    from reconstruct.physics.atmosphere import StandardAtmosphere
    from reconstruct.physics.wind import ConstantWind
    s = load_shot(ROOT / "cases" / "shot_308_175gr.toml")
    p, atm = s.projectile, StandardAtmosphere()
    rng = np.random.default_rng(7)
    y0 = muzzle_state(792.48 * rng.uniform(0.97, 1.03, n), np.radians(rng.uniform(-0.5, 2.0, n)), n)
    wind = (1.0, 0.0, -2.0)
    X = [300.0, 1000.0]
    t, y = fast.crossings(p, atm, y0, X, dt=0.015, wind=wind)
    model = PointMass(p, atm, ConstantWind(tail=wind[0], vertical=wind[1], cross=wind[2]))
    ev = [Event(f"x{x}", lambda t, y, i, x=x: y[:, 0] - x, direction=1) for x in X]
    sol = integrate(model, 0.0, y0, 5.0, method="rk4", dt=0.015,
                    events=ev + [Event("end", lambda t, y, i: y[:, 0] - 1001.0, terminal=True, direction=1)])
    for k, x in enumerate(X):
        hit = sol.events[f"x{x}"]
        np.testing.assert_allclose(t[:, k], hit.t, rtol=0, atol=1e-9)
        np.testing.assert_allclose(y[:, k, :3], hit.y[:, :3], rtol=0, atol=1e-6)
        np.testing.assert_allclose(y[:, k, 3:], hit.y[:, 3:], rtol=0, atol=2e-3)   # the kernel's end slope: k4


def test_block_air_lines_are_the_air_table():
    """_block_tables / _block_air_cells: density and 1 / (a GRID_STEP) from the lines of a height's cell equal the
    plain table's interpolation there (to rounding) and the reciprocal of the interpolated speed of sound to 2e-9."""
    from reconstruct.physics.atmosphere import StandardAtmosphere
    from reconstruct.physics.drag import GRID_STEP
    s = load_shot(ROOT / "cases" / "shot_308_175gr.toml")
    cd, rho_tab, a_tab, alt0, _ = fast._tabled(s.projectile, StandardAtmosphere())
    air, cdt = fast._block_tables(cd, rho_tab, a_tab)
    hy = np.random.default_rng(2).uniform(-900.0, 15000.0, 4000)
    C = np.empty((4, hy.size))
    fast._block_air_cells(hy, alt0, air, C)
    u = (hy + alt0) / fast.ALT_STEP
    k = u.astype(int)
    rho_plain = rho_tab[k] + (u - k) * (rho_tab[k + 1] - rho_tab[k])
    a_plain = a_tab[k] + (u - k) * (a_tab[k + 1] - a_tab[k])
    np.testing.assert_allclose(C[0] + u * C[1], rho_plain, rtol=1e-13)
    np.testing.assert_allclose((C[2] + u * C[3]) * GRID_STEP * a_plain, 1.0, rtol=2e-9)   # measured: 1.4e-9
    np.testing.assert_array_equal(cdt[:, 0], cd)
