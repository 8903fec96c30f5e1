"""The measurement chain of a sampled-data loop: what the controller sees and when its
torque arrives (the scenario's ``[sensors]`` table; every piece off by default).

* **Encoder quantisation**: the measured angle is the nearest count,
  q_m = Δ round(q / Δ) with Δ = 2π / counts on the joint side, or
  Δ = 2π / (counts N) for an encoder on the motor behind a gear of ratio N (a
  count of the motor shaft is 1/N of a joint count). The error is at most Δ/2.
* **Velocity**: the exact dq (``"exact"``, plus the measurement noise as before),
  a filtered finite difference of the measured angles (``"difference"``, first-order
  low-pass at ``cutoff``), or an extended Kalman filter on the controller's model
  (``"ekf"``); both estimators are `smcarm.simulation.estimators`, the kernels the
  deployable controller runs too.
* **Computation delay**: the torque computed at sample k is applied from sample
  k + ``delay`` on (zero torque before the first one arrives); the EKF is told the
  torque actually applied.
* **Sample-time jitter**: sample k is taken at k T + δ_k, δ_k uniform in
  [−``jitter``, ``jitter``] (bounded below T/2, so samples keep their order; δ = 0 at
  the first and the last sample), drawn from its own seeded counter-based generator
  (so jitter does not change the noise draws). The plant is integrated from sample
  to sample; the controller evaluates the reference at the true sample time and
  advances its own state by the nominal period, as a fixed-rate implementation does.
  Rows are recorded at the true sample times.

Order at each sample: true state → measurement noise → quantiser → estimator →
controller → delay line → estimator prediction with the applied torque.

The compiled pieces take the measurement pack (`measurement_pack`: `MeasurementNoise.pack`
followed by `Sensors.pack`, laid out by `NOISE_PACK` and `CHAIN`) and a state of
`work_size_k` entries; `smcarm.simulation.sample.sample` runs them at each sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smcarm import _checks as v
from smcarm._jit import kernel
from smcarm.simulation import estimators as est
from smcarm._packing import block, total
from smcarm.simulation.settings import NOISE_PACK

VELOCITY = ("exact", "difference", "ekf")
SIDES = ("joint", "motor")

#: The measurement pack: the noise's entries (`NOISE_PACK`), then the chain's head
#: (`CHAIN`), then the quantisation step of each joint (n) and the estimator's pack
#: (`estimator_size` entries); the head and what follows are absent when the chain is off.
CHAIN = ("active", "n", "delay", "jitter", "seed", "estimator_size")
Q_STD, DQ_STD, NOISE_SEED = (NOISE_PACK.index(name) for name in ("q_std", "dq_std", "seed"))
ACTIVE, N, DELAY, JITTER, SEED, EST_SIZE = range(len(NOISE_PACK), len(NOISE_PACK) + len(CHAIN))
STEPS = len(NOISE_PACK) + len(CHAIN)
#: The chain's state, in order (sizes in `_state_sizes`): the delay line (``delay``
#: torques of n), the slot of the line that comes out next (1), the quantised angles
#: (n), the estimator's state (`estimators.state_size_k`).
CHAIN_STATE = ("line", "slot", "measured", "estimator")
C_LINE, C_SLOT, C_MEASURED, C_ESTIMATOR = range(len(CHAIN_STATE))


@dataclass(frozen=True, kw_only=True)
class Sensors:
    """The measurement chain (module docstring). Per-joint fields take one number for
    every joint or one per joint.

    Parameters
    ----------
    encoder_counts : counts per revolution, >= 0 (0: exact angles)
    encoder_side : "joint" or "motor" (then a joint count is 1/gear_ratio of a motor count's angle)
    gear_ratio : motor turns per joint turn, > 0 (motor-side encoder only)
    velocity : "exact", "difference" or "ekf"
    cutoff : Hz, > 0, the difference's first-order filter (inf: none)
    delay : whole samples, >= 0
    jitter : s, >= 0, bound of the sample-time deviation (< half a period)
    seed : the jitter's seed
    ekf_bandwidth : Hz, sets the EKF's acceleration noise (`smcarm.simulation.estimators.EKF`)
    ekf_disturbance : estimate a lumped disturbance torque too
    ekf_measurement_std : rad, the EKF's σ_y; default Δ/√12 from the encoder, else the
        measurement noise's q_std
    """

    encoder_counts: float | tuple[float, ...] = v.per_joint_field(0.0)
    encoder_side: str = "joint"
    gear_ratio: float | tuple[float, ...] = v.per_joint_field(1.0)
    velocity: str = "exact"
    cutoff: float = math.inf
    delay: int = 0
    jitter: float = 0.0
    seed: int = 0
    ekf_bandwidth: float = 20.0
    ekf_disturbance: bool = False
    ekf_measurement_std: float | tuple[float, ...] | None = v.per_joint_field(None)

    def __post_init__(self):
        object.__setattr__(self, "encoder_counts",
                           v.per_joint("encoder_counts", self.encoder_counts, v.nonnegative))
        v.choice("encoder_side", self.encoder_side, SIDES)
        object.__setattr__(self, "gear_ratio", v.per_joint("gear_ratio", self.gear_ratio, v.positive))
        v.choice("velocity", self.velocity, VELOCITY)
        est.Difference(cutoff=self.cutoff)  # checks cutoff
        object.__setattr__(self, "cutoff", float(self.cutoff))
        v.integer("delay", self.delay)
        object.__setattr__(self, "jitter", v.nonnegative("jitter", self.jitter))
        v.integer("seed", self.seed)
        object.__setattr__(self, "ekf_bandwidth", v.positive("ekf_bandwidth", self.ekf_bandwidth))
        if not isinstance(self.ekf_disturbance, bool):
            raise ValueError(f"ekf_disturbance must be true or false, got {self.ekf_disturbance!r}")
        if self.ekf_measurement_std is not None:
            object.__setattr__(self, "ekf_measurement_std",
                               v.per_joint("ekf_measurement_std", self.ekf_measurement_std, v.positive))

    @property
    def quantised(self) -> bool:
        return bool(np.any(np.asarray(self.encoder_counts) > 0))

    @property
    def active(self) -> bool:
        return (self.quantised or self.velocity != "exact" or self.delay > 0 or self.jitter > 0)

    def steps(self, n: int) -> np.ndarray:
        """The quantisation step Δ per joint, rad (0 where the angle is exact)."""
        counts = np.array(v.broadcast("encoder_counts", self.encoder_counts, n))
        gear = (np.array(v.broadcast("gear_ratio", self.gear_ratio, n)) if self.encoder_side == "motor"
                else np.ones(n))
        with np.errstate(divide="ignore"):
            return np.where(counts > 0, 2.0 * math.pi / (counts * gear), 0.0)

    def estimator(self, n: int, q_std: float = 0.0):
        """The velocity estimator this chain runs (None for exact velocities)."""
        if self.velocity == "exact":
            return None
        if self.velocity == "difference":
            return est.Difference(cutoff=self.cutoff)
        sigma = self.ekf_measurement_std
        if sigma is None:
            steps = self.steps(n)
            if np.all(steps > 0):
                sigma = tuple(np.sqrt(steps ** 2 / 12.0 + q_std ** 2))
            elif q_std > 0:
                sigma = q_std
            else:
                raise ValueError("ekf_measurement_std is needed for velocity = \"ekf\" without an "
                                 "encoder on every joint or measurement noise (it sets the EKF's R)")
        return est.EKF(measurement_std=sigma, bandwidth=self.ekf_bandwidth,
                       disturbance=self.ekf_disturbance)

    def check(self, period: float) -> None:
        """What needs the controller period: the jitter bound."""
        if not self.jitter < 0.5 * period:
            raise ValueError(f"jitter must be below half the controller period ({v.number(0.5 * period)} s), "
                             f"got {v.number(self.jitter)}")

    def pack(self, n: int, period: float, q_std: float = 0.0) -> np.ndarray:
        """The entries after `MeasurementNoise.pack` (empty when nothing is on)."""
        if not self.active:
            return np.empty(0)
        self.check(period)
        e = self.estimator(n, q_std)
        ep = e.pack(n, period) if e is not None else np.empty(0)
        return chain_pack(n, self.steps(n), ep, delay=self.delay, jitter=self.jitter,
                          seed=self.seed)


def chain_pack(n: int, steps, ep: np.ndarray, *, delay: int = 0, jitter: float = 0.0,
               seed: int = 0) -> np.ndarray:
    """The chain's part of the measurement pack (`CHAIN`, the steps, the estimator's
    pack ``ep``)."""
    head = dict(active=1.0, n=n, delay=delay, jitter=jitter, seed=seed, estimator_size=ep.size)
    return np.concatenate([[float(head[name]) for name in CHAIN], steps, ep])


def measurement_pack(noise, sensors: Sensors | None, n: int, period: float) -> np.ndarray:
    """The measurement pack of a run: ``noise`` (a `MeasurementNoise`), then the chain
    ``sensors`` (None: off)."""
    chain = sensors.pack(n, period, noise.q_std) if sensors is not None else np.empty(0)
    return np.concatenate([noise.pack(), chain])


# -- kernels ----------------------------------------------------------------------------


@kernel(inline="always")
def active(mp):
    return mp.shape[0] > ACTIVE and mp[ACTIVE] != 0.0


@kernel(inline="always")
def noisy(mp):
    return mp[Q_STD] > 0.0 or mp[DQ_STD] > 0.0


@kernel(inline="always")
def estimates(mp):
    """Whether the chain estimates the velocities (the measured dq is then unused)."""
    return active(mp) and mp[EST_SIZE] > 0.0


@kernel(inline="always")
def _estimator_pack(mp):
    """The estimator's pack: after the head and the n quantisation steps."""
    e0 = STEPS + int(mp[N])
    return mp[e0:e0 + int(mp[EST_SIZE])]


