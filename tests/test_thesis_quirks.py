"""The appendix code's errors as the thesis's variants of its laws (`smcarm.thesis.quirks`).

* without quirks a variant's compiled step is its law's step, to the bit (torque, F̂,
  s and the state derivative at random states), so the variant reads the law's gains
  where the law does;
* each quirk does what docs/thesis.md says the published code does, checked against
  numpy from the arm's public matrices and the fuzzy basis: C21 = h q1 (quirk 3), no
  square-root term on joint 2 (quirk 6), the adaptive law's inputs (quirks 1 and 2);
* a scenario's ``quirks`` builds the variant; bad input is one line naming the field;
* the core's controller and model kernels name no quirk.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import smcarm
from smcarm.control.base import work_size
from smcarm.control.fuzzy import FuzzyBasis
from smcarm.scenario.schema import ScenarioError, load
from smcarm.thesis.quirks import (CODE_VARIANTS, QUIRKS, CodeAFSMC, CodeAFSTSMC, CodeSMC,
                                  CodeSTSMC, with_quirks)

ARM = smcarm.thesis.arm("thesis-code")
N = 2
RNG = np.random.default_rng(15)


def step(ctrl, q, dq, ref, z):
    """(u, dz) of one step of ``ctrl`` at the given state, through the compiled dispatch
    the simulator calls (a variant's law by its address)."""
    from smcarm.control import dispatch

    u, dz, w = np.zeros(3 * N), np.zeros(z.size), np.zeros(work_size(N))
    assert dispatch.controller_step(ctrl.code, ctrl.pack(ARM), 0.0, q, dq, ref, z.copy(), dz,
                                    u, w)
    return u, dz


def states(ctrl, count=5):
    for _ in range(count):
        q, dq = RNG.uniform(-1, 1, N), RNG.uniform(-2, 2, N)
        ref = RNG.uniform(-1, 1, 3 * N)
        z = ctrl.initial_state(N) + RNG.uniform(-0.5, 0.5, ctrl.state_size(N))
        yield q, dq, ref, z


LAWS = [smcarm.SMC(phi=0.05), smcarm.STSMC(k_sqrt=(3.0, 4.0), k_int=(1.0, 2.0)),
        smcarm.AFSMC(basis=FuzzyBasis.code()), smcarm.AFSTSMC.preset("appendix")]


@pytest.mark.parametrize("law", LAWS, ids=lambda c: c.name)
def test_a_variant_without_quirks_is_its_law_to_the_bit(law):
    variant = with_quirks(law, ())
    assert type(variant) is CODE_VARIANTS[type(law)] and variant.name == law.name
    for q, dq, ref, z in states(law):
        u0, dz0 = step(law, q, dq, ref, z)
        u1, dz1 = step(variant, q, dq, ref, z)
        assert np.array_equal(u0, u1) and np.array_equal(dz0, dz1)


def test_a_variant_runs_as_its_law_in_the_simulator():
    sc = load("thesis-corrected", ["simulation.t_final=0.2"])
    law = sc.controllers["afstsmc"]
    kw = dict(reference=sc.reference, friction=sc.friction, settings=sc.settings,
              t_final=sc.t_final)
    a = smcarm.simulate(sc.plant, law, **kw)
    b = smcarm.simulate(sc.plant, with_quirks(law, ()), **kw)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)


