"""Parameter sweeps: a grid of runs scheduled with dask.distributed, kept in a store.

``sweep(store, a_a0=[..], b_a0=[..], rate=[..], protocol=[..], k=.., Sigma0=..)`` runs
every combination that its store does not hold yet and returns the store as an
``xarray.Dataset``.  Runs execute in worker processes (one thread each, BLAS
single-threaded); results stream back as they finish and are written by one writer, the
calling process, under the store's lock (see adhesion_db.database.store for the durability rules).

Schedulers
----------
``scheduler=None``
    a local cluster: ``LocalCluster(n_workers=workers or 2, threads_per_worker=1,
    processes=True)`` with OPENBLAS/OMP/MKL_NUM_THREADS=1 in the workers' environment.
``scheduler="tcp://host:8786"``
    an existing cluster, e.g. ``dask scheduler`` on one machine and
    ``OPENBLAS_NUM_THREADS=1 dask worker tcp://host:8786 --nworkers N --nthreads 1`` on
    the others, or a dask-jobqueue cluster (pass ``cluster.scheduler_address``); a
    ``distributed.Client`` is accepted too.  Workers need adhesion_db installed; they need
    no access to the store file (only the calling process writes it).  BLAS is limited to
    one thread inside each task (threadpoolctl) whatever the workers' environment.  Dask's
    nanny sets MALLOC_TRIM_THRESHOLD_=65536 in its workers, which slows the solver down
    1.7-2x: start them with ``--no-nanny``, or with the dask config
    ``distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_: null`` (the local
    cluster does the latter).
``scheduler="serial"`` (or ``"sync"``)
    in the calling process, one run after the other: for tests and debugging.
"""
from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import importlib
import inspect
import json
import logging
import math
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass

import numpy as np

from ..physics.greens import make_foundation
from ..physics.numerics import SOLVER_VERSION, Numerics
from ..physics.runspec import RunSpec
from ..physics.protocol import Trapezoid, get_protocol
from .cluster import (BLAS_ENV, DEFAULT_WORKERS, NO_MALLOC_TRIM, in_worker_reimport,  # noqa: F401
                      start_local_cluster)
from .store import (STATUS_FAILED, STATUS_MISSING, RunRecord, Store, StoreLock, StoreMeta,
                    now_iso, open_store, package_version)
from ..physics.validation import InputTypeError, check_bool, check_int, check_real, describe

DEFAULT_RUNNER = "adhesion_db.physics.solver:simulate"

#: allowed ranges of the grid values (the solver may be stricter)
RANGES = {"a_a0": (0.0, 1e4), "b_a0": (0.0, 1e6), "rate": (0.0, 1e8)}


# --------------------------------------------------------------------------------------
# inputs


def _values(name, values):
    if values is None or isinstance(values, (str, bytes, dict)):
        raise InputTypeError(f"{name} must be a number or a list of numbers, got "
                             f"{describe(values)}")
    if np.ndim(values) == 0:
        values = [values]
    lo, hi = RANGES[name]
    out = []
    for v in np.ravel(np.asarray(values, dtype=object)):
        x = check_real(name, v, lo, hi, lo_open=True)
        if x not in out:
            out.append(x)
    if not out:
        raise ValueError(f"{name} must hold at least one value in ({lo:g}, {hi:g}]")
    return out


def _protocols(protocol):
    if isinstance(protocol, (str, Trapezoid)):
        protocol = [protocol]
    elif protocol is None or isinstance(protocol, (bytes, dict)) or np.ndim(protocol) == 0:
        raise InputTypeError(f"protocol must be T1..T6, a Trapezoid or a list of them, got "
                             f"{describe(protocol)}")
    out = []
    for p in protocol:
        t = get_protocol(p)
        old = next((o for o in out if o.name == t.name), None)
        if old is None:
            out.append(t)
        elif old != t:
            raise ValueError(f"protocol: two different trapezoids are named {t.name!r}")
    if not out:
        raise ValueError("protocol must hold at least one protocol (T1..T6 or a Trapezoid)")
    return out


