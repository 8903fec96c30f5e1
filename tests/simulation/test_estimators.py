"""The velocity estimators (`smcarm.simulation.estimators`): the EKF converges on an exact
model, beats the finite difference on quantised encoders, and its equations are
filterpy's."""

from __future__ import annotations

import math

import numpy as np
import pytest

import smcarm
from smcarm import Sampled, simulate
from smcarm.simulation import estimators as est
from smcarm.simulation.sensors import Sensors

RATE = 1000.0
SC = smcarm.load_scenario("physical")


def test_ekf_converges_on_a_noise_free_model():
    """Exact model, no friction, exact angles: the velocity error, 0.8 rad/s at the start,
    goes to zero."""
    arm = smcarm.thesis.arm()
    c = smcarm.CTC(Kp=100.0, Kd=20.0)
    s = Sensors(velocity="ekf", ekf_measurement_std=1e-6)
    r = simulate(arm, c, reference=smcarm.thesis.reference(), settings=Sampled(rate=RATE, substeps=4),
                 t_final=2.0, x0=[0.0, 0.0, 0.8, -0.5], sensors=s)
    err = np.abs(r.dq_measured - r.dq).max(axis=1)
    assert err[0] == pytest.approx(0.8)
    assert err[200:].max() < 1e-6 and err[-200:].max() < 1e-7
    assert np.abs(r.q_measured - r.q)[-200:].max() < 1e-9


def _velocity_rms(r):
    return float(np.sqrt(np.mean((r.dq_measured - r.dq) ** 2)))


def test_ekf_beats_the_finite_difference_on_quantised_encoders():
    c = SC.controllers["afstsmc-retuned"]
    kw = dict(reference=SC.reference, friction=SC.friction, settings=Sampled(rate=RATE), t_final=3.0)
    diff = {fc: _velocity_rms(simulate(SC.plant, c, sensors=Sensors(encoder_counts=4096, velocity="difference",
                                                                     cutoff=fc), **kw))
            for fc in (math.inf, 100.0, 50.0, 20.0)}
    ekf = _velocity_rms(simulate(SC.plant, c, sensors=Sensors(encoder_counts=4096, velocity="ekf"), **kw))
    assert ekf < 0.5 * min(diff.values()), (ekf, diff)


def _ekf_state(ep):
    return np.zeros(est.state_size(ep))


def test_ekf_step_is_filterpys_kalman_filter_step():
    """One update and one prediction against filterpy's KalmanFilter given our F (the
    Jacobian is checked on its own below) and the continuous white-noise Q."""
    filterpy = pytest.importorskip("filterpy")
    from filterpy.common import Q_continuous_white_noise
    from filterpy.kalman import KalmanFilter
    del filterpy

    arm = smcarm.thesis.arm()
    cp = smcarm.SMC().pack(arm)
    T = 1e-3
    ekf = est.EKF(measurement_std=(2e-3, 3e-3), bandwidth=15.0, disturbance=True)
    ep = ekf.pack(2, T)
    es = _ekf_state(ep)
    n, m = 2, 6
    qh, dqh = np.empty(2), np.empty(2)
    rng = np.random.default_rng(0)
    est.start(ep, es, np.array([0.1, -0.2]))
    kf = KalmanFilter(dim_x=m, dim_z=n)
    x, P = es[1:1 + m], es[1 + m:1 + m + m * m].reshape(m, m)
    kf.x, kf.P = x.copy().reshape(m, 1), P.copy()
    kf.H = np.hstack([np.eye(n), np.zeros((n, m - n))])
    kf.R = np.diag(np.square(ekf.measurement_std))
    qa = ep[est.E_R + n:est.E_R + 2 * n]
    qd = ep[est.E_R + 2 * n:est.E_R + 3 * n]
    Q = np.zeros((m, m))
    for j in range(n):
        blk = Q_continuous_white_noise(2, T, qa[j])
        Q[np.ix_([j, n + j], [j, n + j])] = blk
        Q[2 * n + j, 2 * n + j] = qd[j] * T
    kf.Q = Q
    for _ in range(20):
        tau = rng.uniform(-30, 30, n)
        est.predict(ep, es, cp, tau)
        F = es[1 + m + m * m:1 + m + 2 * m * m].reshape(m, m)
        kf.F = F.copy()
        mean = x.copy()
        kf.predict()
        kf.x = mean.reshape(m, 1)  # the mean is carried by RK4 on the model, not by F
        np.testing.assert_allclose(P, kf.P, rtol=1e-10, atol=1e-18)
        y = x[:n] + rng.normal(0, 2e-3, n)
        est.update(ep, es, cp, y, qh, dqh)
        kf.update(y.reshape(n, 1))
        np.testing.assert_allclose(x, kf.x.ravel(), rtol=1e-9, atol=1e-13)
        np.testing.assert_allclose(P, kf.P, rtol=1e-8, atol=1e-16)
        np.testing.assert_array_equal(qh, x[:n])
        np.testing.assert_array_equal(dqh, x[n:2 * n])