@kernel(inline="always")
def _state_sizes(mp):
    """The size of each `CHAIN_STATE` block."""
    n = int(mp[N])
    ep = _estimator_pack(mp)
    return (int(mp[DELAY]) * n, 1, n, est.state_size_k(ep) if ep.shape[0] > 0 else 0)


@kernel
def work_size_k(mp):
    """State entries the chain needs (0 when inactive): `CHAIN_STATE`."""
    if not active(mp):
        return 0
    return total(_state_sizes(mp))


@kernel(inline="always")
def _views(mp, sw):
    """n, the delay, then the views of `CHAIN_STATE`, in its order."""
    s = _state_sizes(mp)
    return (int(mp[N]), int(mp[DELAY]), block(sw, s, C_LINE), block(sw, s, C_SLOT),
            block(sw, s, C_MEASURED), block(sw, s, C_ESTIMATOR))


@kernel
def start(mp, sw, q0):
    """Reset the chain's state; its estimator starts from the angles ``q0`` (n), or,
    when ``q0`` is empty, from the first measurement."""
    n, d, line, slot, y, es = _views(mp, sw)
    for i in range(sw.shape[0]):
        sw[i] = 0.0
    ep = _estimator_pack(mp)
    if ep.shape[0] > 0:
        est.start(ep, es, q0)