def resolve_runner(runner):
    """A callable, or "module:function" imported (in the process that calls it)."""
    if callable(runner):
        return runner
    if isinstance(runner, str) and ":" in runner:
        mod, _, fn = runner.partition(":")
        try:
            f = getattr(importlib.import_module(mod), fn)
        except (ImportError, AttributeError) as e:
            raise ValueError(f"runner {runner!r} cannot be imported: {e}") from None
        if not callable(f):
            raise ValueError(f"runner {runner!r} is not a function (a {type(f).__name__})")
        return f
    err = ValueError if isinstance(runner, str) else InputTypeError
    raise err(f"runner must be a callable or 'module:function', got {describe(runner)}")


def _check_runner_accepts(fn, runner, kw):
    """Refuse, before any run, a runner that cannot take the arguments of a run."""
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):   # a builtin or C function: nothing to check
        return
    try:
        sig.bind(**kw)
    except TypeError as e:
        name = runner if isinstance(runner, str) else getattr(fn, "__name__", repr(fn))
        raise InputTypeError(f"runner {name}: it cannot take the arguments of a run "
                             f"({', '.join(kw)}): {e}") from None


def _check_scheduler(scheduler):
    """'serial' or 'dask' for a valid ``scheduler``."""
    if isinstance(scheduler, str) and scheduler in ("serial", "sync"):
        return "serial"
    if scheduler is None or hasattr(scheduler, "submit"):
        return "dask"
    allowed = "None, 'serial', 'sync', a 'tcp://host:port' address or a distributed.Client"
    if not isinstance(scheduler, str):
        raise InputTypeError(f"scheduler must be {allowed}; got {describe(scheduler)}")
    if "://" not in scheduler:
        raise ValueError(f"scheduler must be {allowed}; got {scheduler!r}")
    return "dask"


def _check_store_path(store):
    if isinstance(store, (bool, np.bool_)) or not isinstance(store, (str, os.PathLike)):
        raise InputTypeError(f"store must be the path of a netCDF file, got {describe(store)}")
    path = os.fspath(store)
    if isinstance(path, bytes):
        path = os.fsdecode(path)
    if not path.strip():
        raise ValueError("store must be the path of a netCDF file, got an empty path")
    if os.path.isdir(path):
        raise ValueError(f"store: {path} is a folder; give the path of a netCDF file in it "
                         f"(e.g. {os.path.join(path, 'sweep.nc')})")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise ValueError(f"store: the folder {parent} of {path} does not exist")
    return path


# --------------------------------------------------------------------------------------
# the task (runs in a worker)


def execute(runner, kw: dict, meta: StoreMeta) -> RunRecord:
    """Run one point of the grid and return it as a RunRecord (a failure is a record too)."""
    t0 = time.perf_counter()
    try:
        from threadpoolctl import threadpool_limits
        limit = threadpool_limits(limits=1)
    except Exception:  # threadpoolctl missing or confused: the env vars still apply
        limit = None
    try:
        fn = resolve_runner(runner)
        run = fn(**kw)
        rec = RunRecord.from_run(run)
    except Exception as e:  # a failed run is data, not a crash of the sweep
        rec = RunRecord.failed(kw["b_a0"], kw["a_a0"], kw["rate"], kw["protocol"],
                               f"{type(e).__name__}: {e}", time.perf_counter() - t0, meta)
    finally:
        if limit is not None:
            limit.restore_original_limits()
    return rec


@contextlib.contextmanager
def _sigint_deferred():
    """SIGINT held back (blocked, not lost) while a finished run is saved and counted, so
    that a Ctrl-C never lands between the two: the count the interrupted sweep reports is
    what the store holds.  Only in the main thread (where Python raises
    KeyboardInterrupt) and where the platform can block signals."""
    if threading.current_thread() is not threading.main_thread() or \
            not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


