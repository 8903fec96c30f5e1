"""Performance indices (smcarm.metrics, Result.metric) against analytic truth.

The sampled-signal functions are checked on signals whose integrals are known in
closed form (trapezoid exact where the integrand is piecewise linear, within its
error bound h² (b − a) max|f''| / 12 elsewhere, converging like h²). The
solver-carried ("dense") indices are checked on a closed loop whose error is known in
closed form: computed torque on an exact model gives ë + Kd ė + Kp e = 0 per joint.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import smcarm
from smcarm import metrics as mx

# -- integral indices on sampled signals ----------------------------------------------------


def test_trapezoid_is_exact_for_constant_error():
    """e = c: |e|, t|e|, e², t e² are all at most linear in t, so the rule is exact."""
    t = np.sort(np.r_[0.0, np.random.default_rng(1).uniform(0, 3, 17), 3.0])
    c = -0.7
    got = mx.integral_indices(t, np.full_like(t, c))
    T = 3.0
    assert got["IAE"] == pytest.approx(abs(c) * T, rel=1e-14)
    assert got["ITAE"] == pytest.approx(abs(c) * T ** 2 / 2, rel=1e-14)
    assert got["ISE"] == pytest.approx(c * c * T, rel=1e-14)
    assert got["ITSE"] == pytest.approx(c * c * T ** 2 / 2, rel=1e-14)


def test_iae_is_exact_for_piecewise_linear_error_with_zero_crossings_on_the_grid():
    # a sawtooth with nodes at its kinks and zero crossings, on a non-uniform grid
    knots_t = np.array([0.0, 0.3, 0.5, 1.1, 1.4, 2.0, 2.2])
    knots_e = np.array([0.4, 0.0, -0.6, 0.0, 0.9, 0.0, -0.2])
    exact = sum(0.5 * (abs(a) + abs(b)) * (t1 - t0)  # same-sign segments: area of a trapezoid
                for (t0, t1), (a, b) in zip(zip(knots_t, knots_t[1:]), zip(knots_e, knots_e[1:])))
    fine_t = np.unique(np.r_[knots_t, np.linspace(0, 2.2, 13)])
    fine_e = np.interp(fine_t, knots_t, knots_e)
    assert mx.integral_indices(knots_t, knots_e)["IAE"] == pytest.approx(exact, rel=1e-14)
    assert mx.integral_indices(fine_t, fine_e)["IAE"] == pytest.approx(exact, rel=1e-14)


T_SIN = 3.0  # sin t keeps one sign on [0, 3] (3 < π), so |e| is smooth there


def _sin_exact(T):
    return {"IAE": 1 - math.cos(T),
            "ITAE": math.sin(T) - T * math.cos(T),
            "ISE": T / 2 - math.sin(2 * T) / 4,
            "ITSE": T * T / 4 - T * math.sin(2 * T) / 4 - math.cos(2 * T) / 8 + 1 / 8}


# max |f''| on [0, T] of sin t, t sin t, sin² t, t sin² t
_SIN_F2 = {"IAE": 1.0, "ITAE": 2.0 + T_SIN, "ISE": 2.0, "ITSE": 2.0 + 2.0 * T_SIN}


def test_closed_forms_used_below_are_right():
    from scipy.integrate import quad
    f = {"IAE": lambda t: abs(math.sin(t)), "ITAE": lambda t: t * abs(math.sin(t)),
         "ISE": lambda t: math.sin(t) ** 2, "ITSE": lambda t: t * math.sin(t) ** 2}
    for k, v in _sin_exact(T_SIN).items():
        assert quad(f[k], 0, T_SIN, epsabs=1e-14)[0] == pytest.approx(v, rel=1e-12)


@pytest.mark.parametrize("n", [31, 301])
def test_indices_of_sin_within_the_trapezoid_error_bound(n):
    t = np.linspace(0, T_SIN, n)
    h = t[1] - t[0]
    got = mx.integral_indices(t, np.sin(t))
    for k, exact in _sin_exact(T_SIN).items():
        assert abs(got[k] - exact) <= T_SIN * h * h * _SIN_F2[k] / 12, k


def test_indices_of_sin_converge_like_h_squared():
    """The rule is second order (not a first-order rectangle rule): halving h quarters
    the error of every index."""
    def at(n):
        t = np.linspace(0, T_SIN, n)
        return mx.integral_indices(t, np.sin(t))

    coarse, fine = at(31), at(61)
    for k, exact in _sin_exact(T_SIN).items():
        ratio = (coarse[k] - exact) / (fine[k] - exact)
        assert 3.8 < ratio < 4.2, (k, ratio)


def test_negative_error_gives_the_same_absolute_indices():
    t = np.linspace(0, 2, 201)
    e = np.sin(3 * t) * np.exp(-t)
    a, b = mx.integral_indices(t, e), mx.integral_indices(t, -e)
    assert a == b


# -- total variation, rms, max, reaching time, grids ---------------------------------------

def test_total_variation_analytic_cases():
    # monotone: |last − first|
    assert mx.total_variation(np.linspace(-2.0, 5.0, 41)) == pytest.approx(7.0, rel=1e-14)
    # bang-bang ±K with N samples: 2K per switch, N − 1 switches
    K, N = 20.0, 101
    u = K * (-1.0) ** np.arange(N)
    assert mx.total_variation(u) == pytest.approx(2 * K * (N - 1), rel=1e-14)
    # sin over n whole periods sampled at its extrema (and in between): TV = 4 n
    t = np.linspace(0, 6 * np.pi, 6 * 4 * 25 + 1)  # multiples of π/2 lie on the grid
    assert mx.total_variation(np.sin(t)) == pytest.approx(12.0, rel=1e-12)
    assert mx.total_variation([3.0]) == 0.0


def test_rms_of_sampled_sine_over_whole_periods():
    for n in (3, 7, 1000):
        t = 2 * np.pi * np.arange(n) / n  # whole period, end point excluded
        assert mx.rms(2.5 * np.sin(t + 0.3)) == pytest.approx(2.5 / math.sqrt(2), rel=1e-12)
    assert mx.rms([-3.0, 3.0, -3.0]) == pytest.approx(3.0)


def test_max_abs_after():
    t = np.linspace(0, 10, 1001)
    e = np.exp(-t) * np.cos(5 * t)
    assert mx.max_abs_after(t, e, 0.0) == pytest.approx(1.0)
    later = mx.max_abs_after(t, e, 2.0)
    assert later <= math.exp(-2.0) and later == np.max(np.abs(e[t >= 2.0]))
    assert math.isnan(mx.max_abs_after(t, e, 11.0))


def test_reaching_time_of_an_exponential_and_of_a_late_excursion():
    t = np.linspace(0, 10, 10001)
    s = -0.5 * np.exp(-t)
    thr = 0.01
    want = math.log(0.5 / thr)  # |s| = thr
    got = mx.reaching_time(t, s, thr)
    assert want <= got < want + 1e-3 + 1e-12
    # a later excursion above the threshold moves the reaching time past it
    s2 = s.copy()
    s2[(t > 6) & (t < 6.5)] = 0.02
    assert mx.reaching_time(t, s2, thr) == pytest.approx(t[np.nonzero(t >= 6.5)[0][0]])
    # never settles (above at the last sample): nan; always below: the first time
    s3 = s.copy()
    s3[-1] = 1.0
    assert math.isnan(mx.reaching_time(t, s3, thr))
    assert mx.reaching_time(t + 2.0, 1e-3 * np.ones_like(t), thr) == 2.0


@given(dt=st.sampled_from([0.05, 0.1, 0.25]), step=st.sampled_from([1e-3, 5e-3, 0.01, 0.025]),
       T=st.floats(1.0, 12.0))
@settings(max_examples=40, deadline=None)
def test_grid_indices_pick_the_grid_samples(dt, step, T):
    n = int(round(T / step))
    t = np.linspace(0, n * step, n + 1)
    idx = mx.grid_indices(t, dt)
    want = np.arange(int(math.floor(t[-1] / dt + 1e-9)) + 1) * dt
    np.testing.assert_allclose(t[idx], want, rtol=0, atol=1e-9 * max(1.0, t[-1]))
    assert np.all(np.diff(idx) > 0)


def test_grid_indices_refuse_a_grid_that_is_not_in_the_output():
    t = np.linspace(0, 3, 101)  # spacing 0.03
    with pytest.raises(ValueError, match="0.05"):
        mx.grid_indices(t, 0.05)


# -- solver-carried ("dense") indices on a closed loop with a known error ------------------

OMEGA = 10.0  # CTC default: Kp = ω², Kd = 2ω (critical damping)
E0 = np.array([0.1, -0.05])


def _moment(n, a, T):
    """∫_0^T t^n e^(−a t) dt in closed form."""
    return (math.factorial(n) / a ** (n + 1)
            * (1 - math.exp(-a * T) * sum((a * T) ** k / math.factorial(k) for k in range(n + 1))))


def _ctc_exact(e0, T):
    """e(t) = e0 (1 + ω t) e^(−ω t): ė(0) = 0, no sign change, so |e| = |e0| (1 + ω t) e^(−ω t)."""
    a, w = abs(e0), OMEGA
    return {"IAE": a * (_moment(0, w, T) + w * _moment(1, w, T)),
            "ITAE": a * (_moment(1, w, T) + w * _moment(2, w, T)),
            "ISE": a * a * (_moment(0, 2 * w, T) + 2 * w * _moment(1, 2 * w, T)
                            + w * w * _moment(2, 2 * w, T)),
            "ITSE": a * a * (_moment(1, 2 * w, T) + 2 * w * _moment(2, 2 * w, T)
                             + w * w * _moment(3, 2 * w, T))}


RTOL = 1e-10


@pytest.fixture(scope="module")
def ctc_run(thesis_arm):
    ctc = smcarm.CTC()
    assert ctc.Kp == OMEGA ** 2 and ctc.Kd == 2 * OMEGA
    # start on the reference velocity (ė(0) = 0) with a position error
    x0 = np.r_[E0, 0.5, 0.3]
    return smcarm.simulate(thesis_arm, ctc, x0=x0, t_final=2.0,
                           settings=smcarm.Continuous(rtol=RTOL, atol=RTOL * 1e-2))


def test_ctc_error_is_the_closed_form(ctc_run):
    r = ctc_run
    assert r.ok
    want = E0 * (1 + OMEGA * r.t[:, None]) * np.exp(-OMEGA * r.t[:, None])
    assert np.max(np.abs(r.e - want)) < 100 * RTOL * np.max(np.abs(E0))


@pytest.mark.parametrize("joint", [1, 2])
def test_dense_indices_match_closed_form(ctc_run, joint):
    exact = _ctc_exact(E0[joint - 1], 2.0)
    for name, value in exact.items():
        got = ctc_run.metric(name, joint, "dense")
        assert abs(got - value) <= 10 * RTOL * value, (name, got, value)


@pytest.mark.parametrize("joint", [1, 2])
def test_grid_indices_are_the_trapezoid_of_the_closed_form(ctc_run, joint):
    """The "0.05" indices are the trapezoid on the thesis grid: equal to the rule applied
    to the exact e on that grid, and within the rule's error bound of the integral."""
    tg = np.arange(41) * 0.05
    e0 = E0[joint - 1]
    eg = e0 * (1 + OMEGA * tg) * np.exp(-OMEGA * tg)
    rule = mx.integral_indices(tg, eg)
    exact = _ctc_exact(e0, 2.0)
    # max |f''| of each integrand, from the closed form on a fine grid
    tf = np.linspace(0, 2, 200001)
    ef = e0 * (1 + OMEGA * tf) * np.exp(-OMEGA * tf)
    f = {"IAE": np.abs(ef), "ITAE": tf * np.abs(ef), "ISE": ef ** 2, "ITSE": tf * ef ** 2}
    for name in exact:
        got = ctc_run.metric(name, joint, "0.05")
        assert got == pytest.approx(rule[name], rel=1e-8, abs=1e-12)
        f2 = np.max(np.abs(np.gradient(np.gradient(f[name], tf), tf)))
        assert abs(got - exact[name]) <= 2.0 * 0.05 ** 2 * f2 / 12 * 1.01


