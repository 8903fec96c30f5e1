"""The joint armature (reflected rotor inertia, M(q) + diag(a)) in every dynamics kernel.

References: Pinocchio with ``model.armature`` and MuJoCo with ``dof_armature`` set
on models they build themselves (the same ones as the armature-free comparisons),
the two-link closed form against the chain, and (M + diag a)^-1 written out. The
armature of each arm is drawn at the size of its own mass matrix's diagonal, so a
missing or misplaced term changes the answers by order one.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from _rigid_body import Ours, assert_close, chain_named, rel, states

import smcarm
from smcarm import Arm
from smcarm.model.chain import Chain
from smcarm.model.robots import PLANAR3

ARMS = ("thesis", "planar3", "ur5", "panda")
THESIS = dict(masses=(1.0, 1.5), lengths=(1.0, 0.8), inertias=(12.0, 26.0), gravity=9.8)
ODD = dict(masses=(0.7, 2.3), lengths=(1.3, 0.45), inertias=(0.05, 0.4), gravity=3.7)


def armature_for(chain: Chain, seed: int) -> np.ndarray:
    """A random nonzero armature per joint, 0.3 to 2 times M_ii(0) of the bare chain."""
    rng = np.random.default_rng(seed)
    m0 = Ours(chain).mass_matrix(np.zeros(chain.n_joints))
    return rng.uniform(0.3, 2.0, chain.n_joints) * np.diag(m0)


def with_armature(name: str):
    """(bare chain, the chain with armature, the armature): "thesis" is Table 5.2's
    two-link arm as a chain (`Arm.as_chain`)."""
    bare = smcarm.thesis.arm().as_chain() if name == "thesis" else chain_named(name)
    a = armature_for(bare, seed=len(name))
    return bare, bare._replace(armature=a), a


# -- Pinocchio with model.armature ----------------------------------------------------


@pytest.fixture(scope="module", params=ARMS)
def pinocchio_arm(request):
    pin = pytest.importorskip("pinocchio")
    from test_rbda_against_pinocchio import Reference, planar_model, urdf_model

    from _rigid_body import URDF_ARMS

    name = request.param
    bare, chain, a = with_armature(name)
    if name in ("thesis", "planar3"):
        p = THESIS if name == "thesis" else PLANAR3
        model = planar_model(p["masses"], p["lengths"], p["inertias"], p["gravity"])
        ref = Reference(model, "tip", None)
    else:
        path, base, tip = URDF_ARMS[name]
        ref = Reference(urdf_model(path, chain.joint_names), tip, base)
    assert tuple(ref.model.names[1:]) == chain.joint_names
    bare_m = Reference(pin.Model(ref.model), ref.model.frames[ref.tip].name, None)
    ref.model.armature = a
    assert np.array_equal(ref.model.armature, a)
    return pin, name, Ours(chain), ref, bare_m, a


def test_mass_matrix_against_pinocchio(pinocchio_arm):
    pin, name, ours, ref, bare, a = pinocchio_arm
    for q, _, _ in states(ours.chain, 41):
        expected = ref.mass_matrix(q)
        assert_close(expected - bare.mass_matrix(q), np.diag(a), f"{name} Pinocchio's own M + diag a")
        assert_close(ours.mass_matrix(q), expected, f"{name} M + diag a")


def test_inverse_dynamics_against_pinocchio(pinocchio_arm):
    pin, name, ours, ref, _, _ = pinocchio_arm
    for q, dq, ddq in states(ours.chain, 42):
        expected = pin.rnea(ref.model, ref.data, ref.q(q), dq, ddq)
        assert_close(ours.inverse_dynamics(q, dq, ddq), expected, f"{name} RNEA")
        # armature has no Coriolis, centrifugal or gravity part
        assert_close(ours.bias(q, dq), pin.nonLinearEffects(ref.model, ref.data, ref.q(q), dq),
                     f"{name} C dq + G")
        assert_close(ours.gravity(q), pin.computeGeneralizedGravity(ref.model, ref.data, ref.q(q)),
                     f"{name} G")


def test_forward_dynamics_against_pinocchio(pinocchio_arm):
    pin, name, ours, ref, _, _ = pinocchio_arm
    for q, dq, tau in states(ours.chain, 43):
        expected = pin.aba(ref.model, ref.data, ref.q(q), dq, tau)
        assert_close(ours.forward_dynamics(q, dq, tau), expected, f"{name} ddq (CRBA + LDL^T)")
        assert_close(ours.forward_dynamics_aba(q, dq, tau), expected, f"{name} ddq (ABA)")


def test_slotine_li_against_pinocchio(pinocchio_arm):
    pin, name, ours, ref, _, _ = pinocchio_arm
    rng = np.random.default_rng(44)
    for q, dq, a_r in states(ours.chain, 44):
        assert_close(ours.slotine_li(q, dq, dq, a_r), pin.rnea(ref.model, ref.data, ref.q(q), dq, a_r),
                     f"{name} slotine_li(v = dq) = RNEA")
        v = rng.uniform(-3.0, 3.0, ours.n)
        expected = (ref.mass_matrix(q) @ a_r
                    + pin.computeCoriolisMatrix(ref.model, ref.data, ref.q(q), dq) @ v
                    + pin.computeGeneralizedGravity(ref.model, ref.data, ref.q(q)))
        assert_close(ours.slotine_li(q, dq, v, a_r), expected, f"{name} (M + diag a) a + C v + G")


def test_kinetic_energy_includes_the_rotors(pinocchio_arm):
    _, name, ours, _, bare, a = pinocchio_arm
    for q, dq, _ in states(ours.chain, 45):
        expected = 0.5 * dq @ (bare.mass_matrix(q) + np.diag(a)) @ dq
        assert_close([ours.kinetic_energy(q, dq)], [expected], f"{name} T")


# -- MuJoCo with dof_armature --------------------------------------------------------


@pytest.fixture(scope="module", params=ARMS)
def mujoco_arm(request, tmp_path_factory):
    mujoco = pytest.importorskip("mujoco")
    from test_rbda_against_mujoco import planar_mjcf

    from _rigid_body import URDF_ARMS

    name = request.param
    bare, chain, a = with_armature(name)
    if name in ("thesis", "planar3"):
        p = THESIS if name == "thesis" else PLANAR3
        model = mujoco.MjModel.from_xml_string(planar_mjcf(p["masses"], p["lengths"],
                                                           p["inertias"], p["gravity"]))
    else:
        model = mujoco.MjModel.from_xml_path(str(URDF_ARMS[name][0]))
    dofs = np.array([model.joint(j).dofadr[0] for j in chain.joint_names])
    assert np.all(model.dof_armature == 0.0)
    model.dof_armature[dofs] = a
    return mujoco, name, Ours(chain), model, dofs


def test_mass_matrix_and_acceleration_against_mujoco(mujoco_arm):
    """qM with the armature; qacc itself where every joint is the chain's, else the
    solve of the chain's block of qM (the Panda's fingers held at rest at 0)."""
    mujoco, name, ours, model, dofs = mujoco_arm
    data = mujoco.MjData(model)
    for q, dq, tau in states(ours.chain, 46):
        data.qpos[:], data.qvel[:], data.qfrc_applied[:] = 0.0, 0.0, 0.0
        data.qpos[dofs], data.qvel[dofs], data.qfrc_applied[dofs] = q, dq, tau
        mujoco.mj_forward(model, data)
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        m = full[np.ix_(dofs, dofs)]
        assert_close(ours.mass_matrix(q), m, f"{name} qM")
        if model.nv == ours.n:
            expected = data.qacc[dofs]
        else:
            expected = np.linalg.solve(m, tau - data.qfrc_bias[dofs])
        assert_close(ours.forward_dynamics(q, dq, tau), expected, f"{name} qacc")


@pytest.mark.parametrize("name", ARMS)
def test_mujoco_backend_writes_the_armature(name):
    """`arm_mjcf` carries the Arm's armature: MujocoArm's M and ddq are the Arm's."""
    pytest.importorskip("mujoco")
    from smcarm.backends.mujoco import MujocoArm, arm_mjcf

    bare, _, a = with_armature(name)
    arm = smcarm.thesis.arm() if name == "thesis" else Arm(robot=name)
    arm = dataclasses.replace(arm, armature=tuple(a))
    text = arm_mjcf(arm)
    assert text.count(" armature=") == arm.n_joints
    assert " armature=" not in arm_mjcf(dataclasses.replace(arm, armature=0.0))
    plant = MujocoArm(arm)
    assert np.array_equal(plant.model.dof_armature[plant.dofadr], a)
    for q, dq, tau in states(bare, 47, n=16):
        assert_close(arm.mass_matrix(q), plant.mass_matrix(q), f"{name} M")
        assert_close(arm.forward_dynamics(q, dq, tau), plant.forward_dynamics(q, dq, tau),
                     f"{name} ddq")


