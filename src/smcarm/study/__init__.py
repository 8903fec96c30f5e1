"""Robustness studies: Monte Carlo sweeps (`smcarm.study.montecarlo`) and gain tuning
(`smcarm.study.tuning`), distributed with Dask.

This layer runs the studies and stores their tables; it does not write their reports.
The API's `smcarm.sweep` and `smcarm.tune` (`smcarm.studies`) run a study and have its
report written (`smcarm.report.study_report`). Importing smcarm imports neither Dask nor Optuna.
"""