def test_dense_work_is_the_energy_change(ctc_run):
    """With no friction and no disturbance, Σ ∫ tau_i dq_i dt = ΔE (kinetic + potential)."""
    r = ctc_run
    arm = smcarm.thesis.arm()
    dE = arm.total_energy(r.q[-1], r.dq[-1]) - arm.total_energy(r.q[0], r.dq[0])
    work = r.metric("energy", 1, "dense") + r.metric("energy", 2, "dense")
    scale = max(abs(dE), np.max(np.abs(r.integrals[:, 8:10])))
    assert abs(work - dE) <= 100 * RTOL * scale


def test_dense_effort_matches_fine_trapezoid(ctc_run):
    """effort = ∫ tau² dt: against the trapezoid of the output torque on the 1 ms grid,
    whose error bound h² T max|d²(tau²)/dt²| / 12 is evaluated from the output itself."""
    r = ctc_run
    for j in (0, 1):
        f = r.tau[:, j] ** 2
        rule = float(np.trapezoid(f, r.t))
        h = r.t[1] - r.t[0]
        f2 = np.max(np.abs(np.diff(f, 2))) / h ** 2
        assert abs(r.metric("effort", j + 1, "dense") - rule) <= 2.0 * h ** 2 * f2 / 12 * 1.5