# -- the two-link closed form ---------------------------------------------------------


@pytest.mark.parametrize("params", [THESIS, ODD], ids=["Table 5.2", "odd"])
def test_closed_form_equals_the_chain(params):
    rng = np.random.default_rng(48)
    armature = tuple(rng.uniform(0.5, 3.0, 2))
    arm = Arm(**params, armature=armature)
    assert arm.is_two_link_planar
    chain = arm.as_chain()
    assert np.array_equal(chain.armature, armature)
    ours = Ours(chain)
    bare = Arm(**params)
    for q, dq, tau in states(chain, 49):
        v = rng.uniform(-3.0, 3.0, 2)
        assert rel(arm.mass_matrix(q), ours.mass_matrix(q)) <= 1e-12
        assert rel(arm.mass_matrix(q) - bare.mass_matrix(q), np.diag(armature)) <= 1e-12
        assert rel(arm.inverse_dynamics(q, dq, tau), ours.inverse_dynamics(q, dq, tau)) <= 1e-12
        assert rel(arm.forward_dynamics(q, dq, tau), ours.forward_dynamics(q, dq, tau)) <= 1e-12
        assert rel(arm.slotine_li(q, dq, v, tau), ours.slotine_li(q, dq, v, tau)) <= 1e-12
        assert rel(arm.coriolis_matrix(q, dq), ours.coriolis_matrix(q, dq)) <= 1e-12
        assert rel(arm.gravity_vector(q), ours.gravity(q)) <= 1e-12
        assert rel([arm.kinetic_energy(q, dq)], [ours.kinetic_energy(q, dq)]) <= 1e-12
        assert rel([arm.potential_energy(q)], [ours.potential_energy(q)]) <= 1e-12


