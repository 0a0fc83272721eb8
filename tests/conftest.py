import gc
import os

import pytest

os.environ.setdefault("CI", "true")  # rerun CLI: no analytics banner
os.environ.setdefault("RERUN_TELEMETRY_ENABLED", "false")
# One BLAS thread per process: the suite runs one pytest-xdist worker per core, and OpenBLAS threads on top of them
# only spin against each other (a quarter to a third less CPU for the diagnosis and inverse tests). Set here, before
# numpy is imported; the workers and the commands that tests start inherit it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# numba's parallel kernels run on OpenMP threads; idle ones sleep rather than spin against the other worker
# (point_mass_fast + inverse_refine + diagnose_sanity: 24 -> 21 s CPU). Same threads, same results.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


# Textual's pilot waits for the app to go idle after every key in 20 ms slices (textual._wait): typing a path costs
# 4 s of waiting for 0.5 s of work. 5 ms slices keep the same test of idleness (under 5 % CPU in a slice) at a quarter
# of the wait; the TUI tests are a third of the suite's time.
try:
    import textual._wait as _textual_wait
    _textual_wait.SLEEP_GRANULARITY = 1 / 200
    _textual_wait.SLEEP_IDLE = _textual_wait.SLEEP_GRANULARITY / 20
except ImportError:   # the TUI extra is not installed: its tests skip
    pass


# Python's cyclic garbage collector: a full (generation 2) collection walks every tracked object, and after the test
# modules are imported that is the whole of scipy, numba, pint, textual and the library: 0.2-0.4 s a collection on
# this machine. A Textual app builds a hundred thousand objects that live as long as the app, so a TUI test sets off
# one or two full collections, and in test_tui_first_hour.py they were a quarter of the time (16 of 66 s). Freezing
# what is alive after collection, and again after each test (gc.freeze: moved to a generation the collector does
# not walk; freed as usual when their reference count drops), leaves the collector only the objects of the test
# that runs. The objects are the same and garbage is still collected: each test's garbage at its teardown at the
# latest (the gc.collect() just before each freeze). A cycle that was alive at a freeze and dies later (Textual's
# render caches) waits for the next full walk: one after every 200 000 newly frozen objects (a few TUI tests).
_FULL_WALK_EVERY = 200_000
_frozen_after_full_walk = [0]


def _full_walk_and_freeze():
    gc.unfreeze()
    gc.collect()
    gc.freeze()
    _frozen_after_full_walk[0] = gc.get_freeze_count()


def pytest_collection_finish(session):
    _full_walk_and_freeze()


@pytest.hookimpl(trylast=True)
def pytest_runtest_teardown(item, nextitem):
    gc.collect()
    gc.freeze()
    if gc.get_freeze_count() > _frozen_after_full_walk[0] + _FULL_WALK_EVERY:
        _full_walk_and_freeze()


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true", default=False, help="run the full (slow) sweeps")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--run-slow"):
        return
    skip = pytest.mark.skip(reason="full sweep: run with --run-slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)

def pytest_sessionstart(session):
    """Compile (or load) the numba kernels once, in the controlling process, before any worker or child process needs
    them: in a fresh checkout the first solve compiles them for tens of seconds, which the tests that time a child
    process (the signal tests) or a TUI solve (the cancel test) must not pay. The kernels cache to disk."""
    if hasattr(session.config, "workerinput"):      # a pytest-xdist worker: the controller has done it
        return
    try:
        from reconstruct.flight.solvers import point_mass_fast
        if not point_mass_fast.available():
            return
        from reconstruct.inputs.examples import examples_dir
        from reconstruct.inputs.scene import load_case
        from reconstruct.inverse import solve
        solve(load_case(examples_dir() / "indoor-pistol-two-perforations.toml"), 600, 0)
        # the diagnosis's compiled extended point mass (about 17 s CPU to compile in a fresh checkout)
        from reconstruct.diagnosis.diagnose import diagnose
        from reconstruct.inputs.observations import load_session
        diagnose(load_session(examples_dir() / "sessions" / "radar_308_crosswind.toml"))
        # the 6-DOF kernels (one flight and a batch): about 8 s CPU each to compile
        import math
        from dataclasses import replace

        from reconstruct import scaleout
        from reconstruct.flight.simulate import simulate
        from reconstruct.inputs.shot import Launch, ModelSettings, Shot
        from reconstruct.physics import aero as aeromod
        from reconstruct.physics.atmosphere import StandardAtmosphere
        from reconstruct.projectiles import bullets
        proj = replace(bullets.load("mccoy-308-168-sierra-m852"), diameter=aeromod.mccoy_308_168().diameter)
        shot = Shot(proj, StandardAtmosphere(), Launch(792.48, math.radians(0.6), muzzle_height=2.0),
                    model=ModelSettings(solver="6dof", max_range=20.0))
        simulate(shot)
        scaleout.six_dof_monte_carlo(replace(shot, model=ModelSettings(max_range=20.0)), 2, seed=0, chunk=2,
                                     progress=None)
    except Exception as exc:   # never stop the run here: the tests report what is wrong
        print(f"conftest: warming the compiled kernels failed: {exc}")
