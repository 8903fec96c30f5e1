"""`Chain`: construction checks, the packed layout, the planar builder against the
two-link closed form, and the model-mismatch variants against formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from _rigid_body import Ours

from smcarm import Arm
from smcarm.model import chain as chain_module
from smcarm.model import two_link as dyn
from smcarm.model.arm_dynamics import HEAD
from smcarm.model.chain import Chain
from smcarm.model.robots import PLANAR3, SHIPPED, shipped

TABLE_5_2 = dict(masses=(1.0, 1.5), lengths=(1.0, 0.8), inertias=(12.0, 26.0), gravity=9.8)
ODD = dict(masses=(0.7, 2.3), lengths=(1.3, 0.45), inertias=(0.05, 0.4), gravity=3.7)
POINT = dict(masses=(1.0, 1.5), lengths=(1.0, 0.8), inertias=(0.0, 0.0), gravity=9.8)


def rel(a, b) -> float:
    return float(np.linalg.norm(np.subtract(a, b)) / np.linalg.norm(b))


def two_link_states(seed, n=64):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-math.pi, math.pi, 2), rng.uniform(-6, 6, 2), rng.uniform(-80, 80, 2)


# -- the planar builder is the two-link closed form -----------------------------------


@pytest.mark.parametrize("params", [TABLE_5_2, ODD, POINT], ids=["Table 5.2", "odd", "I=0"])
def test_planar_two_link_equals_the_closed_form(params):
    ours = Ours(Chain.planar(**params))
    arm = Arm(**params, model="physical")
    p = arm.pack()[HEAD:]  # the closed form's parameters, after (kind, n)
    for q, dq, tau in two_link_states(5):
        m11, m12, m22 = dyn.mass_matrix(p, q[1])
        assert rel(ours.mass_matrix(q), [[m11, m12], [m12, m22]]) <= 1e-12
        assert rel(ours.bias(q, dq), dyn.bias_forces(p, *q, *dq)) <= 1e-12
        assert rel(ours.gravity(q), dyn.gravity_vector(p, *q)) <= 1e-12
        assert rel(ours.forward_dynamics(q, dq, tau), dyn.forward_dynamics(p, *q, *dq, *tau)) <= 1e-12
        assert rel(ours.coriolis_matrix(q, dq),
                   np.reshape(dyn.coriolis_matrix(p, q[1], *dq), (2, 2))) <= 1e-12
        assert rel([ours.kinetic_energy(q, dq)], [dyn.kinetic_energy(p, q[1], *dq)]) <= 1e-12
        assert rel([ours.potential_energy(q)], [dyn.potential_energy(p, *q)]) <= 1e-12
        t = ours.tip_pose(q)
        fk = arm.forward_kinematics(q)
        assert np.abs(t - fk).max() <= 1e-12 * np.abs(fk).max()


def test_planar_geometry():
    c = Chain.planar(**PLANAR3)
    assert c.n_joints == 3 and c.joint_types == ("revolute",) * 3
    np.testing.assert_array_equal(c.translations[:, 0], (0.0, 0.5, 0.4))
    np.testing.assert_array_equal(c.coms[:, 0], PLANAR3["lengths"])
    np.testing.assert_array_equal(c.tip_translation, (0.3, 0.0, 0.0))
    np.testing.assert_array_equal(c.gravity, (0.0, -9.81, 0.0))
    np.testing.assert_array_equal(c.inertias[2], np.diag([0.005, 0.005, 0.01]))


# -- packed layout --------------------------------------------------------------------


def test_pack_header_and_layout():
    for name in SHIPPED:
        c = shipped(name)
        mp = c.pack()
        assert mp[0] == 1.0 == chain_module.KIND_CHAIN and mp[1] == c.n_joints
        assert mp.dtype == np.float64 and mp.ndim == 1 and not mp.flags.writeable
        assert mp.size == chain_module.packed_size(c.n_joints)
    # the offsets tile each block exactly once, in declaration order
    for fields, size in ((chain_module.HEADER_FIELDS, chain_module.HEADER_SIZE),
                         (chain_module.JOINT_FIELDS, chain_module.JOINT_SIZE)):
        offsets, total = chain_module._offsets(fields)
        assert total == size == sum(s for _, s in fields)
        assert list(offsets.values()) == list(np.cumsum([0] + [s for _, s in fields])[:-1])
    assert (chain_module.KIND, chain_module.N) == (0, 1)


def test_pack_contents():
    c = shipped("ur5")
    mp = c.pack()
    b = chain_module.HEADER_SIZE + 2 * chain_module.JOINT_SIZE
    assert mp[b + chain_module.J_MASS] == c.masses[2]
    np.testing.assert_allclose(mp[b + chain_module.J_FIRST_MOMENT:][:3], c.masses[2] * c.coms[2],
                               rtol=1e-15)
    np.testing.assert_array_equal(mp[chain_module.GRAVITY:][:3], c.gravity)


# -- validation -----------------------------------------------------------------------


def _planar2(**changes):
    c = Chain.planar(**POINT)
    fields = dict(joint_names=c.joint_names, joint_types=c.joint_types, rotations=c.rotations,
                  translations=c.translations, masses=c.masses, coms=c.coms, inertias=c.inertias)
    fields.update(changes)
    return fields


BAD = {
    "joint_names": dict(joint_names=("a", "a")),
    "joint_types": dict(joint_types=("revolute", "helical")),
    "rotations": dict(rotations=np.array([np.eye(3), np.diag([1.0, 1.0, -1.0])])),
    "translations": dict(translations=np.array([[0, 0, 0], [np.nan, 0, 0]])),
    "masses[1]": dict(masses=np.array([1.0, -1.0])),
    "masses must not all be zero": dict(masses=np.zeros(2)),
    "inertias[0] must be symmetric": dict(inertias=np.array([[[1, 0.1, 0], [0, 1, 0], [0, 0, 1]],
                                                             np.eye(3)])),
    "inertias[1] must be positive semi-definite": dict(inertias=np.array([np.eye(3),
                                                                          np.diag([1, 1, -0.1])])),
    "coms must have shape": dict(coms=np.zeros((3, 3))),
    "tip_rotation": dict(tip_rotation=2 * np.eye(3)),
    "gravity": dict(gravity=(0.0, 9.81)),
    "limits": dict(limits=[[1.0, 0.0], [0.0, 1.0]]),
}


@pytest.mark.parametrize("field", BAD)
def test_bad_fields_fail_where_made_with_one_line_naming_them(field):
    with pytest.raises(ValueError) as info:
        Chain(**_planar2(**BAD[field]))
    message = str(info.value)
    assert field in message and "\n" not in message


@pytest.mark.parametrize("kwargs, field", [
    (dict(masses=(1.0, 1.0), lengths=(1.0, 0.0)), "lengths[1]"),
    (dict(masses=(1.0, 1.0), lengths=(1.0, 1.0, 1.0)), "lengths"),
    (dict(masses=(1.0, 1.0), lengths=(1.0, 1.0), inertias=(0.0, -1.0)), "inertias[1]"),
    (dict(masses=(1.0, 1.0), lengths=(1.0, 1.0), gravity=-9.81), "gravity"),
    (dict(masses=(), lengths=()), "masses"),
])
def test_planar_checks(kwargs, field):
    with pytest.raises(ValueError, match=field.replace("[", r"\[").replace("]", r"\]")):
        Chain.planar(**kwargs)


def test_chain_is_frozen_and_its_arrays_read_only():
    c = shipped("planar3")
    with pytest.raises(AttributeError):
        c.masses = np.ones(3)
    with pytest.raises(ValueError):
        c.masses[0] = 5.0
    assert c == Chain.planar(**PLANAR3) and c != shipped("thesis")


def test_shipped_names():
    assert SHIPPED == ("thesis", "planar3", "ur5", "panda")
    with pytest.raises(ValueError, match="'thesis', 'planar3', 'ur5', 'panda'"):
        shipped("puma")
    assert shipped("thesis") == Chain.planar(**TABLE_5_2)


# -- model mismatch against formulas --------------------------------------------------


def point_mass_planar(lengths, points, inertias, q, g):
    """M and G of a planar arm of point masses, from the Lagrangian written out.

    ``points`` lists (link k, x, y, m): mass m at (x, y) in link k's frame (x along
    the link). Its position is sum_{j<k} l_j (cos, sin)(phi_j) + R(phi_k) (x, y) with
    phi_k = q_1 + ... + q_k; each link's rotational inertia I_k sees dphi_k.
    """
    n = len(q)
    phi = np.cumsum(q)
    m_mat, grav = np.zeros((n, n)), np.zeros(n)
    for k, x, y, m in points:
        jac = np.zeros((2, n))  # d(position)/dq
        for j in range(k + 1):
            # position = sum_{i<k} l_i e(phi_i) + R(phi_k)(x, y); d/dq_j hits phi_i for i >= j
            px = -sum(lengths[i] * math.sin(phi[i]) for i in range(j, k))
            py = sum(lengths[i] * math.cos(phi[i]) for i in range(j, k))
            px += -math.sin(phi[k]) * x - math.cos(phi[k]) * y
            py += math.cos(phi[k]) * x - math.sin(phi[k]) * y
            jac[:, j] = px, py
        m_mat += m * jac.T @ jac
        grav += m * g * jac[1]
    for k, inertia in enumerate(inertias):
        s = np.zeros(n)
        s[:k + 1] = 1.0
        m_mat += inertia * np.outer(s, s)
    return m_mat, grav


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0), (0.3, 0.0, 0.0), (0.1, -0.25, 0.4)])
def test_payload_is_a_point_mass_at_the_tip_frame(offset):
    base = Chain.planar(masses=(1.0, 1.5), lengths=(1.0, 0.8), inertias=(0.2, 0.1), gravity=9.8)
    loaded = Ours(base.with_payload(0.7, offset))
    x, y, _ = offset  # z offsets the plane: no effect on planar M or G
    points = [(0, 1.0, 0.0, 1.0), (1, 0.8, 0.0, 1.5), (1, 0.8 + x, y, 0.7)]
    rng = np.random.default_rng(9)
    for _ in range(16):
        q = rng.uniform(-math.pi, math.pi, 2)
        m_ref, g_ref = point_mass_planar((1.0, 0.8), points, (0.2, 0.1), q, 9.8)
        assert rel(loaded.mass_matrix(q), m_ref) <= 1e-12
        assert rel(loaded.gravity(q), g_ref) <= 1e-12
    assert base.with_payload(0.0) is base
    assert loaded.chain.masses[-1] == pytest.approx(2.2, rel=1e-15)


def test_scaled_scales_each_body():
    base = Chain.planar(**ODD)
    factors = (1.3, 0.6)
    scaled = Chain.planar(masses=np.multiply(ODD["masses"], factors), lengths=ODD["lengths"],
                          inertias=np.multiply(ODD["inertias"], factors), gravity=ODD["gravity"])
    a, b = Ours(base.scaled(masses=factors)), Ours(scaled)
    c = Ours(base.scaled(masses=2.0))
    for q, dq, _ in two_link_states(3, 16):
        assert rel(a.mass_matrix(q), b.mass_matrix(q)) <= 1e-14
        assert rel(a.bias(q, dq), b.bias(q, dq)) <= 1e-14
        assert rel(c.mass_matrix(q), 2.0 * Ours(base).mass_matrix(q)) <= 1e-15
    with pytest.raises(ValueError, match=r"masses\[1\]"):
        base.scaled(masses=(1.0, -1.0))
    with pytest.raises(ValueError, match="masses must have shape"):
        base.scaled(masses=(1.0, 1.0, 1.0))