def test_zero_armature_leaves_the_closed_form_bits_alone():
    """a = 0 adds 0.0, which changes no float: same M, ddq and torque to the bit as
    the arm without the field set."""
    arm, zero = smcarm.thesis.arm(), dataclasses.replace(smcarm.thesis.arm(), armature=(0.0, 0.0))
    assert zero.armature == (0.0, 0.0)
    for q, dq, tau in states(arm.as_chain(), 50, n=16):
        assert np.array_equal(arm.mass_matrix(q), zero.mass_matrix(q))
        assert np.array_equal(arm.forward_dynamics(q, dq, tau), zero.forward_dynamics(q, dq, tau))
        assert np.array_equal(arm.slotine_li(q, dq, dq, tau), zero.slotine_li(q, dq, dq, tau))


# -- what the armature does to the acceleration --------------------------------------


def test_pendulum_without_gravity():
    """One revolute joint at q = 0, no gravity: ddq = tau / (m l^2 + I + a)."""
    m, length, inertia, tau = 1.7, 0.6, 0.05, 2.3
    for a in (0.0, 0.1, 0.8, 5.0):
        chain = Chain.planar(masses=[m], lengths=[length], inertias=[inertia], gravity=0.0,
                             armature=[a])
        ours = Ours(chain)
        expected = tau / (m * length ** 2 + inertia + a)
        for kernel in (ours.forward_dynamics, ours.forward_dynamics_aba):
            ddq = kernel([0.0], [0.0], [tau])[0]
            assert abs(ddq - expected) <= 4 * np.finfo(float).eps * expected, (a, ddq, expected)
        arm = Arm.planar(masses=[m], lengths=[length], inertias=inertia, gravity=0.0, armature=a)
        assert abs(arm.forward_dynamics([0.0], [0.0], [tau])[0] - expected) <= 4e-16 * expected


