"""Our dynamics against MuJoCo, an independent rigid-body engine (docs/thesis.md#plant-models).

First the physical model must agree with MuJoCo to rounding. Then the two thesis
models must differ from MuJoCo exactly where the errata say they do
(docs/thesis.md#printed-model, #quirk-4-code-gravity) -- every expected difference
below is written from the parameters, never from our code's output.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

import smcarm  # noqa: E402
from smcarm import Arm  # noqa: E402
from smcarm.backends.mujoco import MujocoArm, arm_mjcf  # noqa: E402

RTOL = 1e-10
N_STATES = 64

POINT_MASS = Arm(masses=(1.0, 1.5), lengths=(1.0, 0.8), inertias=(0.0, 0.0), gravity=9.8)
TABLE_5_2 = smcarm.thesis.arm()
# Unequal, non-unit parameters, so a swapped index or a missing factor shows.
ODD = Arm(masses=(0.7, 2.3), lengths=(1.3, 0.45), inertias=(0.05, 0.4), gravity=3.7)
ARMS = {"I=0": POINT_MASS, "Table 5.2": TABLE_5_2, "odd": ODD}


def states(seed: int = 20220, n: int = N_STATES):
    """Seeded random (q, dq, tau): angles over the full circle, brisk rates."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (rng.uniform(-math.pi, math.pi, 2), rng.uniform(-6.0, 6.0, 2),
               rng.uniform(-80.0, 80.0, 2))


def rel(a, b) -> float:
    """Norm-wise relative difference of ``a`` from the reference ``b``."""
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


def assert_close(a, b, what: str):
    err = rel(a, b)
    assert err <= RTOL, f"{what}: relative error {err:.3e} > {RTOL:g}"


# -- the MuJoCo model itself, against the written-out formulas ------------------------


def spec_physical(arm: Arm, q, dq):
    """The physical M, C dq and G (docs/thesis.md#physical-model), written out from the parameters."""
    (m1, m2), (l1, l2), (i1, i2), g = arm.masses, arm.lengths, arm.inertias, arm.gravity
    c2, h = math.cos(q[1]), m2 * l1 * l2 * math.sin(q[1])
    m = np.array([[m1 * l1**2 + i1 + m2 * (l1**2 + l2**2 + 2 * l1 * l2 * c2) + i2,
                   m2 * (l2**2 + l1 * l2 * c2) + i2],
                  [m2 * (l2**2 + l1 * l2 * c2) + i2, m2 * l2**2 + i2]])
    cdq = np.array([-h * dq[1] * dq[0] - h * (dq[0] + dq[1]) * dq[1], h * dq[0] ** 2])
    c12 = math.cos(q[0] + q[1])
    grav = np.array([(m1 + m2) * g * l1 * math.cos(q[0]) + m2 * g * l2 * c12, m2 * g * l2 * c12])
    return m, cdq, grav


@pytest.mark.parametrize("name", ARMS)
def test_mujoco_model_is_the_spec_physical_arm(name):
    """Guards the MJCF construction (frames, gravity, point masses, inertias)."""
    arm, plant = ARMS[name], MujocoArm(ARMS[name])
    for q, dq, _ in states():
        m, cdq, grav = spec_physical(arm, q, dq)
        assert_close(plant.mass_matrix(q), m, f"{name} M")
        assert_close(plant.bias_forces(q, dq), cdq + grav, f"{name} C dq + G")
        assert_close(plant.gravity_vector(q), grav, f"{name} G")


def test_point_mass_inertia_is_exactly_zero_in_the_compiled_model():
    plant = MujocoArm(POINT_MASS)
    assert np.all(plant.model.body_inertia[1:] == 0.0)
    # At q2 = pi/2 the point-mass M22 is m2 l2^2 exactly; any leftover inertia shows.
    assert plant.mass_matrix([0.0, math.pi / 2])[1, 1] == pytest.approx(1.5 * 0.8**2, rel=1e-14)


