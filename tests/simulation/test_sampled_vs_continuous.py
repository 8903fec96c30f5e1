"""One controller in the two simulation modes converging to each other.

On a smooth loop the sampled-data run differs from the continuous one by the
zero-order hold, a first-order effect: the held torque lags by up to one period,
so the state difference falls like the period (the plant's RK4 substep error,
O(period⁴), is far below it). The continuous reference is at rtol 1e-10.
"""

from __future__ import annotations

import numpy as np
import pytest

import smcarm

ARM = smcarm.thesis.arm()
SMOOTH_FRICTION = smcarm.Friction(viscous=(15.0, 15.0), coulomb=(6.0, 6.0), law="tanh",
                                  epsilon=0.05)
T_FINAL = 2.0


@pytest.mark.parametrize("ctrl", [smcarm.SMC(phi=0.05), smcarm.CTC(), smcarm.AFSMC(phi=0.05),
                                  smcarm.PID(Ki=(400.0, 200.0))],
                         ids=["smc-boundary-layer", "ctc", "afsmc-boundary-layer", "pid"])
def test_sampled_converges_to_continuous_like_the_period(ctrl):
    cont = smcarm.simulate(ARM, ctrl, friction=SMOOTH_FRICTION, t_final=T_FINAL,
                           settings=smcarm.Continuous(rtol=1e-10, atol=1e-12, output_dt=0.01))
    assert cont.ok, cont.message
    rates = np.array([100, 1000, 10000])
    errors = []
    for rate in rates:
        r = smcarm.simulate(ARM, ctrl, friction=SMOOTH_FRICTION, t_final=T_FINAL,
                            settings=smcarm.Sampled(rate=rate, output_every=int(rate // 100)))
        assert r.ok
        np.testing.assert_allclose(r.t, cont.t, rtol=0, atol=1e-12)
        # every state component relative to its own range on the continuous run (the
        # adaptive weights reach O(100) N·m while q stays within 0.5 rad)
        ours = np.c_[r.q, r.dq, r.controller_state]
        ref = np.c_[cont.q, cont.dq, cont.controller_state]
        scale = np.max(np.abs(ref), axis=0)
        errors.append(np.max(np.abs(ours - ref) / scale))
    errors = np.array(errors)
    order = np.log(errors[:-1] / errors[1:]) / np.log(rates[1:] / rates[:-1])
    assert np.all((0.8 < order) & (order < 1.25)), (errors, order)
    # first order all the way: error × rate (the hold's error constant) stays put
    constant = errors * rates
    assert constant.max() < 1.5 * constant.min(), constant