@pytest.mark.parametrize("name", ARMS)
def test_acceleration_changes_as_m_plus_diag_a_predicts(name):
    """ddq with armature = (M + diag a)^-1 (tau - C dq - G), every term taken from the
    arm without armature -- for all joints at once and for one joint's alone."""
    bare, chain, a = with_armature(name)
    without, ours = Ours(bare), Ours(chain)
    for q, dq, tau in states(bare, 51, n=16):
        m, bias = without.mass_matrix(q), without.bias(q, dq)
        for only in (None, 0, bare.n_joints - 1):
            aa = a if only is None else np.where(np.arange(bare.n_joints) == only, a, 0.0)
            one = Ours(bare._replace(armature=aa))
            expected = np.linalg.solve(m + np.diag(aa), tau - bias)
            assert_close(one.forward_dynamics(q, dq, tau), expected, f"{name} ddq, joint {only}")
            assert_close(one.forward_dynamics_aba(q, dq, tau), expected, f"{name} ABA, joint {only}")
        assert_close(ours.inverse_dynamics(q, dq, tau),
                     without.inverse_dynamics(q, dq, tau) + a * tau, f"{name} tau + a ddq")


# -- energy ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["thesis-closed-form", "planar3", "panda"])
def test_energy_is_conserved_without_torque(name):
    """The RK4 property of tests/model/test_rbda_properties.py with the armature: the
    drift is O(h^4) only if the kinetic energy carries the term the dynamics does."""
    from test_rbda_properties import rk4_energy_drift

    if name == "thesis-closed-form":
        plant = Arm(**ODD, armature=(0.4, 0.9))  # the closed form (Table 5.2's I is huge)
        n = 2
    else:
        _, chain, _ = with_armature(name)
        plant, n = Ours(chain), chain.n_joints
    rng = np.random.default_rng(29)
    q, dq = rng.uniform(-1.0, 1.0, n), rng.uniform(-2.0, 2.0, n)
    coarse, e0 = rk4_energy_drift(plant, q, dq, 4e-3)
    fine, _ = rk4_energy_drift(plant, q, dq, 2e-3)
    scale = abs(e0) + plant.kinetic_energy(q, dq)
    assert coarse <= 1e-5 * scale, (name, coarse)
    assert 10.0 <= coarse / fine <= 24.0, (name, coarse / fine)


# -- the variants keep it ------------------------------------------------------------


@pytest.mark.parametrize("make", [lambda a: Arm(**THESIS, armature=a),
                                  lambda a: Arm(masses=(1.0, 2.0, 0.5), lengths=(0.5, 0.4, 0.3),
                                                armature=a[:1] * 3),
                                  lambda a: Arm(robot="ur5", armature=a * 3)],
                         ids=["two-link", "planar3", "ur5"])
def test_payload_scaling_and_replace_keep_the_armature(make):
    a = (0.25, 0.75)
    arm = make(a)
    bare = dataclasses.replace(arm, armature=0.0)
    diag = np.diag(arm.joint_armature)
    q = np.linspace(0.3, -0.4, arm.n_joints)
    scale = 1.2 if arm.chain is not None else (1.2, 0.8, 1.1)[:arm.n_joints]
    pairs = [(arm, bare), (arm.with_payload(0.7), bare.with_payload(0.7)),
             (arm.scaled(mass=scale), bare.scaled(mass=scale))]
    if arm.chain is None:
        pairs.append((arm.scaled(inertia=1.5, length=0.9), bare.scaled(inertia=1.5, length=0.9)))
    for with_a, without in pairs:
        assert with_a.armature == arm.armature  # the motors', never scaled
        assert rel(with_a.mass_matrix(q) - without.mass_matrix(q), diag) <= 1e-12
        assert np.array_equal(with_a.as_chain().armature, arm.joint_armature)
    assert not np.array_equal(bare.pack(), arm.pack())
    assert np.array_equal(dataclasses.replace(bare, armature=arm.armature).pack(), arm.pack())