def test_unknown_metric_is_a_value_error(ctc_run):
    with pytest.raises(ValueError, match="metric"):
        ctc_run.metric("IAEE", 1)


# -- the chattering spectrum of the torque ----------------------------------------------------

FS = 1000.0                               # output rate, Hz
T_TAU = np.arange(0.0, 10.0, 1.0 / FS)     # 8000 samples after t = 2 s: bins k / 8 s


@pytest.mark.parametrize("f, a", [(137.0, 0.5), (42.0, 3.0), (250.0, 0.01)])
def test_torque_spectrum_finds_a_sinusoid_on_a_bin(f, a):
    """A tone on a frequency bin (resolution 1 / 8 s after a 2 s transient) reads its
    frequency and amplitude exactly, beside a much larger tracking torque below the band."""
    u = 40 * np.sin(2 * np.pi * 1.0 * T_TAU) + 5 * np.sin(2 * np.pi * 3.0 * T_TAU) \
        + a * np.sin(2 * np.pi * f * T_TAU + 0.3) + 2.0 + 0.5 * T_TAU
    freq, amp = mx.torque_spectrum(T_TAU, u, t0=2.0)
    assert freq == pytest.approx(f, abs=1e-9)
    # a linear trend and a 40 N·m tone 1 Hz away leak a little into the band
    assert amp == pytest.approx(a, rel=0.01, abs=2e-4)