def test_mjcf_text_carries_the_parameters():
    text = arm_mjcf(ODD)
    assert 'gravity="0 -3.7 0"' in text
    assert 'mass="0.7"' in text and 'mass="2.3"' in text
    assert 'diaginertia="0.4 0.4 0.4"' in text
    assert '<body name="link2" pos="1.3 0 0">' in text
    model = mujoco.MjModel.from_xml_string(text)
    assert (model.nq, model.nv, model.nu, model.ngeom, model.neq) == (2, 2, 0, 0, 0)
    for field in ("dof_damping", "dof_armature", "dof_frictionloss", "jnt_stiffness"):
        assert np.all(getattr(model, field) == 0.0), field
    assert not np.any(model.jnt_limited)


def test_non_physical_arm_builds_the_physical_plant():
    printed = dataclasses.replace(TABLE_5_2, model="thesis-printed")
    assert arm_mjcf(printed) == arm_mjcf(TABLE_5_2)
    a, b = MujocoArm(printed), MujocoArm(TABLE_5_2)
    for q, dq, tau in states(n=5):
        np.testing.assert_array_equal(a.forward_dynamics(q, dq, tau), b.forward_dynamics(q, dq, tau))


def test_mujoco_arm_rejects_bad_input():
    plant = MujocoArm(POINT_MASS)
    with pytest.raises(ValueError, match=r"q must have shape \(2,\)"):
        plant.mass_matrix([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"dq must be finite"):
        plant.bias_forces([0.0, 0.0], [np.nan, 0.0])
    with pytest.raises(ValueError, match=r"arm must be an smcarm.Arm"):
        MujocoArm("arm")


# -- physical model: ours against MuJoCo ----------------------------------------------


@pytest.mark.parametrize("name", ARMS)
def test_physical_model_matches_mujoco(name):
    arm, plant = ARMS[name], MujocoArm(ARMS[name])
    worst = {"M": 0.0, "bias": 0.0, "ddq": 0.0}
    for q, dq, tau in states():
        pairs = {"M": (arm.mass_matrix(q), plant.mass_matrix(q)),
                 "bias": (arm.bias_forces(q, dq), plant.bias_forces(q, dq)),
                 "ddq": (arm.forward_dynamics(q, dq, tau), plant.forward_dynamics(q, dq, tau))}
        for key, (ours, theirs) in pairs.items():
            worst[key] = max(worst[key], rel(ours, theirs))
    assert max(worst.values()) <= RTOL, f"{name}: worst relative errors {worst}"


# -- thesis models: they differ from MuJoCo exactly where the errata say -------------


def test_thesis_printed_lacks_exactly_the_inertia_terms():
    printed = smcarm.thesis.arm(model="thesis-printed")
    plant = MujocoArm(printed)  # the physical arm, Table 5.2
    i1, i2 = printed.inertias
    missing = np.array([[i1 + i2, i2], [i2, 0.0]])
    for q, dq, tau in states():
        m_mj = plant.mass_matrix(q)
        assert_close(m_mj - printed.mass_matrix(q), missing, "physical M - printed M")
        # C and G are the physical ones.
        assert_close(printed.bias_forces(q, dq), plant.bias_forces(q, dq), "printed C dq + G")
        # So its ddq is the physical plant's with the missing inertia removed.
        rhs = tau - plant.bias_forces(q, dq)
        assert_close(printed.forward_dynamics(q, dq, tau), np.linalg.solve(m_mj - missing, rhs),
                     "printed ddq")


def test_thesis_printed_without_inertias_is_physical():
    printed = dataclasses.replace(POINT_MASS, model="thesis-printed")
    plant = MujocoArm(POINT_MASS)
    for q, dq, tau in states():
        assert_close(printed.forward_dynamics(q, dq, tau), plant.forward_dynamics(q, dq, tau),
                     "printed ddq, I = 0")


def code_gravity(arm: Arm, q):
    """The appendix code's G: no g, cos q2 where cos q1 belongs (docs/thesis.md#quirk-4-code-gravity)."""
    (m1, m2), (l1, l2) = arm.masses, arm.lengths
    c12 = math.cos(q[0] + q[1])
    return np.array([(m1 + m2) * l1 * math.cos(q[1]) + m2 * l2 * c12, m2 * l2 * c12])


@pytest.fixture(scope="module")
def code_arm():
    """thesis-code with Table 5.2's parameters, inertias included (which it ignores)."""
    return dataclasses.replace(TABLE_5_2, model="thesis-code")


def test_thesis_code_mass_matrix_lacks_every_inertia(code_arm):
    plant = MujocoArm(code_arm)  # physical, with Table 5.2's inertias
    i1, i2 = code_arm.inertias
    missing = np.array([[i1 + i2, i2], [i2, i2]])
    for q, _, _ in states():
        assert_close(plant.mass_matrix(q) - code_arm.mass_matrix(q), missing,
                     "physical M - code M")
    # smcarm.thesis.arm("thesis-code") carries no inertia at all: its M is the point-mass arm's.
    shipped, point = smcarm.thesis.arm(model="thesis-code"), MujocoArm(POINT_MASS)
    for q, _, _ in states():
        assert_close(shipped.mass_matrix(q), point.mass_matrix(q), "shipped code M")


def test_thesis_code_gravity_is_the_code_formula_and_not_physical(code_arm):
    plant = MujocoArm(code_arm)
    for q, _, _ in states():
        g_code = code_arm.gravity_vector(q)
        assert_close(g_code, code_gravity(code_arm, q), "code G")
        g_mj = plant.gravity_vector(q)
        # Link 2's term only misses g; link 1's has the wrong angle as well.
        assert g_mj[1] == pytest.approx(code_arm.gravity * g_code[1], rel=RTOL, abs=1e-12)
        assert rel(g_code, g_mj) > 0.5
    # Two poses that tell the formulas apart by eye.
    (m1, m2), (l1, l2), g = code_arm.masses, code_arm.lengths, code_arm.gravity
    q = np.array([math.pi / 2, -math.pi / 2])  # link 1 vertical, link 2 horizontal
    np.testing.assert_allclose(plant.gravity_vector(q), [m2 * g * l2, m2 * g * l2], rtol=1e-12,
                               atol=1e-12)
    np.testing.assert_allclose(code_arm.gravity_vector(q), [m2 * l2, m2 * l2], rtol=1e-12)
    q = np.array([0.0, math.pi / 2])  # link 1 horizontal, link 2 vertical
    np.testing.assert_allclose(plant.gravity_vector(q), [(m1 + m2) * g * l1, 0.0], atol=1e-12)
    np.testing.assert_allclose(code_arm.gravity_vector(q), [0.0, 0.0], atol=1e-12)


def test_thesis_code_coriolis_lacks_the_l2_factor(code_arm):
    # Without gravity MuJoCo's bias force is C dq alone (no cancellation against G).
    plant = MujocoArm(dataclasses.replace(code_arm, model="physical", gravity=0.0))
    (_, m2), (l1, l2) = code_arm.masses, code_arm.lengths
    assert l2 != 1.0  # otherwise the missing factor would be invisible
    for q, dq, _ in states():
        h_code = m2 * l1 * math.sin(q[1])  # appendix code: m2 r1 sin q2
        expected = np.array([-h_code * (2 * dq[0] * dq[1] + dq[1] ** 2), h_code * dq[0] ** 2])
        cdq_code = code_arm.coriolis_matrix(q, dq) @ dq
        assert_close(cdq_code, expected, "code C dq")
        cdq_mj = plant.bias_forces(q, dq)
        assert_close(cdq_code * l2, cdq_mj, "code C dq * l2 vs physical")
        assert rel(cdq_code, cdq_mj) == pytest.approx(abs(1 / l2 - 1), rel=1e-9)
