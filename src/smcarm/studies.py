"""The robustness studies as the API and the commands run them: `sweep` and `tune`
run the study (`smcarm.study.montecarlo`, `smcarm.study.tuning`) and have its report
written (`smcarm.report.study_report`) in its folder, which stays locked until the report is
written.

The study layer does not import the report layer: these entry points hand it the
report's writer. Dask, Optuna and matplotlib are imported when a study runs.
"""

from __future__ import annotations


def sweep(scenario, *, report: bool = True, **options):
    """Run a Monte Carlo sweep; return its table (a pandas DataFrame, one row per sample
    and controller).

    The parameters and the table are those of `smcarm.study.montecarlo.sweep`. With
    ``report`` (and an ``out`` folder) ``summary.csv``, ``worst/*.toml``, ``report.md``,
    ``report.html`` and ``figures/`` are written in ``out`` beside ``samples.parquet``."""
    from smcarm.study.montecarlo import sweep as run

    return run(scenario, report=_sweep_report if report else None, **options)


def tune(scenario, *, controller: str, report: bool = True, **options):
    """Tune ``controller``'s gains on ``scenario``; return the trials (a pandas DataFrame).

    The parameters and the table are those of `smcarm.study.tuning.tune`. With
    ``report`` (and an ``out`` folder) ``report.md``, ``report.html`` and ``figures/``
    are written in ``out`` beside ``trials.csv`` and ``best.toml``."""
    from smcarm.study.tuning import tune as run

    return run(scenario, controller=controller, report=_tune_report if report else None,
               **options)


def _sweep_report(*args):
    from smcarm.report.study_report import sweep_report  # matplotlib: once the table is complete
    return sweep_report(*args)


def _tune_report(result, root):
    from smcarm.report.study_report import tune_report
    return tune_report(result, root)