def test_torque_spectrum_of_switching_at_the_output_rate():
    """tau switching sign every sample is a tone at the Nyquist frequency of amplitude 1,
    found to within the frequency resolution (the Hann window spreads it onto the bin
    below with the same amplitude)."""
    u = np.where(np.arange(T_TAU.size) % 2 == 0, 1.0, -1.0)
    freq, amp = mx.torque_spectrum(T_TAU, u, t0=2.0)
    assert abs(freq - FS / 2) <= 1 / 8.0
    assert amp == pytest.approx(1.0, rel=1e-3)


def test_torque_spectrum_ignores_the_band_below_f_min_and_the_transient():
    u = 10 * np.sin(2 * np.pi * 4.0 * T_TAU)                           # below 10 Hz
    u = u + np.where(T_TAU < 2.0, np.sin(2 * np.pi * 100 * T_TAU), 0.0)  # transient only
    freq, amp = mx.torque_spectrum(T_TAU, u, t0=2.0, f_min=10.0)
    assert amp < 0.01 * 10
    # the same tone is found when the band includes it
    assert mx.torque_spectrum(T_TAU, u, t0=2.0, f_min=1.0)[0] == pytest.approx(4.0)


def test_torque_spectrum_edge_cases():
    nan = mx.torque_spectrum(T_TAU, np.ones_like(T_TAU), t0=20.0)     # nothing after t0
    assert all(math.isnan(x) for x in nan)
    f, a = mx.torque_spectrum(T_TAU, np.full_like(T_TAU, 3.0))          # constant
    assert math.isnan(f) and a == 0.0
    coarse = np.arange(0.0, 10.0, 0.2)                                     # Nyquist 2.5 Hz
    assert all(math.isnan(x) for x in mx.torque_spectrum(coarse, np.sin(coarse), f_min=10))


