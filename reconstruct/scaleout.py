"""Scale-out of independent tasks: in-process by default, on Dask (`dask.distributed`) when asked.

`map_tasks(fn, items)` is ``[fn(x) for x in items]``: a plain loop in this process unless ``workers`` (a
`LocalCluster` of that many worker processes on this machine) or ``scheduler`` (the address of a running Dask
scheduler, e.g. ``tcp://10.0.0.5:8786``) is given. The results come back in the order of ``items`` whatever order
the workers finish in, so a run on a cluster gives what the in-process run gives: every task's randomness must
come from its own seed, derived from its index (`task_seeds`), never from which worker ran it or when.

Dask is an optional dependency (``pip install 'reconstruct[dask]'``): it is imported only on the Dask path, so the
default path and the start of every command stay free of it. `check_options` turns a bad ``--workers`` /
``--scheduler`` (or a missing dask) into an `InputError` naming the option before any work starts.

`six_dof_monte_carlo` is the 6-DOF dispersion (thousands of flights) built on `map_tasks`. See docs/scale_out.md.
"""

from __future__ import annotations

import functools
import os
import sys
import time
from contextlib import contextmanager
from typing import Any, Callable, Iterable, Iterator

from reconstruct.errors import InputError

INSTALL_HINT = "pip install 'reconstruct[dask]'"
# the commands' option texts (validate, firing-table)
WORKERS_HELP = ("run the independent parts on a local Dask cluster of N worker processes (same results as without; "
                f"needs {INSTALL_HINT}; docs/scale_out.md)")
SCHEDULER_HELP = ("run the independent parts on the running Dask cluster at ADDRESS, e.g. tcp://10.0.0.5:8786 "
                  "(`dask scheduler`, `dask worker ADDRESS`; docs/scale_out.md)")
CONNECT_TIMEOUT = "20s"   # an unreachable --scheduler fails after this, naming the address


def task_seeds(seed: int, n: int) -> list:
    """``n`` independent seeds (numpy SeedSequences) for tasks 0..n-1, derived from ``seed`` and the task's index
    only: task k gets the same stream in-process and on any worker."""
    import numpy as np  # deferred: this module loads on every command that can scale out
    return np.random.SeedSequence(seed).spawn(n)


def dask_available() -> bool:
    try:
        import distributed  # noqa: F401  (deferred: dask loads only when it is used)
    except ImportError:
        return False
    return True