@pytest.mark.parametrize("disturbance", [False, True])
def test_ekf_jacobian_is_the_model_derivative(disturbance):
    """F = I + T df/dx against central differences of Arm.forward_dynamics."""
    arm = smcarm.thesis.arm()
    cp = smcarm.SMC().pack(arm)
    T, n = 1e-3, 2
    ep = est.EKF(measurement_std=1e-3, disturbance=disturbance).pack(n, T)
    m = int(ep[est.E_M])
    es = _ekf_state(ep)
    q0, dq0, tau = np.array([0.4, -0.7]), np.array([1.1, -0.6]), np.array([12.0, -5.0])
    est.start(ep, es, q0)
    x = es[1:1 + m]
    x[n:2 * n] = dq0
    d = np.array([3.0, -2.0]) if disturbance else np.zeros(2)
    if disturbance:
        x[2 * n:] = d
    est.predict(ep, es, cp, tau)
    F = es[1 + m + m * m:1 + m + 2 * m * m].reshape(m, m)

    def acc(z):
        return arm.forward_dynamics(z[:n], z[n:2 * n], tau + (z[2 * n:] if disturbance else 0))

    z0 = np.concatenate([q0, dq0, d if disturbance else []])
    J = np.zeros((m, m))
    J[:n, n:2 * n] = np.eye(n)
    for c in range(m):
        h = 1e-6 * max(1.0, abs(z0[c]))
        e = np.zeros(m)
        e[c] = h
        J[n:2 * n, c] = (acc(z0 + e) - acc(z0 - e)) / (2 * h)
    np.testing.assert_allclose(F, np.eye(m) + T * J, rtol=0, atol=T * 1e-5 * np.abs(J).max())


def test_default_noise_comes_from_the_quantisation_step():
    s = Sensors(encoder_counts=4096, velocity="ekf", ekf_bandwidth=20.0)
    e = s.estimator(2)
    step = 2 * math.pi / 4096
    np.testing.assert_allclose(np.square(e.measurement_std), step ** 2 / 12)
    ep = e.pack(2, 1e-3)
    r, qa = ep[est.E_R:est.E_R + 2], ep[est.E_R + 2:est.E_R + 4]
    np.testing.assert_allclose(qa, r * 1e-3 * (2 * math.pi * 20.0) ** 4)
    # the steady-state filter of a double integrator then has that bandwidth: its gain
    # on the velocity equals omega^2 T for omega = (qa / (r T))^(1/4)
    omega = (qa[0] / (r[0] * 1e-3)) ** 0.25
    assert omega == pytest.approx(2 * math.pi * 20.0)


def test_estimate_command_prints_the_three_sources(tmp_path):
    import contextlib
    import io

    from smcarm.cli import main

    out, err = io.StringIO(), io.StringIO()
    md = tmp_path / "est.md"
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["estimate", "physical", "--controller", "afstsmc", "--quiet", "--markdown", str(md),
                   "--set", "simulation.preset=hardware-1k", "--set", "simulation.t_final=0.5",
                   "--set", "sensors.encoder_counts=4096", "--set", "sensors.cutoff=50"])
    assert rc == 0, err.getvalue()
    lines = [line.split() for line in out.getvalue().splitlines() if line.startswith("afstsmc")]
    assert [x[1] for x in lines] == ["exact", "difference", "ekf"]
    rms = {x[1]: float(x[-3]) for x in lines}  # joint 1's RMS velocity error
    assert rms["exact"] == 0.0 and 0 < rms["ekf"] < rms["difference"]
    assert "| afstsmc | ekf |" in md.read_text()


def test_estimate_takes_an_encoder_where_the_scenario_has_no_chain():
    """Bare `smcarm estimate physical` works (no preset has [sensors]): a 4096-count
    encoder, said in one note; a chain the user gave without an encoder is refused."""
    import contextlib
    import io

    from smcarm.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["estimate", "physical", "--controller", "smc", "--quiet", "--set",
                   "simulation.preset=hardware-1k", "--set", "simulation.t_final=0.5"])
    assert rc == 0, err.getvalue()
    assert "no encoder; estimating with 4096 counts/rev" in err.getvalue()
    assert "encoder 4096" in out.getvalue()
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        assert main(["estimate", "physical", "--quiet", "--set", "sensors.delay=1"]) == 2
    assert "sensors.encoder_counts" in err.getvalue()