def test_torque_spectrum_on_uneven_samples_interpolates():
    rng = np.random.default_rng(3)
    t = np.sort(np.r_[0.0, rng.uniform(0, 10, 9998), 10.0])
    freq, amp = mx.torque_spectrum(t, 2.0 * np.sin(2 * np.pi * 50.0 * t), t0=2.0)
    assert freq == pytest.approx(50.0, abs=0.2)
    assert amp == pytest.approx(2.0, rel=0.1)


def test_result_metrics_carry_the_spectrum_beside_tv():
    arm = smcarm.thesis.arm()
    r = smcarm.simulate(arm, smcarm.SMC.preset("table-5.4"), friction=smcarm.thesis.friction(),
                        settings=smcarm.Sampled(rate=1000.0), t_final=4.0)
    for j in (1, 2):
        freq, amp = mx.torque_spectrum(r.t, r.tau[:, j - 1], 2.0)
        assert r.metric("chatter_frequency", j) == freq
        assert r.metric("chatter_amplitude", j) == amp
        assert 10.0 <= freq <= 500.0 and amp > 0


# -- the chattering peak (docs/guide/metrics.md#chatter) ------------------------------------

SMOOTH = 40 * np.sin(2 * np.pi * 1.0 * T_TAU) + 5 * np.sin(2 * np.pi * 3.0 * T_TAU) + 2.0


def test_a_smooth_torque_has_no_chattering_peak():
    """The band's raw peak of a smooth torque is its lower edge; `chatter` finds none."""
    freq, amp = mx.torque_spectrum(T_TAU, SMOOTH, t0=2.0)
    assert freq == pytest.approx(mx.CHATTER_MIN_HZ, abs=1 / 8.0) and amp > 0  # the edge
    assert all(math.isnan(x) for x in mx.chatter(T_TAU, SMOOTH, t0=2.0))
    ramp = SMOOTH + 3.0 * T_TAU ** 2                                        # and a drift
    assert all(math.isnan(x) for x in mx.chatter(T_TAU, ramp, t0=2.0))


@pytest.mark.parametrize("f, a", [(137.0, 0.5), (42.0, 3.0), (250.0, 0.05)])
def test_a_sinusoid_in_the_band_is_the_chattering_peak(f, a):
    u = SMOOTH + a * np.sin(2 * np.pi * f * T_TAU + 0.3)
    freq, amp = mx.chatter(T_TAU, u, t0=2.0)
    assert freq == pytest.approx(f, abs=1e-9)
    assert amp == pytest.approx(a, rel=0.01, abs=2e-4)
    assert (freq, amp) == mx.torque_spectrum(T_TAU, u, t0=2.0)  # the band's largest bin too


