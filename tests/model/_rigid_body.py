"""Shared by the rigid-body tests: our kernels behind array-returning wrappers, the
models they run on, seeded random states and the error measure.

Nothing here computes a reference value; references come from Pinocchio, MuJoCo
or formulas written in the test files.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from smcarm.model import rbda
from smcarm.model.chain import Chain
from smcarm.model.robots import DATA, shipped
from smcarm.model.urdf import chain_from_urdf

RTOL = 1e-9
N_STATES = 64

#: A URDF that exercises what the shipped ones do not: a base below the root (a
#: turned mount), a prismatic joint, axes that are neither aligned nor +z
#: (including -z, -y and unit vectors off every axis), inertial frames with rpy and
#: products of inertia, fixed links inside the chain, a movable branch off the chain
#: (locked at 0) and a body beyond the tip on a prismatic joint (locked at 0).
MIXED_URDF = """<?xml version="1.0"?>
<robot name="mixed">
  <link name="world"/>
  <joint name="mount" type="fixed">
    <parent link="world"/><child link="base"/>
    <origin xyz="0.1 -0.05 0.2" rpy="0 0 0.3"/>
  </joint>
  <link name="base">
    <inertial><mass value="2.0"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.3" rpy="0.1 -0.2 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="1"/>
  </joint>
  <link name="l1">
    <inertial>
      <origin xyz="0.02 0.03 0.15" rpy="0.2 0.1 -0.3"/><mass value="3.1"/>
      <inertia ixx="0.05" ixy="0.002" ixz="-0.003" iyy="0.06" iyz="0.001" izz="0.02"/>
    </inertial>
    <visual><geometry><mesh filename="package://nowhere/meshes/l1.stl"/></geometry></visual>
    <collision><geometry><mesh filename="package://nowhere/meshes/l1.stl"/></geometry></collision>
  </link>
  <joint name="j2" type="prismatic">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.05 0.1 0.2" rpy="0.4 0.1 -0.2"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-0.2" upper="0.3" effort="10" velocity="1"/>
  </joint>
  <link name="l2">
    <inertial>
      <origin xyz="0 0.01 0.05" rpy="0 0 0"/><mass value="1.3"/>
      <inertia ixx="0.01" ixy="0" ixz="0.001" iyy="0.012" iyz="0" izz="0.008"/>
    </inertial>
  </link>
  <joint name="f2" type="fixed">
    <parent link="l2"/><child link="l2b"/><origin xyz="0.1 0 0.05" rpy="0 0.5 0"/>
  </joint>
  <link name="l2b">
    <inertial>
      <origin xyz="0.03 0 0" rpy="0.3 0 0"/><mass value="0.7"/>
      <inertia ixx="0.004" ixy="0.0005" ixz="0" iyy="0.003" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="side" type="revolute">
    <parent link="l2b"/><child link="sidearm"/>
    <origin xyz="0 0.08 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <link name="sidearm">
    <inertial>
      <origin xyz="0 0.05 0" rpy="0 0 0"/><mass value="0.4"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="j3" type="continuous">
    <parent link="l2b"/><child link="l3"/>
    <origin xyz="0.2 0 0" rpy="-0.3 0 0.2"/><axis xyz="0 -1 0"/>
  </joint>
  <link name="l3">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1.1"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.009" iyz="0.0002" izz="0.009"/>
    </inertial>
  </link>
  <joint name="j4" type="revolute">
    <parent link="l3"/><child link="l4"/>
    <origin xyz="0.25 0 0.02" rpy="0 0 0"/><axis xyz="0.48 0.6 0.64"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <link name="l4">
    <inertial>
      <origin xyz="0.01 0.02 0.03" rpy="0.5 -0.4 0.3"/><mass value="0.6"/>
      <inertia ixx="0.0011" ixy="0.0001" ixz="0.0002" iyy="0.0013" iyz="-0.0001" izz="0.0009"/>
    </inertial>
  </link>
  <joint name="j5" type="revolute">
    <parent link="l4"/><child link="l5"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/><axis xyz="0 0 -1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <link name="l5">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/><mass value="0.3"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0002"/>
    </inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="l5"/><child link="tool"/><origin xyz="0 0.01 0.1" rpy="0.2 0 -0.4"/>
  </joint>
  <link name="tool"/>
  <joint name="finger" type="prismatic">
    <parent link="tool"/><child link="fingertip"/>
    <origin xyz="0 0 0.03" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="1"/>
  </joint>
  <link name="fingertip">
    <inertial>
      <origin xyz="0 0.01 0.01" rpy="0 0 0"/><mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
  </link>