@contextlib.contextmanager
def _sigint_ignored_while_spawning():
    """SIGINT ignored while the local cluster starts its worker processes: they inherit
    the ignored SIGINT, so a terminal's Ctrl-C (sent to the whole process group) does not
    kill them half-started with tracebacks, nor interrupt the cluster half-built.  A
    Ctrl-C in these few seconds is lost; one after them stops the sweep as usual."""
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGINT) is None:
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def dask_setup(worker):
    """Preload of the local cluster's workers (``distributed.worker.preload``): they ignore
    SIGINT, so that Ctrl-C in a terminal (sent to the whole process group) stops the sweep
    through its calling process -- which saves what is finished and closes the cluster --
    instead of killing the workers with tracebacks."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _warm_up(runner):
    import xarray  # noqa: F401  (what every run builds)
    if runner is not None:
        resolve_runner(runner)


# --------------------------------------------------------------------------------------
# progress


@dataclass
class SweepProgress:
    """State of a sweep, passed to a ``progress`` callable after every run."""

    total: int            # runs to compute in this call
    done: int = 0         # finished (detached or not detached)
    failed: int = 0       # finished with a failure
    elapsed: float = 0.0  # s since the first run was started
    eta: float = math.nan  # s, estimated time left
    store_seconds: float = 0.0  # s spent writing the store (journal + merges)
    run_seconds: float = 0.0    # sum of the runs' wall times
    finished: bool = False
    last: str = ""        # the run that just finished, e.g. "b_a0=1 a_a0=10 rate=0.1 T2: detached"
    interrupted: bool = False   # the sweep was stopped (Ctrl-C) before its end
    error: str = ""       # the error that stopped the sweep before its end, if any

    @property
    def left(self) -> int:
        return self.total - self.done - self.failed

    def eta_text(self) -> str:
        """'~2m10s left'; never '~0s' while runs are left ('' once none is)."""
        if self.left <= 0 or self.finished:
            return ""
        if not math.isfinite(self.eta):
            return "time left known after the first run"
        return "<1s left" if self.eta < 1.0 else f"~{_hms(self.eta)} left"

    def line(self) -> str:
        """The progress bar of a terminal."""
        n = self.done + self.failed
        width = 24
        fill = int(width * n / self.total) if self.total else width
        eta = self.eta_text()
        end = " (interrupted)" if self.interrupted else " (stopped by an error)" \
            if self.error else ""
        return (f"[{'#' * fill}{'.' * (width - fill)}] {n}/{self.total}: {self.done} done, "
                f"{self.failed} failed, {self.left} left, {_hms(self.elapsed)} elapsed"
                f"{', ' + eta if eta else ''}{end}")

    def log_line(self) -> str:
        """One line of a log (not a terminal): the run that finished and the counts."""
        n = self.done + self.failed
        if self.finished:
            what = ("interrupted" if self.interrupted else
                    f"stopped by an error ({self.error})" if self.error else "finished")
            return (f"sweep {what}: {n}/{self.total} runs computed ({self.done} done, "
                    f"{self.failed} failed, {self.left} left) in {_hms(self.elapsed)}")
        eta = self.eta_text()
        return (f"run {n}/{self.total} {self.last}; {self.done} done, {self.failed} failed, "
                f"{self.left} left, {_hms(self.elapsed)} elapsed{', ' + eta if eta else ''}")


def _hms(s):
    s = int(round(s))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else (
        f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s")


class _BarProgress:
    """A progress bar redrawn in place (``\r``) at most 5 times a second: a terminal
    (``\x1b[K`` clears the rest of the line) or a notebook (which keeps only the text after
    the last ``\r`` of a stream; padded with spaces instead)."""

    def __init__(self, stream=None, ansi=True):
        self.stream = stream or sys.stderr
        self.ansi = ansi
        self.last = 0.0
        self.width = 0

    def __call__(self, p: SweepProgress):
        now = time.monotonic()
        if not p.finished and now - self.last < 0.2:
            return
        self.last = now
        text = p.line()
        if self.ansi:
            out = "\r" + text + "\x1b[K"
        else:
            out = "\r" + text.ljust(self.width)
        self.width = max(self.width, len(text))
        self.stream.write(out + ("\n" if p.finished else ""))
        self.stream.flush()


class _LogProgress:
    """One line per finished run (and one at the end), for a log file or a pipe."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr

    def __call__(self, p: SweepProgress):
        self.stream.write(f"adhesion_db: {p.log_line()}\n")
        self.stream.flush()


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):   # no isatty, or a closed stream
        return False