@kernel
def _mix(x):
    """splitmix64's finaliser: a well-spread 64-bit hash of x (uint64)."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@kernel
def sample_time(mp, k, samples, period):
    """The true time of sample k: k T + δ_k, δ_k uniform in [−jitter, jitter], δ = 0 at
    the first and last sample; δ_k a hash of (seed, k), so any sample's time can be
    computed again."""
    t = k * period
    bound = mp[JITTER]
    if bound == 0.0 or k == 0 or k == samples:
        return t
    h = _mix(np.uint64(int(mp[SEED])) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(k))
    u = float(h >> np.uint64(11)) * (1.0 / 9007199254740992.0)  # [0, 1), 53 bits
    return t + bound * (2.0 * u - 1.0)


@kernel
def quantise(step, x):
    """x to the nearest multiple of ``step`` (halves up); x itself for step 0."""
    if step <= 0.0:
        return x
    return step * math.floor(x / step + 0.5)


@kernel
def measure(mp, sw, cp, mq, mdq):
    """In place: the measured angles ``mq`` quantised, and with an estimator the
    estimate (q̂, dq̂) into ``mq``, ``mdq``."""
    n, d, line, slot, y, es = _views(mp, sw)
    for j in range(n):
        y[j] = quantise(mp[STEPS + j], mq[j])
        mq[j] = y[j]
    ep = _estimator_pack(mp)
    if ep.shape[0] > 0:
        est.update(ep, es, cp, y, mq, mdq)


@kernel
def actuate(mp, sw, cp, u):
    """The delay line on the torque u[0:n] (in place: the applied torque comes out),
    then the estimator's prediction under it."""
    n, d, line, slot, y, es = _views(mp, sw)
    if d > 0:
        at = int(slot[0]) * n
        for j in range(n):
            applied = line[at + j]
            line[at + j] = u[j]
            u[j] = applied
        slot[0] = (slot[0] + 1.0) % d
    ep = _estimator_pack(mp)
    if ep.shape[0] > 0:
        est.predict(ep, es, cp, u[0:n])


@kernel
def record(row, at, mq, mdq):
    """The measured (estimated) q, dq the controller used, into row[at:at + 2n]."""
    n = mq.shape[0]
    for j in range(n):
        row[at + j] = mq[j]
        row[at + n + j] = mdq[j]