def test_a_tone_below_the_stated_amplitude_is_no_peak():
    rms = float(np.sqrt(np.mean(np.square(SMOOTH[T_TAU >= 2.0]))))
    for ratio, found in ((0.5 * mx.CHATTER_MIN_RATIO, False), (2 * mx.CHATTER_MIN_RATIO, True)):
        u = SMOOTH + ratio * rms * np.sin(2 * np.pi * 137.0 * T_TAU)
        assert math.isnan(mx.chatter(T_TAU, u, t0=2.0)[0]) is not found, ratio


def test_switching_every_sample_is_a_peak_at_the_nyquist_frequency():
    u = SMOOTH + np.where(np.arange(T_TAU.size) % 2 == 0, 1.0, -1.0)
    freq, amp = mx.chatter(T_TAU, u, t0=2.0)
    assert abs(freq - FS / 2) <= 1 / 8.0 and amp == pytest.approx(1.0, rel=1e-3)


def test_a_peak_must_dominate_the_half_octave_below_it_inside_the_band():
    """Near the band's lower edge a tone cannot be told from a smooth torque's falling
    tail: below √2 × 10 Hz there is no peak; above, the same tone is one."""
    for f, found in ((10.0, False), (14.0, False), (14.25, True), (20.0, True)):
        freq, _ = mx.chatter(T_TAU, SMOOTH + np.sin(2 * np.pi * f * T_TAU), 2.0)
        assert (freq == pytest.approx(f)) if found else math.isnan(freq), f


def test_a_harmonic_comb_falling_with_frequency_has_no_peak():
    """A smooth periodic torque's harmonics above 10 Hz (here 1/k² of a 0.5 Hz
    fundamental, as a continuous but non-smooth torque has) decay: no chattering peak,
    though every harmonic is a local maximum of the spectrum."""
    comb = sum(20.0 / k ** 2 * np.sin(2 * np.pi * 0.5 * k * T_TAU + k) for k in range(1, 200))
    assert mx.torque_spectrum(T_TAU, comb, t0=2.0)[0] == pytest.approx(10.0, abs=0.5)
    assert all(math.isnan(x) for x in mx.chatter(T_TAU, comb, t0=2.0))
    # the same comb with a bump: a resonance at 60 Hz is a peak
    bump = comb + 0.2 * np.sin(2 * np.pi * 60.0 * T_TAU)
    assert mx.chatter(T_TAU, bump, t0=2.0)[0] == pytest.approx(60.0)


def test_result_chatter_is_per_joint():
    arm = smcarm.thesis.arm()
    r = smcarm.simulate(arm, smcarm.SMC.preset("table-5.4"), friction=smcarm.thesis.friction(),
                        settings=smcarm.Sampled(rate=1000.0), t_final=4.0)
    freq, amp = r.chatter(2.0)
    assert freq.shape == amp.shape == (2,)
    for j in range(2):
        assert (freq[j], amp[j]) == mx.chatter(r.t, r.tau[:, j], 2.0)
        assert 10.0 < freq[j] <= 500.0 and amp[j] > 0  # SMC's sgn(s) chatters


def test_a_grid_finer_than_the_output_is_refused_without_allocating_it():
    """metrics.grid = 1e-4 s on a 10 000 s run would be 1e8 grid points (the reported
    4.8 GB peak): refused from the sizes alone."""
    import tracemalloc

    from smcarm.metrics import grid_indices

    t = np.linspace(0.0, 10_000.0, 10_001)
    tracemalloc.start()
    with pytest.raises(ValueError, match="finer than the output times"):
        grid_indices(t, 1e-4)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 10_000_000  # bytes
    np.testing.assert_array_equal(grid_indices(t, 2.0), np.arange(0, 10_001, 2))