def _in_notebook() -> bool:
    """True inside a Jupyter kernel (its stderr is not a TTY but shows a redrawn line)."""
    ipy = sys.modules.get("IPython")
    if ipy is None or "ipykernel" not in sys.modules:
        return False
    try:
        shell = ipy.get_ipython()
    except Exception:
        return False
    return shell is not None and type(shell).__name__ == "ZMQInteractiveShell"


def _check_progress(progress):
    if progress is None or callable(progress) or progress in ("bar", "log"):
        return progress
    if isinstance(progress, (bool, np.bool_)):
        return bool(progress)
    raise InputTypeError(f"progress must be None, True, False, 'bar', 'log' or a callable "
                         f"taking a SweepProgress; got {describe(progress)}")


def _progress_sink(progress, stream=None):
    """The callable that shows the progress: ``progress`` itself if callable; None (the
    default) or True: a bar on a terminal or in a notebook, one line per finished run
    otherwise (a log); "bar" or "log" to choose; False: nothing."""
    if callable(progress):
        return progress
    if progress is False:
        return None
    stream = stream or sys.stderr
    if progress == "log":
        return _LogProgress(stream)
    if progress == "bar" or _isatty(stream):
        return _BarProgress(stream, ansi=_isatty(stream) or not _in_notebook())
    if _in_notebook():
        return _BarProgress(stream, ansi=False)
    return _LogProgress(stream)


class SweepInterrupted(KeyboardInterrupt):
    """A sweep stopped by Ctrl-C (a KeyboardInterrupt): every run finished before it is
    saved in the store; the same sweep run again computes only the others."""

    def __init__(self, store, computed, failed, stored, grid):
        super().__init__(store, computed, failed, stored, grid)
        self.store, self.computed, self.failed = store, computed, failed
        self.stored, self.grid = stored, grid

    def __str__(self):
        return (f"sweep of {self.store} interrupted: {self.computed} runs of this sweep saved "
                f"({self.failed} of them failed); {self.stored} of the {self.grid} runs of "
                f"the grid are in the store, {self.grid - self.stored} still to compute: run "
                f"the same sweep again to compute only those")


# --------------------------------------------------------------------------------------
# executors: each yields RunRecords as runs finish


def _serial(tasks, runner, meta):
    for kw in tasks:
        yield kw, execute(runner, kw, meta)


def expected_cost(kw):
    """A rank of a run's cost, so that the dearest runs start first (no worker then idles
    while the last long run finishes): the warm time of the default numerics grows about as
    (a/a0)^1.16 (1 + b/a0)^0.40 rate^-0.07 (fitted on the 271 runs of the paper's stores;
    the rate is left out)."""
    return float(kw["a_a0"]) * math.sqrt(1.0 + float(kw["b_a0"]))


def worker_homes(tasks, addresses):
    """A preferred worker for each task (a list parallel to ``tasks``): the runs that share
    a layer matrix (the same a/a0 and b/a0) go to one worker, which builds the matrix once
    and reuses it from its cache, and the groups are spread over the workers by expected
    cost (largest first onto the least loaded).  A preference, not a restriction: an idle
    worker still takes (steals) queued runs."""
    if not addresses:
        return [None] * len(tasks)
    groups = {}
    for i, kw in enumerate(tasks):
        groups.setdefault((kw["a_a0"], kw["b_a0"]), []).append(i)
    load = {a: 0.0 for a in addresses}
    home = [None] * len(tasks)
    for members in sorted(groups.values(),
                          key=lambda m: -sum(expected_cost(tasks[i]) for i in m)):
        addr = min(addresses, key=load.get)
        for i in members:
            home[i] = [addr]
            load[addr] += expected_cost(tasks[i])
    return home


