"""Shared test configuration: fixtures that several test files use.

The ``slow`` marker (tests that take more than about 3 s each on 2 cores) is
registered in pyproject.toml; ``python -m pytest -m "not slow"`` is the quick local
run, CI runs everything.
"""

from __future__ import annotations

import pytest

import smcarm


@pytest.fixture(scope="session")
def thesis_arm() -> smcarm.Arm:
    """Table 5.2's arm on the physical model, `smcarm.thesis.arm()` (frozen: safe to share)."""
    return smcarm.thesis.arm()


@pytest.fixture(scope="session")
def thesis_friction() -> smcarm.Friction:
    """The appendix code's friction, 15 dq + 6 sgn(dq) per joint, `smcarm.thesis.friction()`."""
    return smcarm.thesis.friction()


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if anything is simulated: by a command (`smcarm.experiment`'s one
    path), a sweep's or a tune's runner, or a tune's check of its objectives."""
    from smcarm import experiment
    from smcarm.study import runner, tuning

    def refuse(*args, **kwargs):
        raise AssertionError("something was simulated")
    for owner, name in ((experiment, "run_job"), (experiment, "simulate_inputs"),
                        (runner, "simulate_scenarios"), (tuning, "check_objectives")):
        monkeypatch.setattr(owner, name, refuse)
