"""Scale-out on Dask (reconstruct.scaleout): the same results in-process, on a 2-worker LocalCluster and on an
existing scheduler, for the same seed; dask only imported on that path; clear errors for bad options or no dask."""

import json
import math
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

from reconstruct import scaleout
from reconstruct.errors import InputError

distributed = pytest.importorskip("distributed")   # the test extra installs it (pyproject: test = [..., dask])


def _m852_shot(max_range=120.0):
    from reconstruct.inputs.shot import Launch, ModelSettings, Shot
    from reconstruct.physics import aero as aeromod
    from reconstruct.physics.atmosphere import StandardAtmosphere
    from reconstruct.projectiles import bullets

    a = aeromod.mccoy_308_168()
    proj = replace(bullets.load("mccoy-308-168-sierra-m852"), diameter=a.diameter)
    return Shot(proj, StandardAtmosphere(), Launch(792.48, math.radians(0.6), muzzle_height=2.0),
                model=ModelSettings(max_range=max_range))


DISPERSION = dict(muzzle_velocity_sigma=3.0, quadrant_elevation_sigma=2e-4, muzzle_yaw_sigma=0.003,
                  muzzle_yaw_rate_sigma=20.0)


def _assert_same(a: dict, b: dict):
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)   # bit for bit (NaN where no event, in both)


@pytest.fixture(scope="module")
def threads_cluster():
    """An existing cluster to point --scheduler at (threads in this process: quick to start)."""
    import logging
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0",
                                       silence_logs=logging.ERROR)
    yield cluster
    cluster.close()


def test_six_dof_monte_carlo_on_a_two_worker_local_cluster_is_the_in_process_run(threads_cluster):
    """(The cluster's workers are threads here, to start in a second; `validate --workers 2` below runs on worker
    processes, and so do the 6-DOF Monte Carlo and the firing table in docs/scale_out.md's check.)"""
    shot = _m852_shot()
    local = scaleout.six_dof_monte_carlo(shot, 8, seed=11, chunk=3, **DISPERSION)
    dask = scaleout.six_dof_monte_carlo(shot, 8, seed=11, chunk=3, scheduler=threads_cluster.scheduler_address,
                                        progress=None, **DISPERSION)
    _assert_same(local, dask)
    # the chunking does not change a flight (each flight's draws come from its own index's seed)
    _assert_same(local, scaleout.six_dof_monte_carlo(shot, 8, seed=11, chunk=8, **DISPERSION))
    # and the flights really are dispersed and flown: another seed, other draws and other impacts
    other = scaleout.six_dof_monte_carlo(shot, 8, seed=12, chunk=3, **DISPERSION)
    assert np.unique(local["muzzle_velocity"]).size == 8
    assert not np.array_equal(local["end"][:, 2], other["end"][:, 2])
    assert np.all(local["status"] == local["status"][0]) and np.allclose(local["end"][:, 0], 120.0)
    assert np.std(local["end"][:, 1]) > 1e-4    # the heights at 120 m differ


def test_six_dof_monte_carlo_first_flights_do_not_depend_on_n():
    """Flight k's seed is task_seeds(seed, n)[k]: the first flights of a longer run are the shorter run."""
    shot = _m852_shot(60.0)
    a = scaleout.six_dof_monte_carlo(shot, 3, seed=5, chunk=2, **DISPERSION)
    b = scaleout.six_dof_monte_carlo(shot, 5, seed=5, chunk=2, **DISPERSION)
    for k in ("muzzle_velocity", "muzzle_yaw_rate", "end"):
        np.testing.assert_array_equal(a[k], b[k][:3])


def test_validate_with_two_workers_gives_the_same_json():
    from reconstruct.cli import app

    runner = CliRunner()
    args = ["validate", "--json", "--only", "peer-gehtsoft-g7_nowind"]
    base = runner.invoke(app, args)
    assert base.exit_code == 0, base.output
    dask = runner.invoke(app, args + ["--workers", "2"])
    assert dask.exit_code == 0, dask.output
    a, b = json.loads(base.stdout), json.loads(dask.stdout)
    assert a["groups"] and a["groups"] == b["groups"]
    assert a["groups"][0]["rows"]   # a group with rows (not an empty comparison)
    assert "local Dask cluster of 2 worker processes" in dask.stderr


def _slow_square(x):
    time.sleep(0.05 * (5 - x))   # the first tasks finish last
    return x * x


def _bad_input(x):
    if x == 2:
        raise InputError("task.toml", "launch.muzzle_velocity", "a speed", "fast")
    return x


def test_existing_scheduler_results_in_input_order_and_progress_on_stderr(threads_cluster, capsys):
    addr = threads_cluster.scheduler_address
    assert scaleout.map_tasks(_slow_square, range(5), scheduler=addr) == [0, 1, 4, 9, 16]
    err = capsys.readouterr().err
    assert f"running on the Dask scheduler at {addr}" in err and "scale-out: 5/5 tasks done" in err
    seen = []
    assert list(scaleout.iter_tasks(_slow_square, range(4), scheduler=addr,
                                    progress=lambda k, n: seen.append((k, n)))) == [0, 1, 4, 9]
    assert seen == [(1, 4), (2, 4), (3, 4), (4, 4)]