def _dask(tasks, runner, meta, scheduler, workers, say=None):
    from distributed import Client, as_completed

    cluster = client = None
    own = True
    if scheduler is None:
        import dask
        n = DEFAULT_WORKERS if workers is None else check_int("workers", workers, 1, 1024)
        if say is not None:
            say(f"starting a local cluster of {n} worker processes (Ctrl-C is ignored until "
                f"they are up) ...")
        # the workers ignore Ctrl-C (a terminal sends it to them too): the sweep stops them
        with dask.config.set({"distributed.worker.preload": [__name__]}), \
                _sigint_ignored_while_spawning():
            client, cluster = start_local_cluster(n)
    elif isinstance(scheduler, Client):
        client, own = scheduler, False
    else:
        client = Client(scheduler, timeout="30s")
    futures = {}
    try:
        # imports in the workers now, so that the first runs (and the ETA) don't pay them
        client.run(_warm_up, runner if isinstance(runner, str) else None)
        home = worker_homes(tasks, sorted(client.scheduler_info()["workers"]))
        for i, kw in enumerate(tasks):     # in the order given: the dearest first
            p = kw["protocol"]
            key = (f"adb-run-b{kw['b_a0']:g}-a{kw['a_a0']:g}-r{kw['rate']:g}-{p.name}-"
                   f"{os.urandom(4).hex()}")
            fut = client.submit(execute, runner, kw, meta, key=key, pure=False,
                                priority=expected_cost(kw), workers=home[i],
                                allow_other_workers=True)
            futures[fut.key] = (fut, kw)
        yield None, None   # cluster up and runs submitted: the clock of the ETA starts
        for fut in as_completed([f for f, _ in futures.values()]):
            kw = futures.pop(fut.key)[1]
            if fut.status != "finished":
                try:
                    exc = fut.exception()
                except BaseException as e:  # cancelled
                    exc = e
                rec = RunRecord.failed(kw["b_a0"], kw["a_a0"], kw["rate"], kw["protocol"],
                                       f"worker error {type(exc).__name__}: {exc}", math.nan,
                                       meta)
            else:
                rec = fut.result()
            fut.release()
            yield kw, rec
    finally:
        if futures:
            client.cancel([f for f, _ in futures.values()])
        if own:
            client.close()
            if cluster is not None:
                cluster.close()


# --------------------------------------------------------------------------------------
# the sweep


