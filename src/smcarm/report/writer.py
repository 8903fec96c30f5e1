"""Write figures in parallel worker processes, matplotlib's Agg backend.

A `FigureWriter` is started as early as possible (`start`): with the 'forkserver'
context (where it exists; 'spawn' elsewhere) a server process imports matplotlib and
this package while the simulations run, and the workers fork from it ready to draw.
Each `FigureJob` names a plot function of `smcarm.report.figures` and the results
it draws, given as the paths of their saved ``.npz`` files (each worker loads a run
once) or as `Result` objects (sent to the worker); a worker draws the figure and
saves it atomically (`figures.save_figure`).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

#: Modules the forkserver imports once, so that every worker starts ready to draw
#: (`smcarm.report._warm` draws a small figure: fonts, PNG encoder); the thesis's
#: figures use mathtext, whose parser `smcarm.report._warm_mathtext` builds.
PRELOAD = ["smcarm.simulation.result", "smcarm.report._warm"]
MATHTEXT = "smcarm.report._warm_mathtext"
_preload = list(PRELOAD)


@dataclass(frozen=True)
class FigureJob:
    """One figure: ``draw`` (a function of `smcarm.report.figures`, or of another
    module named as ``"package.module:function"``) called as
    ``draw(*args, results, **kwargs)`` -- ``results`` one run, a list, or a label →
    run mapping, each a path to a saved run or a `Result`; left out when None --
    and saved as ``<stem>.<format>`` for each format."""

    stem: Path
    draw: str
    results: object = None
    kwargs: dict = field(default_factory=dict)
    formats: tuple[str, ...] = ("png",)
    #: a rough relative cost, so that the slow figures start first
    cost: float = 1.0
    args: tuple = ()

    def paths(self) -> list[Path]:
        return [self.stem.with_name(f"{self.stem.name}.{f}") for f in self.formats]


def _context():
    methods = mp.get_all_start_methods()
    if "forkserver" in methods:
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(_preload)
        return ctx
    return mp.get_context("spawn")


def warm_up(mathtext: bool = False) -> None:
    """Start the forkserver now, without waiting for it: it imports `PRELOAD` (and
    `MATHTEXT` if asked) while the caller goes on, and nothing waits for it if no
    figure is ever drawn. A no-op where there is no forkserver."""
    if mathtext and MATHTEXT not in _preload:
        _preload.append(MATHTEXT)
    if "forkserver" in mp.get_all_start_methods():
        _context()
        from multiprocessing import forkserver
        try:
            forkserver.ensure_running()
        except OSError:  # no figure writer is not a reason to fail the command
            pass


def stop_server() -> None:
    """End the forkserver `warm_up` started, without waiting for it (best effort): a
    command that ends early (bad input) leaves no process importing matplotlib."""
    import signal
    import sys
    forkserver = sys.modules.get("multiprocessing.forkserver")
    server = getattr(forkserver, "_forkserver", None)
    pid = getattr(server, "_forkserver_pid", None)
    if pid:
        try:
            os.kill(pid, signal.SIGTERM)
        except OSError:
            pass


def default_workers() -> int:
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count() or 1
    return max(1, min(cores, 8))


class FigureWriter:
    """Parallel figure writer; use `start` early, `write` when the results exist,
    `close` (or a ``with`` block) at the end."""

    def __init__(self, workers: int | None = None):
        self.workers = workers or default_workers()
        self._pool = None
        self._starting = None
        self._error = None
        self._lock = threading.Lock()
        self._submitted: dict[Path, object] = {}

    @classmethod
    def start(cls, workers: int | None = None) -> "FigureWriter":
        """A writer whose worker processes start now, in the background: the caller
        goes on (simulating) while they import matplotlib and this package."""
        w = cls(workers)
        w._starting = threading.Thread(target=w._start, name="smcarm-figure-writer", daemon=True)
        w._starting.start()
        return w

    def _start(self):
        try:
            pool = ProcessPoolExecutor(self.workers, mp_context=_context(),
                                       initializer=_init_worker)
            ready = [pool.submit(_ready) for _ in range(self.workers)]
            self._pool = pool
            for f in ready:
                f.result()
        except BaseException as exc:  # noqa: BLE001 -- raised by write()
            self._error = exc

    def _ensure_pool(self):
        if self._starting is not None:
            self._starting.join()
            self._starting = None
        if self._error is not None:
            error, self._error = self._error, None
            raise error
        if self._pool is None:
            self._start()
            return self._ensure_pool()
        return self._pool

    def submit(self, jobs: Sequence[FigureJob]) -> None:
        """Start drawing ``jobs`` now, without waiting (e.g. a preset's figures while
        the other presets still simulate); `write` collects them."""
        if not jobs:
            return
        pool = self._ensure_pool()
        with self._lock:
            for job in sorted(jobs, key=lambda j: -j.cost):
                if job.stem not in self._submitted:
                    self._submitted[job.stem] = pool.submit(
                        _draw, replace(job, results=_portable(job.results)))

    def write(self, jobs: Sequence[FigureJob],
              progress: Callable[[int, int, Path], None] | None = None) -> dict[Path, list[Path]]:
        """Draw and save ``jobs`` (those submitted already are not drawn again); returns
        stem → written paths, in the jobs' order. ``progress(done, total, stem)`` is
        called as each figure is written. The first failure is raised after the others
        finish."""
        if not jobs:
            return {}
        self.submit(jobs)
        with self._lock:
            futures = {self._submitted[job.stem]: job.stem for job in jobs}
        written: dict[Path, list[Path]] = {}
        error = None
        try:
            for k, future in enumerate(as_completed(futures), 1):
                stem = futures[future]
                try:
                    written[stem] = future.result()
                except Exception as exc:  # noqa: BLE001 -- re-raised below
                    error = error or exc
                if progress:
                    progress(k, len(futures), stem)
        except BaseException:
            for f in futures:
                f.cancel()
            raise
        if error is not None:
            raise error
        return {job.stem: written[job.stem] for job in jobs}

    def close(self):
        if self._starting is not None:
            self._starting.join()
            self._starting = None
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _portable(results):
    """Results as the worker will receive them: paths as they are, `Result` objects
    without the arrays no figure draws (index integrals, controller state)."""
    if isinstance(results, Mapping):
        return {k: _portable(v) for k, v in results.items()}
    if isinstance(results, (list, tuple)):
        return [_portable(v) for v in results]
    if hasattr(results, "controller") and hasattr(results, "integrals"):
        return replace(results, integrals=results.integrals[-1:],
                       controller_state=np.empty((results.t.size, 0)), state_labels=())
    return results


# -- in the worker ---------------------------------------------------------------------

_LOADED: dict[str, object] = {}


def _init_worker():
    os.environ.setdefault("MPLBACKEND", "Agg")
    import gc
    import signal
    gc.freeze()  # the imported modules' objects never need collecting
    # Ctrl-C reaches the whole process group: the command stops the pool, not each worker
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _ready() -> float:
    import smcarm.report._warm  # noqa: F401 -- already imported under the forkserver
    return time.perf_counter()


def _resolve(x):
    if isinstance(x, Mapping):
        return {k: _resolve(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_resolve(v) for v in x]
    if isinstance(x, (str, Path)):
        key = str(x)
        if key not in _LOADED:
            from smcarm.simulation.result import Result
            _LOADED[key] = Result.load(key)
        return _LOADED[key]
    return x


def _draw(job: FigureJob) -> list[Path]:
    import importlib

    from smcarm.report import figures

    module, _, name = job.draw.rpartition(":")
    draw = getattr(importlib.import_module(module) if module else figures, name)
    given = () if job.results is None else (_resolve(job.results),)
    fig = draw(*job.args, *given, **job.kwargs)
    return figures.save_figure(fig, job.stem, job.formats)