def test_armature_on_an_arm_from_a_urdf_file():
    from _rigid_body import URDF_ARMS

    path, base, tip = URDF_ARMS["ur5"]
    arm = Arm.from_urdf(path, base=base, tip=tip, armature=0.5)
    assert np.array_equal(arm.chain.armature, [0.5] * 6)
    assert np.array_equal(arm.pack(), Arm(robot="ur5", armature=0.5).pack())
    q = np.full(6, 0.2)
    assert rel(arm.mass_matrix(q) - Arm.from_urdf(path, base=base, tip=tip).mass_matrix(q),
               0.5 * np.eye(6)) <= 1e-12


# -- bad input -------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs, pattern", [
    (dict(**THESIS, armature=-0.1), r"armature must be a finite number >= 0, got -0\.1"),
    (dict(**THESIS, armature=(0.1, -2.0)), r"armature\[1\] must be a finite number >= 0"),
    (dict(**THESIS, armature=(0.1, math.nan)), r"armature\[1\] must be a finite number >= 0"),
    (dict(**THESIS, armature=(0.1, 0.2, 0.3)), r"armature must hold one number per joint \(2 "),
    (dict(robot="ur5", armature=(0.1, 0.2)), r"armature must hold one number per joint \(6 "),
    (dict(**THESIS, armature="heavy"), r"armature must be a number or a list of numbers"),
    (dict(**THESIS, model="thesis-printed", armature=0.1),
     r"armature applies to the physical model only \(model 'thesis-printed'"),
    (dict(**THESIS, model="thesis-code", armature=(0.0, 0.2)),
     r"armature applies to the physical model only \(model 'thesis-code'"),
])
def test_bad_armature(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern) as exc:
        Arm(**kwargs)
    assert "\n" not in str(exc.value)
    assert str(exc.value).startswith("armature")


def test_zero_armature_is_fine_on_the_thesis_models():
    for model in ("thesis-printed", "thesis-code"):
        assert smcarm.thesis.arm(model).armature == 0.0
        assert dataclasses.replace(smcarm.thesis.arm(model), armature=(0.0, 0.0)).model == model


@pytest.mark.parametrize("armature, pattern", [
    ([0.1, -1.0], r"armature\[1\] must be a finite number >= 0"),
    ([0.1], r"armature must have shape \(2,\)"),
    ([[0.1, 0.2]], r"armature must have shape \(2,\)"),
])
def test_chain_rejects_a_bad_armature(armature, pattern):
    with pytest.raises(ValueError, match=pattern):
        Chain.planar(masses=[1.0, 1.0], lengths=[1.0, 1.0], armature=armature)
    with pytest.raises(ValueError, match=pattern):
        Chain.planar(masses=[1.0, 1.0], lengths=[1.0, 1.0])._replace(armature=armature)


def test_chain_variants_keep_the_armature():
    """The armature is the motors': a payload and scaled bodies leave it as it is."""
    _, chain, a = with_armature("ur5")
    for variant in (chain.with_payload(1.5, offset=(0.0, 0.0, 0.1)), chain.scaled(masses=2.0),
                    chain.scaled(masses=np.linspace(0.5, 1.5, 6))):
        assert np.array_equal(variant.armature, a)
        assert not variant.armature.flags.writeable


def test_packed_joint_block_carries_the_armature():
    from smcarm.model import chain as chain_module

    _, chain, a = with_armature("panda")
    mp = chain.pack()
    for i in range(chain.n_joints):
        b = chain_module.HEADER_SIZE + i * chain_module.JOINT_SIZE
        assert mp[b + chain_module.J_ARMATURE] == a[i]
    assert chain != chain_named("panda") and chain._replace() == chain