def sweep(store, a_a0, b_a0, rate, protocol=("T2",), *, scheduler=None, workers=None,
          retry_failed=False, progress=None, runner=DEFAULT_RUNNER, lock_timeout=None,
          flush_interval=10.0, **spec):
    """Compute the runs of a grid that ``store`` lacks; return the store as a Dataset.

    Parameters
    ----------
    store : path of the netCDF store (created if absent).  It holds one material and one
        numerics: a store of other k, Sigma0, foundation, nu, numerics, solver version or
        fields is refused with a message saying what differs.
    a_a0, b_a0, rate : number or list of numbers, the grid (union with the store's grid:
        combinations not computed are NaN with status "missing").
    protocol : "T1".."T6", a Trapezoid, or a list of them.
    **spec : the keyword arguments of ``simulate`` beyond the grid point (k, Sigma0,
        foundation, nu, geometry, material, law, fields, numerics or M / mesh / numerics
        settings: :class:`~adhesion_db.physics.runspec.RunSpec`), checked once here and
        passed to the runner of every run.
    scheduler : None (local cluster), "tcp://host:port", a distributed.Client, or
        "serial"/"sync" (in this process).  See the module docstring.
    workers : number of worker processes of the local cluster (default 2; only with
        scheduler=None).
    retry_failed : recompute runs stored as failed (otherwise they are kept as they are).
    progress : None or True (default): a bar on a terminal or in a notebook, one line per
        finished run on a stderr that is neither (a log); "bar" or "log" to choose; False:
        nothing; or a callable taking a :class:`SweepProgress`.
    runner : the function computing one run (default "adhesion_db.physics.solver:simulate"), a
        callable importable by the workers or a "module:function" string.
    lock_timeout : seconds (>= 0) to wait for another sweep holding the store (None or inf:
        wait as long as it takes, printing once who holds it; 0: raise StoreLocked at once).
    flush_interval : seconds between merges of the journal into the store file (each
        finished run is durable at once in the journal; see adhesion_db.database.store).

    Every argument is checked before a cluster starts or the store is touched (the grid,
    the material, ``nu`` -- required for foundation="bonded", refused for "frictionless"
    --, the numerics, ``fields``, the options, and that the runner takes the arguments of
    a run): a wrong type raises :class:`~adhesion_db.physics.validation.InputTypeError`
    (a TypeError and a ValueError), a wrong value ValueError, naming the parameter.

    Ctrl-C (KeyboardInterrupt) stops the sweep with every finished run saved, and raises
    :class:`SweepInterrupted` (a KeyboardInterrupt) saying how many; the same call again
    computes only the runs left.  The local cluster's workers ignore SIGINT (a terminal
    sends Ctrl-C to them too; the sweep closes them), and while they start (a few
    seconds) Ctrl-C is ignored, so that none is killed half-started.
    """
    if in_worker_reimport():
        raise RuntimeError(
            "adb.sweep was called by a worker process re-importing the script that started "
            "the sweep: it would wait forever for the store's lock.  Put the script's code "
            "under `if __name__ == \"__main__\":`")
    # ---- inputs: every argument checked before a cluster starts or the store is touched
    path = _check_store_path(store)
    a_list, b_list, r_list = _values("a_a0", a_a0), _values("b_a0", b_a0), _values("rate", rate)
    protos = _protocols(protocol)
    run_spec = RunSpec.build(**spec)    # a typo (fields, nu, numerics) never reaches the store
    spec = _normalised(spec, run_spec)
    retry_failed = check_bool("retry_failed", retry_failed)
    mode = _check_scheduler(scheduler)
    if workers is not None:
        workers = check_int("workers", workers, 1, 1024)
        if scheduler is not None:
            raise ValueError(f"workers={workers} applies to the local cluster only "
                             f"(scheduler=None), not to scheduler={scheduler!r}")
    if lock_timeout is not None:
        lock_timeout = check_real("lock_timeout", lock_timeout, 0.0, None, allow_inf=True)
        if math.isinf(lock_timeout):
            lock_timeout = None
    flush_interval = check_real("flush_interval", flush_interval, 0.0, 1e6)
    progress = _check_progress(progress)
    fn = resolve_runner(runner)   # a typo fails here, before any cluster starts
    _check_runner_accepts(fn, runner, dict(a_a0=a_list[0], b_a0=b_list[0], rate=r_list[0],
                                           protocol=protos[0], **spec))
    meta = StoreMeta.from_identity(run_spec.identity(), fields=run_spec.fields)
    sink = _progress_sink(progress)

    def notify(msg):
        print(f"adhesion_db: {msg}", file=sys.stderr, flush=True)

    with StoreLock(path, timeout=lock_timeout, notify=notify):
        st = Store.open_or_create(path, meta)
        st.add_grid(b_list, a_list, r_list, protos)
        tasks = []
        for b in b_list:
            for a in a_list:
                for r in r_list:
                    for p in protos:
                        key = st.key(b, a, r, p.name)
                        s = st.status(key)
                        if s == STATUS_MISSING or (retry_failed and s == STATUS_FAILED):
                            tasks.append(dict(a_a0=key[1], b_a0=key[0], rate=key[2],
                                              protocol=p, **spec))
        # the dearest runs first: fewer idle workers at the end
        tasks.sort(key=expected_cost, reverse=True)
        # the grid (and any journal of an interrupted sweep) on disk before computing
        st.flush(note=None)
        state = SweepProgress(total=len(tasks))
        computed = failed = 0
        interrupted = None
        if tasks:
            results = (_serial(tasks, runner, meta) if mode == "serial" else
                       _dask(tasks, runner, meta, scheduler, workers,
                             say=notify if sink is not None else None))
            t_start = time.monotonic()
            last_flush, flush_cost = time.monotonic(), 0.0
            try:
                for kw, rec in results:
                    if rec is None:
                        t_start = time.monotonic()
                        continue
                    rec = _check_key(rec, kw)
                    with _sigint_deferred():      # saved and counted, or neither
                        st.add_run(rec)
                        st.journal(rec)
                        computed += 1
                        if rec.status == STATUS_FAILED:
                            failed += 1
                            state.failed += 1
                        else:
                            state.done += 1
                    now = time.monotonic()
                    # merge the journal now and then; never spend > ~5 % of the time on it
                    if now - last_flush >= max(flush_interval, 20.0 * flush_cost):
                        t0 = time.perf_counter()
                        st.flush()
                        flush_cost = time.perf_counter() - t0
                        last_flush = time.monotonic()
                    if sink is not None:
                        state.elapsed = now - t_start
                        n = state.done + state.failed
                        state.eta = state.elapsed / n * state.left if n else math.nan
                        state.store_seconds = st.write_seconds
                        state.run_seconds += float(rec.info.get("wall_time", 0.0) or 0.0)
                        state.last = _describe_run(kw, rec)
                        sink(dataclasses.replace(state))
            except KeyboardInterrupt as e:   # Ctrl-C: what is finished is saved (journal)
                interrupted = e
            except BaseException as e:
                state.error = type(e).__name__
                raise
            finally:
                results.close()
                st.flush(note=f"sweep: {computed} runs computed ({failed} failed) on "
                              f"{'this process' if mode == 'serial' else 'dask'}"
                              + (" (interrupted)" if interrupted is not None else ""))
                st.close()
                if sink is not None:
                    state.finished = True
                    state.interrupted = interrupted is not None
                    state.elapsed = time.monotonic() - t_start
                    state.eta = 0.0 if interrupted is None else math.nan
                    state.store_seconds = st.write_seconds
                    sink(dataclasses.replace(state))
            if interrupted is not None:
                grid = [st.key(b, a, r, p.name) for b in b_list for a in a_list
                        for r in r_list for p in protos]
                stored = sum(st.status(key) != STATUS_MISSING for key in grid)
                raise SweepInterrupted(path, computed, failed, stored, len(grid)) \
                    from interrupted
    return open_store(path)