def check_options(workers: int | None, scheduler: str | None, *, source: str = "command line",
                  workers_field: str = "--workers", scheduler_field: str = "--scheduler") -> None:
    """An InputError for a bad --workers / --scheduler, or for either of them without dask installed."""
    if workers is not None and scheduler is not None:
        raise InputError(source, workers_field, f"either {workers_field} N (a local cluster) or {scheduler_field} "
                         "ADDRESS (an existing one), not both", f"{workers_field} {workers} and {scheduler_field} "
                         f"{scheduler}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(source, workers_field, "a number of worker processes, 1 or more", workers)
    if scheduler is not None and not str(scheduler).strip():
        raise InputError(source, scheduler_field, "the address of a running Dask scheduler, e.g. tcp://HOST:8786",
                         scheduler)
    if (workers is not None or scheduler is not None) and not dask_available():
        field = workers_field if workers is not None else scheduler_field
        raise InputError(source, field, f"dask.distributed installed to run on Dask ({INSTALL_HINT})",
                         "dask is not installed")


def map_tasks(fn: Callable[[Any], Any], items: Iterable, *, workers: int | None = None, scheduler: str | None = None,
              progress: Callable[[int, int], None] | str | None = "auto") -> list:
    """``[fn(x) for x in items]``, in the order of ``items``: in-process by default, else on Dask (see the module
    docstring). ``fn`` must be importable by the workers (a module-level function of an installed module, or a
    script's function: cloudpickle sends those by value). ``progress(done, total)`` is called after each task;
    "auto" prints a counter on stderr on the Dask path only; None says nothing. A task's exception is raised here
    (the remaining tasks are cancelled)."""
    return list(iter_tasks(fn, items, workers=workers, scheduler=scheduler, progress=progress))


def iter_tasks(fn: Callable[[Any], Any], items: Iterable, *, workers: int | None = None,
               scheduler: str | None = None, progress: Callable[[int, int], None] | str | None = "auto") -> Iterator:
    """`map_tasks` as a generator: each result as soon as it and all before it are done (in input order), so a
    caller can log as it goes."""
    items = list(items)
    check_options(workers, scheduler)
    total = len(items)
    if workers is None and scheduler is None:
        report = progress if callable(progress) else None
        for k, item in enumerate(items, 1):
            result = fn(item)
            if report is not None:
                report(k, total)
            yield result
        return
    report = _StderrCounter(total) if progress == "auto" else (progress if callable(progress) else None)
    with cluster_client(workers, scheduler) as client:
        from distributed import as_completed  # deferred: dask loads only when it is used
        # pure=False: two equal items are two tasks (a pure key would run them once and share the result)
        futures = client.map(functools.partial(_guarded, fn), items, pure=False)
        index = {f.key: k for k, f in enumerate(futures)}
        done: dict[int, Any] = {}
        next_k = 0
        try:
            for n_done, fut in enumerate(as_completed(futures), 1):
                ok, value = fut.result()    # re-raises the task's own exception (other than InputError)
                if not ok:
                    raise InputError(*value)
                done[index[fut.key]] = value
                if report is not None:
                    report(n_done, total)
                while next_k in done:
                    yield done.pop(next_k)
                    next_k += 1
        finally:
            client.cancel([f for f in futures if not f.done()])


@contextmanager
def cluster_client(workers: int | None = None, scheduler: str | None = None):
    """A `distributed.Client`: on a new LocalCluster of ``workers`` processes (one thread each; closed on exit), or
    connected to the running scheduler at ``scheduler`` (an unreachable one is an InputError naming it)."""
    check_options(workers, scheduler)
    import logging

    import distributed  # deferred: dask loads only when it is used
    if scheduler is not None:
        try:
            client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise InputError("command line", "--scheduler", "the address of a running Dask scheduler, e.g. "
                             "tcp://HOST:8786 (start one with `dask scheduler`, workers with `dask worker ADDRESS`)",
                             f"{scheduler} ({type(exc).__name__}: {exc})") from None
        where = f"the Dask scheduler at {scheduler}"
        cluster = None
    else:
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                           dashboard_address=":0", silence_logs=logging.ERROR)
        client = distributed.Client(cluster)
        where = f"a local Dask cluster of {workers} worker process{'es' if workers != 1 else ''}"
    try:
        # the workers import what the tasks need from the paths this process imports from (a script's folder)
        client.run(_extend_sys_path, [p for p in sys.path if p and os.path.isdir(p)])
        print(f"scale-out: running on {where}", file=sys.stderr, flush=True)
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _guarded(fn, item):
    """On a worker: (True, fn(item)), or (False, the InputError's fields): an InputError does not survive pickling
    (its __init__ takes four arguments), so it travels as its fields and is raised again by the client."""
    try:
        return True, fn(item)
    except InputError as exc:
        return False, (exc.source, exc.field, exc.expected, exc.got)


def _extend_sys_path(paths: list[str]) -> None:
    """On a worker: the client's import paths that exist there and are missing, appended (never shadowing)."""
    for p in paths:
        if p not in sys.path and os.path.isdir(p):
            sys.path.append(p)