def test_a_task_input_error_comes_back_as_input_error(threads_cluster):
    with pytest.raises(InputError) as e:
        scaleout.map_tasks(_bad_input, range(4), scheduler=threads_cluster.scheduler_address, progress=None)
    assert e.value.source == "task.toml" and e.value.field == "launch.muzzle_velocity" and e.value.got == "fast"
    with pytest.raises(InputError):   # the same in-process
        scaleout.map_tasks(_bad_input, range(4))


def test_task_seeds_are_by_index():
    a, b = scaleout.task_seeds(3, 4), scaleout.task_seeds(3, 6)
    draws = [np.random.default_rng(s).random() for s in a]
    assert draws == [np.random.default_rng(s).random() for s in b[:4]]
    assert len(set(draws)) == 4


def test_without_dask_the_option_is_named_with_the_install_command(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "distributed", None)   # `import distributed` now raises ImportError
    with pytest.raises(InputError) as e:
        scaleout.map_tasks(abs, [1], workers=2)
    assert e.value.field == "--workers" and "pip install 'reconstruct[dask]'" in str(e.value)
    assert scaleout.map_tasks(abs, [-1, 2]) == [1, 2]    # the default path needs no dask
    from reconstruct.cli import app
    r = CliRunner().invoke(app, ["validate", "--json", "--only", "peer-gehtsoft-g7_nowind", "--workers", "2"])
    assert r.exit_code == 2
    err = json.loads(r.stdout)["error"]
    assert err["field"] == "--workers" and "reconstruct[dask]" in err["expected"]
    shot = tmp_path / "ft.toml"
    shot.write_text('bullet = "litz-308-175-smk-g7"\n[launch]\nmuzzle_velocity = "800 m/s"\n'
                    '[firing_table]\nelevations = ["3 deg"]\n')
    out = tmp_path / "ft.csv"
    r = CliRunner().invoke(app, ["firing-table", str(shot), "--csv", str(out), "--scheduler", "tcp://127.0.0.1:1"])
    assert r.exit_code == 2 and "--scheduler" in r.stderr and "reconstruct[dask]" in r.stderr
    assert not out.exists()


@pytest.mark.parametrize("kw, field", [({"workers": 0}, "--workers"), ({"workers": True}, "--workers"),
                                       ({"workers": 2, "scheduler": "tcp://h:8786"}, "--workers"),
                                       ({"scheduler": " "}, "--scheduler")])
def test_bad_options_are_input_errors(kw, field):
    with pytest.raises(InputError) as e:
        scaleout.check_options(kw.get("workers"), kw.get("scheduler"))
    assert e.value.field == field


def test_an_unreachable_scheduler_is_named(monkeypatch):
    monkeypatch.setattr(scaleout, "CONNECT_TIMEOUT", "1s")
    with pytest.raises(InputError) as e:
        scaleout.map_tasks(abs, [1], scheduler="tcp://127.0.0.1:1")
    assert e.value.field == "--scheduler" and "tcp://127.0.0.1:1" in str(e.value.got)


def test_the_default_path_imports_no_dask():
    """Neither scaleout alone nor a whole command's default path imports dask or distributed (pint would import
    dask.base when dask is installed; reconstruct.units hides it from pint while it loads)."""
    alone = ("import sys\nfrom reconstruct import scaleout\nassert scaleout.map_tasks(abs, [-2, 3]) == [2, 3]\n"
             "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed'))\nassert not bad, bad\n")
    command = ("import sys\nimport reconstruct.cli\nfrom reconstruct.firing import firing_table as ft\n"
               "shot, spec = ft.load_input(sys.argv[1])\nft.compute(shot, spec)\n"
               "from reconstruct.validation import validate\nvalidate.run_all('peer-gehtsoft-g7_nowind')\n"
               "from reconstruct import units\nunits.to_si('1 m', 'length', field='x')\n"
               "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed'))\nassert not bad, bad\n")
    from pathlib import Path
    shot = Path(__file__).resolve().parent.parent / "cases" / "shot_308_175gr.toml"
    for code in (alone, command):
        r = subprocess.run([sys.executable, "-c", code, str(shot)], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr


def test_a_firing_table_on_dask_is_the_in_process_table(threads_cluster, tmp_path):
    """More elevations than one block: the blocks fly as tasks and give the in-process table exactly."""
    from reconstruct.firing import firing_table as ft

    p = tmp_path / "big.toml"
    p.write_text('bullet = "litz-308-175-smk-g7"\n[launch]\nmuzzle_velocity = "800 m/s"\n'
                 '[firing_table]\nqe_from = "1 deg"\nqe_to = "21 deg"\nqe_step = "1 deg"\n')
    shot, spec = ft.load_input(p)
    local = ft.compute(shot, spec)
    dask = ft.compute(shot, spec, scheduler=threads_cluster.scheduler_address)
    assert len(local["rows"]) == ft.ELEVATIONS_PER_BLOCK + 1   # two blocks, two tasks
    assert json.dumps(local, sort_keys=True) == json.dumps(dask, sort_keys=True)

