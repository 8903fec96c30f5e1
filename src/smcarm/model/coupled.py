"""Coupled joints: a chain whose joints follow fewer independent coordinates (URDF mimic).

A URDF ``<mimic joint="L" multiplier="a" offset="b"/>`` makes a joint's position
a q_L + b. A chain with such joints has n independent coordinates q (the joints that
mimic none, `Coupling.names`) and n_full >= n moving joints; with the constant map

    q_full = G q + b,        dq_full = G dq,      ddq_full = G ddq

(G[j, c] = a_j where joint j follows coordinate c: 1 for the coordinate's own joint)
the Lagrangian of the coupled system is the chain's at q_full, and its equations of
motion are the chain's projected onto the coordinates (dG = 0):

    M_r(q) = G^T M(q_full) G,     h_r(q, dq) = G^T (C(q_full, G dq) G dq + G(q_full)),

C_r = G^T C G keeps dM_r/dt - 2 C_r skew, and the torque tau_r of a coordinate is
what its actuator gives; the mimic joints' torques are the coupling's (a gear or a
linkage), never actuated on their own. The same holds for Pinocchio's mimic joints
(``buildModelFromUrdf(..., mimic=True)``), against which the tests check it.

Branches
--------
A coordinate may move a joint off the chain from base to tip: the Panda's
``panda_finger_joint2`` (on the chain to ``panda_rightfinger``) mimics
``panda_finger_joint1``, which moves the other finger. The system is then a tree,
and its Lagrangian is still a sum over bodies. So it is computed as a sum of serial
chains, each an ordinary `smcarm.model.chain.Chain`: the main path (base to tip,
every moving joint on it, the bodies it carries) and one branch path per coupled
joint off it (the moving joints from the base down to that joint, with mass on that
joint's body alone). Each path p has its own map q_p = G_p q + b_p, and

    M_r = sum_p G_p^T M_p G_p + diag(armature),    h_r = sum_p G_p^T h_p.

Every path runs on the compiled algorithms of `smcarm.model.rbda` unchanged.

Packed layout (kind `COUPLED` of `smcarm.model.arm_dynamics`)
--------------------------------------------------------------
`HEADER_FIELDS` (kind, n, the number of paths), the armature of the n coordinates,
then per path `PATH_FIELDS` (its joint count n_p and the length of its chain pack),
its `PATH_JOINT_FIELDS` (n_p entries each: the coordinate each joint follows, the
multiplier, the offset) and the path's `Chain.pack`. Offsets come from these
declarations (`_first_path`, `_next_path`, `_chain_of`).

Scratch
-------
The kernels run inside the caller's ``work`` (`smcarm.model.arm_dynamics.work_size`):
the reduced n x n matrix, then, for one path at a time, its `PATH_VECTORS` joint
vectors and its `rbda` work.
A path may have at most `path_joints_max(n)` joints, which every coupled arm built
from a URDF is checked against (`Coupling`); it bounds the scratch that
`scratch_size` declares.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smcarm._jit import kernel
from smcarm.model import rbda
from smcarm.model.cholesky import cholesky
from smcarm.model.chain import _offsets

#: ``mp[0]`` of a coupled pack (`smcarm.model.arm_dynamics`'s kinds: 0, 1, 2 taken).
COUPLED = 3.0

HEADER_FIELDS = (("kind", 1), ("n", 1), ("paths", 1))
PATH_FIELDS = (("joints", 1), ("size", 1))
PATH_JOINT_FIELDS = ("coordinate", "multiplier", "offset")
_HEADER, HEADER_SIZE = _offsets(HEADER_FIELDS)
_PATH, PATH_HEADER_SIZE = _offsets(PATH_FIELDS)
H_N, H_PATHS = _HEADER["n"], _HEADER["paths"]
P_JOINTS, P_SIZE = _PATH["joints"], _PATH["size"]
#: joint vectors of one path in the scratch: q, dq, and two more (v or ddq, a) and tau
PATH_VECTORS = 5


def path_joints_max(n: int) -> int:
    """The most joints one serial path of a coupled arm with n coordinates may have:
    n of its own and up to n + 4 that follow them (a gripper's linkage)."""
    return 2 * n + 4


def _scratch_bound(n):
    """n x n, then per path of m = 2n + 4 joints (`path_joints_max`, written out for the
    compiled form) its vectors and rbda's work for m joints (`rbda.work_size`)."""
    m = 2 * n + 4
    return n * n + PATH_VECTORS * m + m * rbda.WORK_JOINT_SIZE + m * m + rbda.WORK_VECTORS * m


def scratch_size(n: int) -> int:
    """Work entries the coupled kernels need for n coordinates (every path with at
    most `path_joints_max` joints)."""
    return int(_scratch_bound(int(n)))


scratch_size_k = kernel(_scratch_bound)


@dataclass(frozen=True, eq=False)
class Path:
    """One serial path of a coupled arm: its chain (None for the main path: the `Chain`
    that carries the coupling) and, per joint of it, the coordinate it follows, the
    multiplier and the offset (q_path = multiplier * q[coordinate] + offset)."""
    chain: object
    coordinate: np.ndarray
    multiplier: np.ndarray
    offset: np.ndarray

    def positions(self, q) -> np.ndarray:
        """The path's joint positions for coordinates q (..., n)."""
        q = np.asarray(q, dtype=float)
        return q[..., self.coordinate] * self.multiplier + self.offset

    def matrix(self, n: int) -> np.ndarray:
        """G_p (n_p, n)."""
        G = np.zeros((len(self.coordinate), n))
        G[np.arange(len(self.coordinate)), self.coordinate] = self.multiplier
        return G


@dataclass(frozen=True, kw_only=True, eq=False)
class Coupling:
    """The coordinates of a chain with coupled joints, and the paths that move.

    Parameters
    ----------
    names, types : n str each
        The independent coordinates (each a joint that mimics none) and their types.
    limits : (n, 2) array
        Position limits of each coordinate: its own joint's, narrowed by every joint
        that follows it (a follower's limits mapped back through its law).
    velocity_limits, effort_limits : (n,) arrays
        Speed limits likewise (a follower's divided by |multiplier|); effort: the
        coordinate's own joint's, the actuator that drives the group.
    armature : (n,) array
        Rotor inertia on each coordinate, added to M_r's diagonal.
    main : Path
        The chain from base to tip (the `Chain` itself carries this coupling).
    branches : tuple of Path
        A path per coupled joint off the chain (module docstring).
    """
    names: tuple
    types: tuple
    limits: np.ndarray
    velocity_limits: np.ndarray
    effort_limits: np.ndarray
    armature: np.ndarray
    main: Path
    branches: tuple = ()

    def __post_init__(self):
        n = len(self.names)
        for path in (self.main, *self.branches):
            if len(path.coordinate) > path_joints_max(n):
                raise ValueError(f"a serial path of {len(path.coordinate)} joints following "
                                 f"{n} coordinates: at most {path_joints_max(n)} are supported")

    @property
    def n(self) -> int:
        return len(self.names)

    @property
    def paths(self) -> tuple:
        return (self.main, *self.branches)

    def replace(self, **changes) -> "Coupling":
        fields = {k: getattr(self, k) for k in ("names", "types", "limits", "velocity_limits",
                                                 "effort_limits", "armature", "main", "branches")}
        fields.update(changes)
        return Coupling(**fields)

    def key(self) -> tuple:
        """What identifies the coupling (for equality of chains)."""
        return (self.names, self.types, *(np.asarray(x).tobytes() for x in (
            self.limits, self.velocity_limits, self.effort_limits, self.armature)),
            *((b"" if p.chain is None else p.chain.pack().tobytes(), p.coordinate.tobytes(),
               p.multiplier.tobytes(), p.offset.tobytes()) for p in self.paths))


def pack(chain) -> np.ndarray:
    """The coupled pack (module docstring) of a `Chain` that carries a coupling,
    read-only."""
    coupling = chain.coupling
    parts = [np.array([COUPLED, coupling.n, len(coupling.paths)], dtype=float),
             np.asarray(coupling.armature, dtype=float)]
    for path in coupling.paths:
        mp = (chain if path.chain is None else path.chain).pack()
        parts += [np.array([len(path.coordinate), mp.shape[0]], dtype=float),
                  path.coordinate.astype(float), path.multiplier, path.offset, mp]
    out = np.concatenate(parts)
    out.setflags(write=False)
    return out


# -- compiled kernels ---------------------------------------------------------------------


@kernel(inline="always")
def _first_path(mp):
    return HEADER_SIZE + int(mp[H_N])


@kernel(inline="always")
def _next_path(mp, a):
    m = int(mp[a + P_JOINTS])
    return a + PATH_HEADER_SIZE + 3 * m + int(mp[a + P_SIZE])


@kernel(inline="always")
def _chain_of(mp, a):
    m = int(mp[a + P_JOINTS])
    start = a + PATH_HEADER_SIZE + 3 * m
    return mp[start:start + int(mp[a + P_SIZE])]


@kernel(inline="always")
def _map(mp, a, x, out, offset):
    """out = multiplier * x[coordinate] (+ offset) for the joints of the path at a."""
    m = int(mp[a + P_JOINTS])
    c0 = a + PATH_HEADER_SIZE
    for i in range(m):
        out[i] = mp[c0 + m + i] * x[int(mp[c0 + i])]
        if offset:
            out[i] += mp[c0 + 2 * m + i]


@kernel(inline="always")
def _add_back(mp, a, x, out):
    """out += G_p^T x for the path at a."""
    m = int(mp[a + P_JOINTS])
    c0 = a + PATH_HEADER_SIZE
    for i in range(m):
        out[int(mp[c0 + i])] += mp[c0 + m + i] * x[i]


@kernel(inline="always")
def _views(mp, a, work):
    """The path's vectors and its rbda work inside ``work`` (after the n x n matrix)."""
    n = int(mp[H_N])
    m = int(mp[a + P_JOINTS])
    s = n * n
    return (work[s:s + m], work[s + m:s + 2 * m], work[s + 2 * m:s + 3 * m],
            work[s + 3 * m:s + 4 * m], work[s + 4 * m:s + 5 * m], work[s + 5 * m:])


@kernel(inline="always")
def _start_matrix(mp, out, armature):
    """out (n x n, row-major) = diag(armature) of the coordinates, or zero."""
    n = int(mp[H_N])
    for i in range(n):
        for j in range(n):
            out[i * n + j] = 0.0
        if armature:
            out[i * n + i] = mp[HEADER_SIZE + i]


@kernel(inline="always")
def _add_matrix(mp, at, x, out):
    """out (n x n, row-major) += G_p^T X G_p for the path at ``at``, X its n_p x n_p
    matrix row-major at the start of ``x``."""
    n = int(mp[H_N])
    m = int(mp[at + P_JOINTS])
    c0 = at + PATH_HEADER_SIZE
    for i in range(m):
        ci, ai = int(mp[c0 + i]), mp[c0 + m + i]
        for j in range(m):
            cj, aj = int(mp[c0 + j]), mp[c0 + m + j]
            out[ci * n + cj] += ai * aj * x[i * m + j]


#: `_project`'s kinds, as NumPy integers: a literal would compile it once per kind
#: (`smcarm._jit.offset`).
_INVERSE, _SLOTINE_LI, _GRAVITY = np.int64(0), np.int64(1), np.int64(2)


@kernel
def _project(mp, q, dq, v, a_r, tau, kind, work):
    """tau = sum_p G_p^T f_p with f_p the path's ``kind``: 0 inverse dynamics at
    (q, dq, v) (v the acceleration), 1 Slotine--Li at (q, dq, v, a_r), 2 gravity;
    the armature's term added."""
    n = int(mp[H_N])
    for i in range(n):
        tau[i] = 0.0
        if kind == 0:
            tau[i] = mp[HEADER_SIZE + i] * v[i]
        elif kind == 1:
            tau[i] = mp[HEADER_SIZE + i] * a_r[i]
    at = _first_path(mp)
    for _ in range(int(mp[H_PATHS])):
        qp, dqp, vp, ap, fp, w = _views(mp, at, work)
        cp = _chain_of(mp, at)
        _map(mp, at, q, qp, True)
        if kind == 0:
            _map(mp, at, dq, dqp, False)
            _map(mp, at, v, vp, False)
            rbda.inverse_dynamics(cp, qp, dqp, vp, fp, w)
        elif kind == 1:
            _map(mp, at, dq, dqp, False)
            _map(mp, at, v, vp, False)
            _map(mp, at, a_r, ap, False)
            rbda.slotine_li(cp, qp, dqp, vp, ap, fp, w)
        else:
            rbda.gravity(cp, qp, fp, w)
        _add_back(mp, at, fp, tau)
        at = _next_path(mp, at)


@kernel
def inverse_dynamics(mp, q, dq, ddq, tau, work):
    """tau_r = M_r ddq + h_r = G^T tau(q_full, G dq, G ddq) (+ armature ddq)."""
    _project(mp, q, dq, ddq, ddq, tau, _INVERSE, work)


@kernel
def slotine_li(mp, q, dq, v, a, tau, work):
    """M_r a + C_r v + G_r = sum_p G_p^T (the path's Slotine--Li term at G_p v, G_p a)."""
    _project(mp, q, dq, v, a, tau, _SLOTINE_LI, work)


@kernel
def gravity(mp, q, g, work):
    """G_r = sum_p G_p^T G_p(q_p)."""
    _project(mp, q, q, q, q, g, _GRAVITY, work)


@kernel
def _reduce_matrix(mp, q, dq, out, coriolis, work):
    """out (n x n, row-major at work[0:n*n] when ``out`` is that view) = sum_p
    G_p^T X_p G_p with X_p the path's M (coriolis False, armature on the diagonal)
    or C at G_p dq."""
    _start_matrix(mp, out, not coriolis)
    at = _first_path(mp)
    for _ in range(int(mp[H_PATHS])):
        m = int(mp[at + P_JOINTS])
        qp, dqp, _, _, _, w = _views(mp, at, work)
        cp = _chain_of(mp, at)
        _map(mp, at, q, qp, True)
        rbda._transforms(cp, qp, w)
        wm = m * rbda.WORK_JOINT_SIZE
        if coriolis:
            # C_p into the rbda work's own n_p x n_p matrix slot (as CRBA's M_p below)
            _map(mp, at, dq, dqp, False)
            rbda.coriolis_columns(cp, dqp, w)
        else:
            rbda._crba(cp, w)
        _add_matrix(mp, at, w[wm:], out)
        at = _next_path(mp, at)


@kernel
def _reduced_matrix(mp, q, dq, coriolis, out, work):
    """`_reduce_matrix` into the (n, n) array ``out``."""
    n = int(mp[H_N])
    r = work[0:n * n]
    _reduce_matrix(mp, q, dq, r, coriolis, work)
    for i in range(n):
        for j in range(n):
            out[i, j] = r[i * n + j]


@kernel
def mass_matrix(mp, q, M, work):
    """M_r = sum_p G_p^T M_p G_p + diag(armature); writes the (n, n) array M."""
    _reduced_matrix(mp, q, q, False, M, work)


@kernel
def coriolis_matrix(mp, q, dq, C, work):
    """C_r = sum_p G_p^T C_p(q_p, G_p dq) G_p; writes the (n, n) array C."""
    _reduced_matrix(mp, q, dq, True, C, work)


@kernel
def forward_dynamics(mp, q, dq, tau, ddq, work):
    """ddq = M_r^-1 (tau - h_r): per path one set of transforms for its RNEA bias (at
    zero acceleration) and its CRBA, summed as in `mass_matrix`, solved by Cholesky."""
    n = int(mp[H_N])
    r = work[0:n * n]
    _start_matrix(mp, r, True)
    for i in range(n):
        ddq[i] = 0.0  # h_r, summed here first
    at = _first_path(mp)
    for _ in range(int(mp[H_PATHS])):
        m = int(mp[at + P_JOINTS])
        qp, dqp, vp, _, fp, w = _views(mp, at, work)
        cp = _chain_of(mp, at)
        _map(mp, at, q, qp, True)
        _map(mp, at, dq, dqp, False)
        for i in range(m):
            vp[i] = 0.0
        rbda._transforms(cp, qp, w)
        rbda._rnea(cp, dqp, vp, 1.0, fp, w)
        _add_back(mp, at, fp, ddq)
        rbda._crba(cp, w)
        _add_matrix(mp, at, w[m * rbda.WORK_JOINT_SIZE:], r)
        at = _next_path(mp, at)
    for i in range(n):
        ddq[i] = tau[i] - ddq[i]
    # Cholesky M_r = L L^T in place (lower triangle), then two triangular solves
    if not cholesky(r, n):
        for i in range(n):
            ddq[i] = math.nan  # no physical M_r: a diverged state
        return
    for i in range(n):
        s = ddq[i]
        for k in range(i):
            s -= r[i * n + k] * ddq[k]
        ddq[i] = s / r[i * n + i]
    for i in range(n - 1, -1, -1):
        s = ddq[i]
        for k in range(i + 1, n):
            s -= r[k * n + i] * ddq[k]
        ddq[i] = s / r[i * n + i]


@kernel
def kinetic_energy(mp, q, dq, work):
    """T = sum_p T_p(q_p, G_p dq) + 1/2 sum_c armature_c dq_c^2."""
    n = int(mp[H_N])
    total = 0.0
    for i in range(n):
        total += 0.5 * mp[HEADER_SIZE + i] * dq[i] * dq[i]
    at = _first_path(mp)
    for _ in range(int(mp[H_PATHS])):
        qp, dqp, _, _, _, w = _views(mp, at, work)
        _map(mp, at, q, qp, True)
        _map(mp, at, dq, dqp, False)
        total += rbda.kinetic_energy(_chain_of(mp, at), qp, dqp, w)
        at = _next_path(mp, at)
    return total


@kernel
def potential_energy(mp, q, work):
    """P = sum_p P_p(q_p)."""
    total = 0.0
    at = _first_path(mp)
    for _ in range(int(mp[H_PATHS])):
        qp, _, _, _, _, w = _views(mp, at, work)
        _map(mp, at, q, qp, True)
        total += rbda.potential_energy(_chain_of(mp, at), qp, w)
        at = _next_path(mp, at)
    return total