def _normalised(spec: dict, run_spec: RunSpec) -> dict:
    """The runner's keyword arguments: the user's, with k, Sigma0 and fields as checked
    (a runner with simulate's signature gets what simulate would take)."""
    out = dict(spec)
    out["fields"] = run_spec.fields
    out["Sigma0"] = run_spec.Sigma0
    if "material" not in spec:
        out["k"] = run_spec.material.k
    return out


def _describe_run(kw, rec) -> str:
    """'b_a0=1 a_a0=10 rate=0.1 T2: detached (1.2 s)' for the log."""
    from ..schema import STATUS_NAMES
    code = rec.status
    name = STATUS_NAMES[code] if 0 <= code < len(STATUS_NAMES) else str(code)
    wall = rec.info.get("wall_time")
    took = f" ({wall:.3g} s)" if isinstance(wall, (int, float)) and math.isfinite(wall) else ""
    msg = ""
    if code == STATUS_FAILED:
        msg = f" [{str(rec.info.get('status_message', ''))[:120]}]"
    return (f"b_a0={kw['b_a0']:g} a_a0={kw['a_a0']:g} rate={kw['rate']:g} "
            f"{kw['protocol'].name}: {name}{took}{msg}")


def _check_key(rec: RunRecord, kw) -> RunRecord:
    """The record under the key it was asked for (the solver may round the floats)."""
    for name in ("b_a0", "a_a0", "rate"):
        got, want = getattr(rec, name), kw[name]
        if not math.isclose(got, want, rel_tol=1e-9):
            raise RuntimeError(f"the runner returned {name}={got} for {name}={want}")
        setattr(rec, name, want)
    if rec.protocol.to_attrs() != kw["protocol"].to_attrs():
        raise RuntimeError(f"the runner returned protocol {rec.protocol} for {kw['protocol']}")
    rec.protocol = kw["protocol"]
    return rec


from .standin import synthetic_run  # noqa: E402,F401  (runner "adhesion_db.database.sweep:synthetic_run")