class _StderrCounter:
    """'scale-out: k/N tasks done' on stderr: in place on a terminal, else at every tenth of the tasks."""

    def __init__(self, total: int):
        self.total = total
        self.t0 = time.perf_counter()
        self.tty = sys.stderr.isatty()
        self.step = max(1, total // 10)

    def __call__(self, done: int, total: int) -> None:
        if not (self.tty or done == total or done % self.step == 0):
            return
        line = f"scale-out: {done}/{total} tasks done ({time.perf_counter() - self.t0:.1f} s)"
        print(("\r" + line) if self.tty else line, end="\n" if (done == total or not self.tty) else "",
              file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------------------------------------------
# 6-DOF Monte Carlo: thousands of flights with dispersed launch conditions
# ----------------------------------------------------------------------------------------------------------------
MONTE_CARLO_KEYS = ("status", "end_t", "end", "level_t", "level", "apex_t", "apex")


def six_dof_monte_carlo(shot, n: int, *, seed: int = 0, muzzle_velocity_sigma: float = 0.0,
                        quadrant_elevation_sigma: float = 0.0, muzzle_yaw_sigma: float = 0.0,
                        muzzle_yaw_rate_sigma: float = 0.0, aero=None, chunk: int = 100, workers: int | None = None,
                        scheduler: str | None = None, progress="auto") -> dict:
    """``n`` 6-DOF flights of ``shot`` (reconstruct.flight.solvers.six_dof) with normally dispersed launch
    conditions, SI: muzzle velocity (m/s; the spin follows it, 2 pi V / twist), quadrant elevation (rad), muzzle yaw
    (pitch and yaw of the axis, rad, each axis) and muzzle yaw rate (q0, r0, rad/s, each axis); zero sigmas fly the
    nominal shot.

    Flight k draws its six normals from ``task_seeds(seed, n)[k]``, and the flights are flown in chunks of
    ``chunk`` (each chunk one compiled batch call, one task for `map_tasks`; every flight is integrated on its own,
    so the chunking does not change a flight): the result is the same in-process, on ``workers`` local processes or
    on the cluster at ``scheduler``, for the same seed.

    Returns numpy arrays in flight order: the draws ``muzzle_velocity`` (n,), ``quadrant_elevation`` (n,),
    ``muzzle_yaw`` (n, 2), ``muzzle_yaw_rate`` (n, 2), and the batch results of `simulate_6dof_batch`: ``status``,
    ``end_t``, ``end`` (n, 12) at the stop, ``level_t`` / ``level`` at the return to muzzle height, ``apex_t`` /
    ``apex``; and ``dt`` (the RK4 step, s)."""
    import numpy as np  # deferred: this module loads on every command that can scale out

    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise InputError("six_dof_monte_carlo", "n", "a number of flights, 1 or more", n)
    if not isinstance(chunk, int) or isinstance(chunk, bool) or chunk < 1:
        raise InputError("six_dof_monte_carlo", "chunk", "flights per task, 1 or more", chunk)
    sig = {"muzzle_velocity_sigma": muzzle_velocity_sigma, "quadrant_elevation_sigma": quadrant_elevation_sigma,
           "muzzle_yaw_sigma": muzzle_yaw_sigma, "muzzle_yaw_rate_sigma": muzzle_yaw_rate_sigma}
    for name, v in sig.items():
        if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
            raise InputError("six_dof_monte_carlo", name, "a finite standard deviation >= 0 (SI)", v)
    check_options(workers, scheduler)
    z = np.array([np.random.default_rng(s).standard_normal(6) for s in task_seeds(seed, n)])
    mv0, qe0 = shot.launch.muzzle_velocity, shot.launch.quadrant_elevation
    draws = {"muzzle_velocity": mv0 + muzzle_velocity_sigma * z[:, 0],
             "quadrant_elevation": qe0 + quadrant_elevation_sigma * z[:, 1],
             "muzzle_yaw": muzzle_yaw_sigma * z[:, 2:4],
             "muzzle_yaw_rate": muzzle_yaw_rate_sigma * z[:, 4:6]}
    blocks = [slice(a, min(a + chunk, n)) for a in range(0, n, chunk)]
    tasks = [(shot, aero, {k: v[b] for k, v in draws.items()}) for b in blocks]
    parts = map_tasks(_six_dof_chunk, tasks, workers=workers, scheduler=scheduler, progress=progress)
    out = {k: np.concatenate([p[k] for p in parts]) for k in MONTE_CARLO_KEYS}
    out["dt"] = parts[0]["dt"]
    return {**draws, **out}


def _six_dof_chunk(task) -> dict:
    """One task of `six_dof_monte_carlo`: a compiled batch of the chunk's flights."""
    import numpy as np

    from reconstruct.flight.solvers import six_dof  # deferred: numba and the compiled 6-DOF load only here

    shot, aero, d = task
    # the spin at the muzzle follows the muzzle velocity (2 pi V / twist): the nominal shot's spin scaled
    # and the RK4 step is the nominal shot's for every flight
    nominal = six_dof.prepare(shot, aero)
    spin = nominal.y0[0, 9] * d["muzzle_velocity"] / shot.launch.muzzle_velocity
    r = six_dof.simulate_6dof_batch(shot, aero, muzzle_yaw=d["muzzle_yaw"], muzzle_yaw_rate=d["muzzle_yaw_rate"],
                                    muzzle_velocity=d["muzzle_velocity"], quadrant_elevation=d["quadrant_elevation"],
                                    spin=spin, dt=nominal.dt)
    out = {k: r[k] for k in (*MONTE_CARLO_KEYS, "dt")}
    for ev in ("level", "apex"):   # the compiled batch leaves the state of an event not reached unset: NaN, as documented
        out[ev] = np.where(np.isfinite(out[f"{ev}_t"])[:, None], out[ev], np.nan)
    return out