</robot>
"""
MIXED = dict(base="base", tip="tool", joints=("j1", "j2", "j3", "j4", "j5"))

#: The URDF arms: file, base, tip.
URDF_ARMS = {"ur5": (DATA / "ur5.urdf", "base_link", "tool0"),
             "panda": (DATA / "panda.urdf", "panda_link0", "panda_link8")}


def write_mixed(folder: Path, meshes: bool = True) -> Path:
    """The mixed URDF as a file; ``meshes=False`` drops its (absent) mesh references,
    which MuJoCo's compiler would try to open."""
    text = MIXED_URDF if meshes else "\n".join(
        line for line in MIXED_URDF.splitlines() if "<visual>" not in line and "<collision>" not in line)
    path = folder / ("mixed.urdf" if meshes else "mixed-no-meshes.urdf")
    path.write_text(text)
    return path


def rel(a, b) -> float:
    """Norm-wise relative difference of ``a`` from the reference ``b``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def assert_close(a, b, what: str, rtol: float = RTOL):
    err = rel(a, b)
    assert err <= rtol, f"{what}: relative error {err:.3e} > {rtol:g}"


def states(chain: Chain, seed: int, n: int = N_STATES):
    """Seeded random (q, dq, x): angles over the full circle and +-0.3 m for prismatic
    joints, brisk rates, and a third vector (a torque or an acceleration) of order 10."""
    rng = np.random.default_rng(seed)
    prismatic = np.array([t == "prismatic" for t in chain.joint_types])
    k = chain.n_joints
    for _ in range(n):
        q = np.where(prismatic, rng.uniform(-0.3, 0.3, k), rng.uniform(-math.pi, math.pi, k))
        yield q, rng.uniform(-3.0, 3.0, k), rng.uniform(-10.0, 10.0, k)


class Ours:
    """Our kernels on one chain, returning new arrays (a test convenience)."""

    def __init__(self, chain: Chain):
        self.chain = chain
        self.n = chain.n_joints
        self.mp = chain.pack().copy()
        self.work = np.full(rbda.work_size(self.n), np.nan)  # stale scratch must not matter

    def _vec(self, kernel, *args):
        out = np.zeros(self.n)
        kernel(self.mp, *map(np.asarray, args), out, self.work)
        return out

    def inverse_dynamics(self, q, dq, ddq):
        return self._vec(rbda.inverse_dynamics, q, dq, ddq)

    def bias(self, q, dq):
        return self.inverse_dynamics(q, dq, np.zeros(self.n))

    def forward_dynamics(self, q, dq, tau):
        return self._vec(rbda.forward_dynamics, q, dq, tau)

    def forward_dynamics_aba(self, q, dq, tau):
        return self._vec(rbda.forward_dynamics_aba, q, dq, tau)

    def slotine_li(self, q, dq, v, a):
        return self._vec(rbda.slotine_li, q, dq, v, a)

    def gravity(self, q):
        return self._vec(rbda.gravity, q)

    def mass_matrix(self, q):
        out = np.zeros((self.n, self.n))
        rbda.mass_matrix(self.mp, np.asarray(q), out, self.work)
        return out

    def coriolis_matrix(self, q, dq):
        out = np.zeros((self.n, self.n))
        rbda.coriolis_matrix(self.mp, np.asarray(q), np.asarray(dq), out, self.work)
        return out

    def tip_pose(self, q):
        out = np.zeros((4, 4))
        rbda.tip_pose(self.mp, np.asarray(q), out, self.work)
        return out

    def jacobian(self, q):
        out = np.zeros((6, self.n))
        rbda.jacobian(self.mp, np.asarray(q), out, self.work)
        return out

    def kinetic_energy(self, q, dq):
        return rbda.kinetic_energy(self.mp, np.asarray(q), np.asarray(dq), self.work)

    def potential_energy(self, q):
        return rbda.potential_energy(self.mp, np.asarray(q), self.work)


def chain_named(name: str, folder: Path | None = None) -> Chain:
    """A shipped chain, or "mixed" (needs a folder to write its URDF into)."""
    if name == "mixed":
        return chain_from_urdf(write_mixed(folder), base=MIXED["base"], tip=MIXED["tip"])
    return shipped(name)
