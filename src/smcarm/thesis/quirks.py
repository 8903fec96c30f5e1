"""The published appendix code's coding errors (docs/thesis.md#errors-in-the-code,
quirks 1-3 and 6), as thesis variants of the four laws.

Each of `CodeSMC`, `CodeSTSMC`, `CodeAFSMC`, `CodeAFSTSMC` is its law's subclass with
one field more, ``quirks`` (keys of `QUIRKS`; two-link planar arms only), and its own
compiled step (``law``, written against the core's building blocks): the law's step
with the code's errors where ``quirks`` asks for them, and with none the law's own
arithmetic, to the bit. The quirks travel as a bit set in the first gain entry
(``cp[gains_at(cp)]``, `BITS_ENTRIES`), the law's gains after it at the offsets its
class declares. The core's kernels know none of this.

They register as variants of their laws (`smcarm.control.registry.register_variant`)
when this module is imported, which `smcarm.plugins` does the first time a controller
name is looked up (the package root names this module in ``_CONTROLLER_LAYERS``): a
scenario's ``[controllers.smc]`` that sets ``quirks = [...]`` (the thesis-code preset)
then builds `CodeSMC`, in every command and on every worker. In Python,
`with_quirks(controller, quirks)` gives the variant of a thesis controller.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import ClassVar

from smcarm import _checks as v
from smcarm._jit import kernel
from smcarm.control import afsmc, afstsmc, registry, smc, stsmc
from smcarm.control.afsmc import AFSMC
from smcarm.control.afstsmc import AFSTSMC
from smcarm.control.base import gains_at, model_of
from smcarm.control.fuzzy import FUZZY_HEAD, adapt, compensate_and_adapt, compensation
from smcarm.control.gains import offset
from smcarm.control.smc import SMC
from smcarm.control.stsmc import STSMC, twisting
from smcarm.control.surface import equivalent_control, reference_terms, sat, sgn, sqrt_sgn
from smcarm.model import two_link
from smcarm.model.arm_dynamics import HEAD as ARM_HEAD

#: The published S-functions' coding errors a thesis law can reproduce, and their bits.
QUIRKS = {
    # 1: the adaptive law takes memberships from q1 and dq1, and e2 = dq1 - qd2
    "adaptive-inputs": 1,
    # 2: the adaptive law uses de = qd - dqd instead of dq - dqd
    "adaptive-error-rate": 2,
    # 3: the equivalent control builds C21 = h q1 instead of h dq1
    "coriolis-c21": 4,
    # 6: the super-twisting sqrt term of joint 2 is lost to MATLAB broadcasting
    "twisting-joint2": 8,
}
ADAPTIVE_INPUTS = QUIRKS["adaptive-inputs"]
ADAPTIVE_DE = QUIRKS["adaptive-error-rate"]
C21 = QUIRKS["coriolis-c21"]
TWISTING_J2 = QUIRKS["twisting-joint2"]


# -- the code's versions of the laws' building blocks -------------------------------------

@kernel
def code_equivalent_control(cp, c_at, bits, q, dq, ref, u, s, w):
    """`smcarm.control.surface.equivalent_control`, with the code's C21 = h q1 (instead
    of h dq1) on the two-link arm where ``bits`` has quirk 3."""
    if not bits & C21:
        equivalent_control(cp, c_at, q, dq, ref, u, s, w)
        return
    n = q.shape[0]
    dqr = w[:n]
    ddqr = w[n:2 * n]
    reference_terms(cp, c_at, q, dq, ref, dqr, ddqr, s)
    m11, m12, m22, h, g1, g2 = two_link.terms(model_of(cp)[ARM_HEAD:], q[0], q[1])
    k1, k2 = two_link.coriolis_product(h, dq[0], dq[1], dqr[0], dqr[1])
    k2 = h * q[0] * dqr[0]
    u[0] = m11 * ddqr[0] + m12 * ddqr[1] + k1 + g1
    u[1] = m12 * ddqr[0] + m22 * ddqr[1] + k2 + g2


@kernel
def code_twisting(cp, k_at, int_at, bits, s, z, dz, tau):
    """`smcarm.control.stsmc.twisting`, without joint 2's square-root term where
    ``bits`` has quirk 6 (the code's MATLAB broadcasting loses it)."""
    if not bits & TWISTING_J2:
        twisting(cp, k_at, int_at, s, z, dz, tau)
        return
    n = s.shape[0]
    for j in range(n):
        w = z[j] if j == 1 else -cp[k_at + j] * sqrt_sgn(s[j]) + z[j]
        tau[j] = tau[j] + w
        dz[j] = -cp[int_at + j] * sgn(s[j])


@kernel
def adaptive_law_inputs(c1, c2, q, dq, ref, bits):
    """(s1, s2, x1, x2) that drive the published code's adaptive law on the two-link
    arm: with quirk 1, memberships on (q1, dq1) and e2 = dq1 - qd2; with quirk 2,
    de = qd - dqd. Without either this is the correct law: s from dq - dqd,
    memberships on (dq1, dq2)."""
    n = 2
    qd1, qd2, dqd1, dqd2 = ref[0], ref[1], ref[n], ref[n + 1]
    q1, q2, dq1, dq2 = q[0], q[1], dq[0], dq[1]
    x1, x2, p2 = dq1, dq2, q2
    if bits & ADAPTIVE_INPUTS:
        x1, x2, p2 = q1, dq1, dq1
    de1, de2 = dq1 - dqd1, dq2 - dqd2
    if bits & ADAPTIVE_DE:
        de1, de2 = qd1 - dqd1, qd2 - dqd2
    return de1 + c1 * (q1 - qd1), de2 + c2 * (p2 - qd2), x1, x2


@kernel
def code_fuzzy_terms(cp, c_at, fz_at, bits, q, dq, ref, s, theta, dtheta, f):
    """F̂ into f and dθ/dt into dtheta (fuzzy block at cp[fz_at:], slopes at
    cp[c_at:]): the adaptive law on (s, dq), or, with quirks 1 or 2, on the inputs the
    code builds (`adaptive_law_inputs`) -- memberships then computed twice."""
    if not bits & (ADAPTIVE_INPUTS | ADAPTIVE_DE):
        compensate_and_adapt(cp, fz_at, theta, dq, s, dtheta, f)
        return
    s1, s2, x1, x2 = adaptive_law_inputs(cp[c_at], cp[c_at + 1], q, dq, ref, bits)
    nb = int(cp[fz_at])
    width, eps, co = cp[fz_at + 1], cp[fz_at + 2], fz_at + FUZZY_HEAD + 2
    adapt(cp, co, nb, width, eps, cp[fz_at + FUZZY_HEAD], s1, x1, dtheta, 0)
    adapt(cp, co, nb, width, eps, cp[fz_at + FUZZY_HEAD + 1], s2, x2, dtheta, nb)
    compensation(cp, fz_at, theta, dq, f)


# -- the variants' steps: the laws' steps (smcarm.control.smc, ...) with the code's blocks --
#: The entries before the law's own gains in a variant's pack: the quirk bits (one
#: number); the law's gains follow at the offsets its class declares.
BITS_ENTRIES = 1


def smc_code_step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    bits = int(cp[gains_at(cp)])
    g = gains_at(cp) + BITS_ENTRIES
    tau, s = u[:n], u[2 * n:]
    code_equivalent_control(cp, g + offset(smc.C_AT, n), bits, q, dq, ref, tau, s, w)
    phi = cp[g + offset(smc.PHI_AT, n)]
    k = g + offset(smc.K_AT, n)
    for j in range(n):
        tau[j] = tau[j] - cp[k + j] * sat(s[j], phi)
        u[n + j] = 0.0


def stsmc_code_step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    bits = int(cp[gains_at(cp)])
    g = gains_at(cp) + BITS_ENTRIES
    tau, s = u[:n], u[2 * n:]
    code_equivalent_control(cp, g + offset(stsmc.C_AT, n), bits, q, dq, ref, tau, s, w)
    code_twisting(cp, g + offset(stsmc.K_SQRT_AT, n), g + offset(stsmc.K_INT_AT, n), bits, s,
                  z, dz, tau)
    for j in range(n):
        u[n + j] = 0.0


def afsmc_code_step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    bits = int(cp[gains_at(cp)])
    g = gains_at(cp) + BITS_ENTRIES
    tau, f, s = u[:n], u[n:2 * n], u[2 * n:]
    c = g + offset(afsmc.C_AT, n)
    code_equivalent_control(cp, c, bits, q, dq, ref, tau, s, w)
    code_fuzzy_terms(cp, c, g + offset(afsmc.FUZZY_AT, n), bits, q, dq, ref, s, z, dz, f)
    phi = cp[g + offset(afsmc.PHI_AT, n)]
    k = g + offset(afsmc.K_AT, n)
    for j in range(n):
        tau[j] = tau[j] + f[j] - cp[k + j] * sat(s[j], phi)


def afstsmc_code_step(cp, t, q, dq, ref, z, dz, u, w):
    n = q.shape[0]
    bits = int(cp[gains_at(cp)])
    g = gains_at(cp) + BITS_ENTRIES
    tau, f, s = u[:n], u[n:2 * n], u[2 * n:]
    c = g + offset(afstsmc.C_AT, n)
    code_equivalent_control(cp, c, bits, q, dq, ref, tau, s, w)
    code_twisting(cp, g + offset(afstsmc.K_SQRT_AT, n), g + offset(afstsmc.K_INT_AT, n), bits,
                  s, z[:n], dz[:n], tau)
    code_fuzzy_terms(cp, c, g + offset(afstsmc.FUZZY_AT, n), bits, q, dq, ref, s, z[n:],
                     dz[n:], f)
    for j in range(n):
        tau[j] = tau[j] + f[j]


# -- the variants ---------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class Quirks:
    """The field a thesis variant adds to its law: ``quirks``, the appendix-code errors
    to reproduce (keys of `QUIRKS`; two-link planar arms only; empty for correct code)."""

    quirks: tuple[str, ...] = field(default=(), metadata={"choices": tuple(QUIRKS)})

    def __post_init__(self):
        super().__post_init__()
        quirks = tuple(self.quirks)
        for name in quirks:
            v.choice("quirks", name, tuple(QUIRKS))
        object.__setattr__(self, "quirks", quirks)

    @property
    def bits(self) -> int:
        return sum(QUIRKS[name] for name in set(self.quirks))

    def _gains(self, n):
        return [float(self.bits), *super()._gains(n)]

    def pack(self, plant, **kwargs):
        model = self.model if self.model is not None else plant
        if self.quirks and not model.is_two_link_planar:
            raise ValueError(f"quirks reproduce the thesis code on the two-link planar arm; "
                             f"this arm has {plant.n_joints} joints: remove quirks")
        return super().pack(plant, **kwargs)


@dataclass(frozen=True, kw_only=True)
class CodeSMC(Quirks, SMC):
    """`SMC` with the appendix code's errors (`Quirks`)."""

    law: ClassVar = smc_code_step


@dataclass(frozen=True, kw_only=True)
class CodeSTSMC(Quirks, STSMC):
    """`STSMC` with the appendix code's errors (`Quirks`)."""

    law: ClassVar = stsmc_code_step


@dataclass(frozen=True, kw_only=True)
class CodeAFSMC(Quirks, AFSMC):
    """`AFSMC` with the appendix code's errors (`Quirks`)."""

    law: ClassVar = afsmc_code_step


@dataclass(frozen=True, kw_only=True)
class CodeAFSTSMC(Quirks, AFSTSMC):
    """`AFSTSMC` with the appendix code's errors (`Quirks`)."""

    law: ClassVar = afstsmc_code_step


#: Law class → its thesis variant.
CODE_VARIANTS = {SMC: CodeSMC, STSMC: CodeSTSMC, AFSMC: CodeAFSMC, AFSTSMC: CodeAFSTSMC}


def with_quirks(controller, quirks) -> Quirks:
    """``controller`` (one of the thesis's four laws, or a variant of one) with the
    appendix-code errors ``quirks`` (keys of `QUIRKS`): its thesis variant, the gains
    kept."""
    law = next((base for base, code in CODE_VARIANTS.items()
                if type(controller) in (base, code)), None)
    if law is None:
        raise ValueError(f"quirks: the {controller.name} controller has no thesis variant; "
                         f"quirks are the code of the thesis's four laws "
                         f"({', '.join(b.name for b in CODE_VARIANTS)})")
    gains = {f.name: getattr(controller, f.name) for f in dataclasses.fields(law) if f.init}
    return CODE_VARIANTS[law](**gains, quirks=tuple(quirks))


for _variant in CODE_VARIANTS.values():
    registry.register_variant(_variant, source="smcarm.thesis.quirks")