def test_quirk_3_builds_c21_from_q1():
    """SMC with K = 0 is the equivalent control: M ddq_r + C' dq_r + G with the code's
    C'21 = h q1 in place of C21 = h dq1 (h = C21 / dq1 from the arm's own C)."""
    ctrl = CodeSMC(K=0.0, quirks=("coriolis-c21",))
    c = np.asarray(ctrl.c) * np.ones(N)
    for q, dq, ref, z in states(ctrl):
        e, de = q - ref[:N], dq - ref[N:2 * N]
        dqr, ddqr = ref[N:2 * N] - c * e, ref[2 * N:] - c * de
        C = ARM.coriolis_matrix(q, dq)
        C[1, 0] = C[1, 0] / dq[0] * q[0]
        want = ARM.mass_matrix(q) @ ddqr + C @ dqr + ARM.gravity_vector(q)
        u, _ = step(ctrl, q, dq, ref, z)
        np.testing.assert_allclose(u[:N], want, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(u[2 * N:], de + c * e, rtol=1e-14)


def test_quirk_6_loses_joint_2s_square_root_term():
    law = smcarm.STSMC(k_sqrt=(3.0, 4.0), k_int=(1.0, 2.0))
    ctrl = with_quirks(law, ("twisting-joint2",))
    for q, dq, ref, z in states(law):
        u0, dz0 = step(law, q, dq, ref, z)
        u1, dz1 = step(ctrl, q, dq, ref, z)
        s = u0[2 * N:]
        assert u1[0] == u0[0] and np.array_equal(dz0, dz1)
        np.testing.assert_allclose(u1[1], u0[1] + 4.0 * np.sqrt(abs(s[1])) * np.sign(s[1]),
                                   rtol=1e-12)


@pytest.mark.parametrize("quirks", [("adaptive-inputs",), ("adaptive-error-rate",),
                                    ("adaptive-inputs", "adaptive-error-rate")])
def test_quirks_1_and_2_feed_the_adaptive_law_the_codes_inputs(quirks):
    """dθ_j = −Γ⁻¹ s'_j xi(x'_j): quirk 1 takes x' = (q1, dq1) and e2 = dq1 − qd2,
    quirk 2 de = qd − dqd; F̂ stays θᵀ xi(dq)."""
    basis = FuzzyBasis.code()
    ctrl = CodeAFSMC(basis=basis, gamma=(1e-3, 2e-3), quirks=quirks)
    c, gamma = 10.0, np.array([1e-3, 2e-3])
    for q, dq, ref, z in states(ctrl):
        qd, dqd = ref[:N], ref[N:2 * N]
        x, p2 = dq.copy(), q[1]
        if "adaptive-inputs" in quirks:
            x, p2 = np.array([q[0], dq[0]]), dq[0]
        de = qd - dqd if "adaptive-error-rate" in quirks else dq - dqd
        s = de + c * (np.array([q[0], p2]) - qd)
        want = np.concatenate([-s[j] / gamma[j] * basis.basis([x[j]])[0] for j in range(N)])
        theta = z.reshape(N, -1)
        f = [theta[j] @ basis.basis([dq[j]])[0] for j in range(N)]
        u, dz = step(ctrl, q, dq, ref, z)
        np.testing.assert_allclose(dz, want, rtol=1e-12, atol=1e-300)
        np.testing.assert_allclose(u[N:2 * N], f, rtol=1e-12)


def test_every_quirk_changes_the_proposed_law():
    law = smcarm.AFSTSMC.preset("appendix")
    q, dq, ref, z = next(states(law))
    base = step(law, q, dq, ref, z)
    for name in QUIRKS:
        u, dz = step(with_quirks(law, (name,)), q, dq, ref, z)
        assert not (np.array_equal(u, base[0]) and np.array_equal(dz, base[1])), name


def test_a_scenario_that_sets_quirks_builds_the_variants():
    sc = load("thesis-code")
    assert {k: type(c) for k, c in sc.controllers.items()} == {
        "smc": CodeSMC, "stsmc": CodeSTSMC, "afsmc": CodeAFSMC, "afstsmc": CodeAFSTSMC}
    assert sc.controllers["afstsmc"].quirks == ("adaptive-inputs", "adaptive-error-rate",
                                                "coriolis-c21", "twisting-joint2")
    again = load("thesis-code", ["controllers.afstsmc.quirks=[]"]).controllers["afstsmc"]
    assert type(again) is CodeAFSTSMC and again.quirks == ()
    assert type(load("thesis-corrected").controllers["afstsmc"]) is smcarm.AFSTSMC


@pytest.mark.parametrize("overrides, field", [
    (['controllers.smc.quirks=["coriolis-c12"]'], "controllers.smc.quirks"),
    (['controllers.smc.quirks="coriolis-c21"'], "controllers.smc.quirks"),
    # a law with no thesis variant has no quirks field
    (["controllers.pid.type=pid", 'controllers.pid.quirks=["coriolis-c21"]'],
     "controllers.pid.quirks"),
])
def test_bad_quirks_are_one_line(overrides, field):
    with pytest.raises(ScenarioError) as info:
        load("thesis-code", overrides)
    assert field in str(info.value) and "\n" not in str(info.value)


def test_with_quirks_refuses_a_law_without_variant():
    with pytest.raises(ValueError, match="the pid controller has no thesis variant"):
        with_quirks(smcarm.PID(), ("coriolis-c21",))


def test_the_core_kernels_name_no_quirk():
    src = Path(smcarm.__file__).parent
    for folder in ("control", "model", "simulation"):
        for path in (src / folder).glob("*.py"):
            text = path.read_text(encoding="utf-8").lower()
            assert "quirk" not in text, path
