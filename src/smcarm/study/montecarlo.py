"""Monte Carlo sweeps of a scenario on a Dask cluster, resumable.

`sweep` validates the specification (`smcarm.study.spec`), draws the samples, checks
the output folder (`smcarm.study.sweep_folder`), then runs the samples not yet done in chunks
-- each chunk one compiled `simulate_batch` call on a worker, for one controller
(`smcarm.study.runner`) -- writing each finished chunk as it arrives. A worker that dies
loses only its chunk, which Dask reruns elsewhere; an interrupted sweep leaves every
finished chunk in place for ``resume=True``. The report is written by the caller's
``report`` (`smcarm.sweep` passes `smcarm.report.study_report.sweep_report`): this layer does
not import the report layer.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from smcarm._io import DiskFull, disk_full
from smcarm.scenario.schema import Scenario, load, to_toml
from smcarm.output_folder import OutputFolder
from smcarm.study import runner, spec as specs
from smcarm.study.sweep_folder import FORMAT, Store, scenario_hash


def sweep(scenario, *, vary: Sequence[str] = (), samples: int | None = None,
          seed: int | None = None, controllers: Sequence[str] | None = None,
          overrides: Sequence[str] = (), workers: int | None = None, scheduler=None,
          tls_config=None, plain_tcp: bool = False, out=None, resume: bool = False,
          chunk_size: int | None = None,
          retries: int = 2, progress: bool | None = None, report=None):
    """Run a Monte Carlo sweep; return its table (one row per sample and controller).

    Parameters
    ----------
    scenario : str or Scenario
        A preset name or TOML path (``overrides``, ``KEY=VALUE`` as ``--set``, apply),
        or a loaded `Scenario` (its ``raw`` data is what samples are written into).
    vary, samples, seed, controllers
        The specification, over the scenario's ``[sweep]`` table (see
        `smcarm.study.spec`); ``vary`` holds ``"PATH=LAW"`` strings.
    workers : int, optional
        Processes of the local cluster (default: the machine's cores).
    scheduler : str or distributed.Client, optional
        An existing cluster instead: ``tcp://127.0.0.1:PORT`` (with ``plain_tcp=True``:
        plain TCP authenticates nobody), ``tls://HOST:PORT`` (with ``tls_config``) or a
        connected client (left open).
    out : path, optional
        The sweep's folder (default: a temporary one, removed afterwards).
    resume : bool
        Continue the sweep in ``out`` (same specification and scenario only).
    chunk_size : int, optional
        Samples per task (default: about four tasks per worker and controller, at most
        64); the table does not depend on it.
    retries : int
        Times Dask reruns a chunk whose task raised.
    progress : bool, optional
        A progress bar on stderr; default: when stderr is a terminal, else one final line.
    report : callable, optional
        Writes the sweep's report in ``out`` once the table is complete, the folder still
        locked: ``report(scenario, spec, table, stats, worst, worst_files, root)``, called
        after ``summary.csv`` and ``worst/*.toml`` are written
        (`smcarm.study.statistics.write_findings`). None, or a temporary folder: none of
        them is written.

    Returns
    -------
    pandas.DataFrame
        The ``samples.parquet`` table: ``sample``, ``controller``, each varied path,
        ``status``, ``message`` and the metric columns (`smcarm.study.runner`).
    """
    sc = scenario if isinstance(scenario, Scenario) else load(scenario, list(overrides))
    sp = specs.resolve(sc, vary=vary, samples=samples, seed=seed, controllers=controllers)
    if scheduler is not None and isinstance(scheduler, str):
        from smcarm.study.cluster import check_address
        check_address(scheduler, tls_config, plain_tcp)
    specs.check_workers(workers)
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(chunk_size, int)
                                   or chunk_size < 1):
        raise specs.SpecError(f"--chunk-size must be a whole number >= 1, got {chunk_size!r}")
    temporary = out is None
    root = Path(tempfile.mkdtemp(prefix="smcarm-sweep-")) if temporary else Path(out)
    try:
        # checked and locked before anything runs, held until the report is written
        with OutputFolder(root, folder_identity("sweep", sc)):
            return _sweep(sc, sp, root, workers=workers, scheduler=scheduler,
                          tls_config=tls_config, resume=resume, chunk_size=chunk_size,
                          retries=retries, progress=progress,
                          report=None if temporary else report)
    except Exception as exc:
        if not disk_full(exc):
            raise
        runs = len(Store(root, {}).done()) if (root / "chunks").is_dir() else 0
        raise DiskFull(root, f"its {runs} finished run{'s are' if runs != 1 else ' is'} kept in "
                       f"{root / 'chunks'}" if runs else f"no chunk had finished in {root}") from None
    finally:
        if temporary:
            import shutil
            shutil.rmtree(root, ignore_errors=True)


def manifest(sc: Scenario, sp: specs.SweepSpec) -> dict:
    return {"format": FORMAT, "scenario": sc.name,
            "scenario_sha256": scenario_hash(sc.resolved(), sc.files), "spec": sp.canonical()}


def folder_identity(command: str, sc: Scenario) -> dict:
    """What `smcarm.output_folder.OutputFolder` records of a study's folder: the command (a
    folder of another command is refused); the study's own manifest (``sweep.json``,
    ``tune.json``) decides whether it is the same study."""
    from smcarm import __version__
    return {"command": command, "scenario": sc.name, "version": __version__, "key": None}


def _sweep(sc, sp, root, *, workers, scheduler, tls_config, resume, chunk_size, retries,
           progress, report):
    store = Store.open(root, manifest(sc, sp), to_toml(sc), resume=resume)
    design = sp.design()
    done = store.done()
    todo = {label: [s for s in range(len(design)) if (s, label) not in done]
            for label in sp.controllers}
    total = len(design) * len(sp.controllers)
    remaining = sum(map(len, todo.values()))
    if remaining:
        run(sc, sp, design, todo, store, total=total, workers=workers, scheduler=scheduler,
            tls_config=tls_config, chunk_size=chunk_size, retries=retries, progress=progress)
    table = store.gather(sp.paths)
    if report is not None:
        from smcarm.study.statistics import write_findings
        report(sc, sp, table, *write_findings(sc, sp, table, root), root)
    return table


def chunks(sc, sp, design, todo, size: int) -> list[tuple[int, runner.Chunk]]:
    """Tasks, each ``size`` consecutive samples of one controller, interleaved across the
    controllers so that every one advances from the start."""
    targets = tuple(p.target for p in sp.parameters)
    raw = runner.apply(sc.raw, sp.fixed, sc.resolved(per_joint_lists=True))
    resolved = sc.resolved(per_joint_lists=True)
    per_label = []
    from smcarm.plugins import needed
    plugins = needed(sc)
    for index, label in enumerate(sp.controllers):
        samples = todo[label]
        per_label.append([(index, runner.Chunk(raw=raw, resolved=resolved, source=sc.source,
                                               label=label, targets=targets,
                                               samples=tuple((s, design[s]) for s in
                                                             samples[i:i + size]),
                                               plugins=plugins))
                          for i in range(0, len(samples), size)])
    out = []
    for k in range(max(map(len, per_label), default=0)):
        out += [tasks[k] for tasks in per_label if k < len(tasks)]
    return out


def default_chunk_size(remaining_per_label: int, workers: int) -> int:
    """About four tasks per worker for each controller, between 1 and 64 samples."""
    return max(1, min(64, math.ceil(remaining_per_label / (4 * max(1, workers)))))


def run(sc, sp, design, todo, store, *, total, workers, scheduler, tls_config, chunk_size,
        retries, progress):
    from distributed import as_completed

    from smcarm.study.cluster import connect

    bar = Progress(total, total - sum(map(len, todo.values())), progress)
    started = time.perf_counter()
    with connect(workers, scheduler, tls_config) as client:
        n_workers = max(1, sum(client.nthreads().values()))  # tasks that run at once
        size = chunk_size or default_chunk_size(max(map(len, todo.values())), n_workers)
        tasks = chunks(sc, sp, design, todo, size)
        store.log(event="start", runs=sum(map(len, todo.values())), chunks=len(tasks),
                  chunk_size=size, workers=n_workers, scheduler=str(client.scheduler.address))
        futures = [client.submit(runner.run_chunk, chunk, retries=retries, pure=False,
                                 key=f"smcarm-sweep-{chunk.label}-{chunk.first}-{os.getpid()}-"
                                     f"{time.monotonic_ns()}")
                   for _, chunk in tasks]
        index = {f.key: (i, c) for f, (i, c) in zip(futures, tasks)}
        failed = 0
        try:
            for future, (rows, log) in as_completed(futures, with_results=True):
                i, chunk = index[future.key]
                store.write_chunk(i, chunk.first, rows)
                store.log(event="chunk", **log)
                failed += sum(1 for r in rows if r["status"] != "ok")
                bar.update(len(rows), failed)
        except BaseException:
            client.cancel(futures)
            store.log(event="interrupted", elapsed_s=time.perf_counter() - started)
            bar.close(interrupted=True)
            raise
    store.log(event="end", elapsed_s=time.perf_counter() - started)
    bar.close()


class Progress:
    """A tqdm bar on stderr (runs done, rate, ETA) when it is a terminal or asked for;
    otherwise one line at the end."""

    def __init__(self, total: int, initial: int, enabled: bool | None):
        self.total, self.done, self.failed = total, initial, 0
        self.start = time.perf_counter()
        self.initial = initial
        tty = sys.stderr.isatty()
        self.quiet = enabled is False
        self.bar = None
        if enabled or (enabled is None and tty):
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=initial, unit="run", file=sys.stderr,
                            desc="sweep", dynamic_ncols=True, smoothing=0.1)

    def update(self, n: int, failed: int):
        self.done += n
        self.failed = failed
        if self.bar is not None:
            self.bar.set_postfix(failed=failed, refresh=False)
            self.bar.update(n)

    def close(self, interrupted: bool = False):
        if self.bar is not None:
            self.bar.close()
        elif not self.quiet and not interrupted:  # an interrupt is the caller's one line
            elapsed = time.perf_counter() - self.start
            ran = self.done - self.initial
            what = "done:"
            print(f"sweep {what} {self.done}/{self.total} runs ({ran} in {elapsed:.1f} s, "
                  f"{ran / max(elapsed, 1e-9):.1f} runs/s; {self.failed} not ok)",
                  file=sys.stderr, flush=True)
