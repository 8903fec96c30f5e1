"""Payloads picked and placed: the plant changes by exactly the payload's spatial
inertia (against Pinocchio with the payload appended to the last joint), and the
simulator switches plants at the first integration step at or after an event."""

from __future__ import annotations

import numpy as np
import pytest

import smcarm
from smcarm.task.payload import Payload, PayloadEvent, PayloadSchedule

pin = pytest.importorskip("pinocchio")

UR5 = smcarm.Arm(robot="ur5")
BOX = Payload(mass=2.0, com=(0.03, -0.02, 0.05), inertia=(0.004, 0.003, 0.002, 0.0004, -0.0002, 0.0001))


def _pinocchio(payload=None):
    from smcarm.model.robots import DATA
    model = pin.buildModelFromUrdf(str(DATA / "ur5.urdf"))
    if payload is not None:
        frame = model.frames[model.getFrameId(UR5.chain.tip)]
        inertia = pin.Inertia(payload.mass, np.array(payload.com), payload.inertia)
        model.inertias[frame.parentJoint] = (model.inertias[frame.parentJoint]
                                             + frame.placement.act(inertia))
    return model, model.createData()


def test_a_carried_payload_changes_m_and_g_by_its_spatial_inertia():
    before, after = _pinocchio(), _pinocchio(BOX)
    carried = BOX.on(UR5)
    rng = np.random.default_rng(5)
    for _ in range(16):
        q = rng.uniform(-np.pi, np.pi, 6)
        dM = carried.mass_matrix(q) - UR5.mass_matrix(q)
        dM_pin = pin.crba(*after, q) - pin.crba(*before, q)
        dM_pin = np.triu(dM_pin) + np.triu(dM_pin, 1).T
        np.testing.assert_allclose(dM, dM_pin, rtol=0, atol=1e-12)
        dG = carried.gravity_vector(q) - UR5.gravity_vector(q)
        dG_pin = (pin.computeGeneralizedGravity(*after, q)
                  - pin.computeGeneralizedGravity(*before, q))
        np.testing.assert_allclose(dG, dG_pin, rtol=0, atol=1e-11)
        assert np.abs(dG).max() > 1.0  # 2 kg at the tool: the check has something to see


def _run(payloads, t_final=1.0):
    q0 = [0.0, -1.571, 1.571, -1.571, -1.571, 0.0]
    ctl = smcarm.CTC(Kp=400.0, Kd=40.0, model=UR5)  # a fixed model: it is not told
    return smcarm.simulate(UR5, ctl, reference=smcarm.Sinusoid(offset=tuple(q0), amplitude=0.2),
                           x0=[*q0, *[0.0] * 6], t_final=t_final,
                           settings=smcarm.Sampled(rate=1000.0), payloads=payloads)


def test_the_plant_switches_at_the_event_and_a_pick_at_zero_is_the_carried_arm():
    ctl = smcarm.CTC(Kp=400.0, Kd=40.0, model=UR5)
    q0 = [0.0, -1.571, 1.571, -1.571, -1.571, 0.0]
    carried = smcarm.simulate(BOX.on(UR5), ctl,
                              reference=smcarm.Sinusoid(offset=tuple(q0), amplitude=0.2),
                              x0=[*q0, *[0.0] * 6], t_final=1.0,
                              settings=smcarm.Sampled(rate=1000.0))
    at_zero = _run(PayloadSchedule((PayloadEvent(time=0.0, action="pick", payload=BOX),)))
    assert np.array_equal(at_zero.q, carried.q)
    free = _run(None)
    picked = _run(PayloadSchedule((PayloadEvent(time=0.5, action="pick", payload=BOX),
                                   PayloadEvent(time=0.8, action="place"))))
    k = int(np.searchsorted(free.t, 0.5))
    assert np.array_equal(picked.q[:k + 1], free.q[:k + 1])  # up to the event itself
    assert not np.array_equal(picked.q[k + 1], free.q[k + 1])  # the next step carries it


def test_schedules_refuse_what_cannot_happen():
    with pytest.raises(ValueError, match="places with nothing carried"):
        PayloadSchedule((PayloadEvent(time=0.1, action="place"),))
    with pytest.raises(ValueError, match="still carries"):
        PayloadSchedule((PayloadEvent(time=0.1, action="pick", payload=BOX),
                         PayloadEvent(time=0.2, action="pick", payload=BOX)))
    late = PayloadSchedule((PayloadEvent(time=2.0, action="pick", payload=BOX),))
    with pytest.raises(ValueError, match="outside the run"):
        _run(late)
    off_grid = PayloadSchedule((PayloadEvent(time=0.1234, action="pick", payload=BOX),))
    with pytest.raises(ValueError, match="not on the control grid"):
        _run(off_grid)
    with pytest.raises(ValueError, match="inertia must be positive semi-definite"):
        Payload(mass=1.0, inertia=(1.0, -2.0, 1.0))
