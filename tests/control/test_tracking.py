"""Every registered controller, with its default gains and every named preset, tracks
the thesis reference on the physical arm (Table 5.2) with the thesis friction
(15 dq + 6 sgn dq), sampled at 1 kHz, inside a bound stated per controller.

The bounds are derived here from the arm's own M(q) and loose theory, with the
premise |dq_i| <= V_MAX (checked on the run), so that |F_i| <= F_MAX:

* SMC, AF-SMC (K > F_MAX): V = ½ sᵀ M s (+ ½ Σ Γ |θ|², i.e. θ* = 0 whose residual is F
  itself) has dV/dt <= −Σ (K − |F_i|) |s_i| <= 0, so |s| <= (2 V(0) / λmin(M))^½ for
  all t, and e, filtered by de/dt = −c e + s from e(0) = 0, obeys |e| <= sup|s| / c.
* CTC: on an exact model ë + Kd ė + Kp e = −(M⁻¹F); the critically damped impulse
  response t e^(−ωt) is >= 0 with integral 1/Kp, so |e_i| <= transient +
  sup_q Σ_j |M⁻¹_ij| F_MAX / Kp_i.
* PD + gravity, PID: quasi-static |e_i| ≈ |d_i| / Kp_i with the unmodelled torque
  d = M ddq_d + C dq_d + F (+ G for PID without gravity compensation); the loop's
  natural frequency (Kp/λmax)^½ >= 2.8 rad/s sits above the reference's 1 rad/s, and
  a factor 2 covers the dynamic amplification and the coupling.
* ISMC (rho > sup Σ_j |M⁻¹_ij| F_MAX, checked): s(0) = 0 and ṡ = −ρ sat(s/φ) − M⁻¹F keep
  |s| <= φ sup|M⁻¹F| / ρ; ṡ = ë + Kd ė + Kp e, so e is s filtered by p / (p + ω)²
  (critically damped), whose impulse response (1 − ωt) e^(−ωt) has L1 norm 2 / (e ω):
  |e| <= transient + 2 sup|s| / (e ω).
* ST-SMC, AF-STSMC: no theoretical bound applies — the super-twisting robustness
  condition needs a Lipschitz perturbation, and Coulomb friction jumps by 12 N·m at
  each velocity reversal. For these the test states a practical requirement instead:
  after the 2 s transient the error stays below 10 % of the reference amplitude.
* NFTSMC, AG-STA: the reaching law of each holds the surface, but the error's bound
  goes through a nonlinear surface (NFTSMC) or, again, needs a Lipschitz perturbation
  (AG-STA's super-twisting); the practical requirement is tighter, 1 % of the amplitude.

Presets named after another arm (``ur5``, ``panda``: one gain per joint of that arm)
do not fit the two-link arm and are left out.

The 1 kHz zero-order hold adds an O(period) perturbation to each argument; the
theory-derived bounds carry a factor 1.5 for it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import smcarm

ARM = smcarm.thesis.arm()
FRICTION = smcarm.thesis.friction()
REF = smcarm.thesis.reference()
AMPLITUDE = np.array(REF.amplitude)          # (0.5, 0.3) rad
DQD0 = AMPLITUDE * np.array(REF.frequency)   # q_d(0) = 0, dq_d(0) = amplitude × ω
V_MAX = 0.8                                  # premise on |dq|, checked on every run
F_MAX = np.array(FRICTION.viscous) * V_MAX + np.array(FRICTION.coulomb)
ZOH = 1.5
T_TRANSIENT = 2.0

_Q2 = np.linspace(-math.pi, math.pi, 721)
_MASS = np.array([ARM.mass_matrix([0.0, a]) for a in _Q2])
LAMBDA_MIN = np.linalg.eigvalsh(_MASS)[:, 0].min()
LAMBDA_MAX = np.linalg.eigvalsh(_MASS)[:, 1].max()


def _fits_two_joints(cls, preset):
    try:
        cls.preset(preset)._gains(2)
    except ValueError:  # one number per joint of another arm
        return False
    return True


def _cases():
    out = []
    for name, cls in smcarm.CONTROLLERS.items():  # collected before any plugin loads
        out.append(pytest.param(name, None, id=f"{name}-default"))
        out += [pytest.param(name, p, id=f"{name}-{p}") for p in cls.presets
                if _fits_two_joints(cls, p)]
    return out


def _controller(name, preset):
    cls = smcarm.CONTROLLERS[name]
    return cls() if preset is None else cls.preset(preset)


def _joint(ctrl, name):
    """A per-joint gain as two numbers (a single number applies to both joints)."""
    return np.broadcast_to(np.asarray(getattr(ctrl, name), dtype=float), (2,))


def _sliding_energy_bound(ctrl):
    K = _joint(ctrl, "K")
    assert np.all(K > F_MAX), "the bound needs K > F_MAX"
    s0 = -DQD0                                # e(0) = 0, de(0) = −dq_d(0)
    V0 = 0.5 * s0 @ ARM.mass_matrix([0.0, 0.0]) @ s0
    if hasattr(ctrl, "gamma"):                # θ* = 0: ½ Σ Γ |θ0 − 0|²
        V0 += 0.5 * sum(g * ctrl.basis.size * ctrl.theta0 ** 2 for g in _joint(ctrl, "gamma"))
    s_max = math.sqrt(2 * V0 / LAMBDA_MIN)
    assert ctrl.phi == 0.0 or ctrl.phi < s_max
    return ZOH * s_max / _joint(ctrl, "c")


def _ctc_bound(ctrl):
    Kp, Kd = _joint(ctrl, "Kp"), _joint(ctrl, "Kd")
    assert np.allclose(Kd ** 2, 4 * Kp), "critically damped gains assumed"
    w = np.sqrt(Kp)
    row = np.max(np.abs(np.linalg.inv(_MASS)) @ F_MAX, axis=0)   # sup_q Σ_j |M⁻¹_ij| F_MAX
    transient = DQD0 * T_TRANSIENT * np.exp(-w * T_TRANSIENT)   # ė0 t e^(−ωt), t >= 1/ω
    return ZOH * (row / Kp) + transient


def _pid_bound(ctrl):
    Kp = np.array(ctrl.Kp)
    assert np.all(np.sqrt(Kp / LAMBDA_MAX) > 2.0 * np.max(REF.frequency))
    inertial = np.max(np.abs(_MASS), axis=0) @ (AMPLITUDE * np.array(REF.frequency) ** 2)
    m2, (l1, l2) = ARM.masses[1], ARM.lengths
    h = m2 * l1 * l2                                          # |C| coefficient bound
    coriolis = h * np.array([V_MAX * DQD0[0] + 2 * V_MAX * DQD0[1], V_MAX * DQD0[0]])
    d = inertial + coriolis + F_MAX
    if not ctrl.gravity_compensation:
        m1, g = ARM.masses[0], ARM.gravity
        d = d + np.array([(m1 + m2) * g * l1 + m2 * g * l2, m2 * g * l2])
    return 2.0 * d / Kp


def _ismc_bound(ctrl):
    Kp, Kd, rho = _joint(ctrl, "Kp"), _joint(ctrl, "Kd"), _joint(ctrl, "rho")
    assert np.allclose(Kd ** 2, 4 * Kp), "critically damped gains assumed"
    row = np.max(np.abs(np.linalg.inv(_MASS)) @ F_MAX, axis=0)   # sup_q Σ_j |M⁻¹_ij| F_MAX
    assert np.all(rho > row), "the invariance needs rho > sup |M⁻¹F|"
    w = np.sqrt(Kp)
    s_max = ctrl.phi * row / rho
    transient = DQD0 * T_TRANSIENT * np.exp(-w * T_TRANSIENT)
    return ZOH * 2 * s_max / (math.e * w) + transient


def _requirement(ctrl):
    return 0.1 * AMPLITUDE


def _tight_requirement(ctrl):
    return 0.01 * AMPLITUDE


BOUNDS = {"smc": _sliding_energy_bound, "afsmc": _sliding_energy_bound, "ctc": _ctc_bound,
          "pid": _pid_bound, "stsmc": _requirement, "afstsmc": _requirement,
          "ismc": _ismc_bound, "nftsmc": _tight_requirement, "agsta": _tight_requirement}


def test_every_built_in_controller_has_a_stated_bound():
    from smcarm.control.registry import BUILT_IN
    assert set(BOUNDS) == set(BUILT_IN)  # (plugins a test loaded may be registered too)


@pytest.mark.parametrize("name, preset", _cases())
def test_tracks_the_thesis_reference_within_its_bound(name, preset):
    ctrl = _controller(name, preset)
    bound = BOUNDS[name](ctrl)
    r = smcarm.simulate(ARM, ctrl, reference=REF, friction=FRICTION,
                        settings=smcarm.Sampled(rate=1000), t_final=10.0)
    assert r.ok, r.message
    assert np.all(np.isfinite(r.e)) and len(r.t) == 10001
    assert np.max(np.abs(r.dq)) <= V_MAX, "premise of the friction bound"
    late = r.t >= T_TRANSIENT
    err = np.max(np.abs(r.e[late]), axis=0)
    assert np.all(err <= bound), (err, bound)
    # a stated bound that a non-tracking loop would also meet proves nothing
    assert np.all(bound < AMPLITUDE), bound
