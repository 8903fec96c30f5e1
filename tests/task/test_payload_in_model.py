"""A payload the controller is told of (``[task] payload_in_model = true``): its model
carries each payload from its pick to its place, as the plant does.

The mechanism is checked exactly: a told controller's torque is, to the bit, that of
the same controller whose model carries the payload for good while it is carried, and
that of the untold one before the pick and after the place. Then the closed loop: the
model-based baseline (CTC with an exact model) recovers from the pick better when told,
and a DiscreteController built from the scenario runs it as the simulation does."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import smcarm
from smcarm.task.payload import Payload, PayloadEvent, PayloadSchedule

PRESET = "ur5-pick-place"


def _box():
    return Payload(mass=2.0, com=(0.0, 0.0, 0.05), inertia=(0.0033, 0.0033, 0.0033))


@pytest.mark.parametrize("law", [smcarm.CTC(Kp=400.0, Kd=40.0),
                                 smcarm.AFSTSMC(c=10.0, k_sqrt=5.0, k_int=12.0, gamma=1e-2)],
                         ids=["ctc", "afstsmc"])
def test_a_told_model_is_the_payload_arm_while_it_is_carried(law):
    arm = smcarm.Arm(robot="ur5")
    box = _box()
    schedule = PayloadSchedule(events=(PayloadEvent(time=0.1, action="pick", payload=box),
                                       PayloadEvent(time=0.25, action="place")))
    rate = 1000.0
    told = smcarm.DiscreteController(law, arm, rate=rate, payloads=schedule)
    untold = smcarm.DiscreteController(law, arm, rate=rate)
    carried = smcarm.DiscreteController(dataclasses.replace(law, model=box.on(arm)), arm,
                                        rate=rate)
    rng = np.random.default_rng(3)
    t = np.arange(0, 400) / rate
    q = rng.uniform(-1.0, 1.0, (t.size, 6))
    dq = rng.uniform(-1.0, 1.0, (t.size, 6))
    a, b, c = (d.step_many(t, q, dq) for d in (told, untold, carried))
    holding = (t >= 0.1) & (t < 0.25)
    assert holding.any() and (~holding).any()
    np.testing.assert_array_equal(a[~holding], b[~holding])
    # a controller's state (the adaptive law's) integrates its own past: only CTC,
    # stateless, equals the always-carrying controller sample for sample
    if isinstance(law, smcarm.CTC):
        np.testing.assert_array_equal(a[holding], c[holding])
    assert not np.array_equal(a[holding], b[holding])  # the payload changes the torque


def test_told_ctc_recovers_from_the_pick_and_deploys_as_it_runs():
    base = ["task.cycles=1", "friction.coulomb=0", "friction.viscous=0"]
    peaks = {}
    for told in (False, True):
        sc = smcarm.load_scenario(PRESET, [*base, f"task.payload_in_model={str(told).lower()}"])
        sc = dataclasses.replace(sc, motors=None)
        r = smcarm.experiment.run_one(sc, "ctc").result
        assert r.ok, r.message
        pick, place = (e.time for e in sc.plan.schedule.events[:2])
        e = np.abs(r.q - r.qd).max(axis=1)
        before = e[(r.t > pick - 0.5) & (r.t < pick)].max()
        peaks[told] = e[(r.t >= pick) & (r.t < place)].max() / before
    # measured 1.53 untold, 1.10 told: the model-based baseline told of the payload
    # barely notices the pick
    assert peaks[True] < 1.2 < 1.4 < peaks[False], peaks

    dc = smcarm.experiment.discrete_controller(sc, "ctc")
    tau = dc.step_many(r.t[:-1], r.q[:-1], r.dq[:-1])
    np.testing.assert_array_equal(tau, r.tau[:-1])


def test_payload_in_model_is_checked():
    with pytest.raises(ValueError, match=r"task\.payload_in_model: must be true or false"):
        smcarm.load_scenario(PRESET, ["task.payload_in_model=1"])
    with pytest.raises(ValueError, match="payloads_in_model goes with payloads"):
        smcarm.simulate(smcarm.thesis.arm(), smcarm.SMC(), t_final=0.01, payloads_in_model=True)
