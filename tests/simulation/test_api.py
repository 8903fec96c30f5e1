"""The simulation API: batches, failure statuses, settings validation, export."""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest

import smcarm
from smcarm.simulation.kernel import QUAD
from smcarm.simulation.tableaux import FIXED_STEP

ARM = smcarm.thesis.arm()
PLANTS = [ARM,
          smcarm.Arm(masses=(2.0, 0.7), lengths=(0.9, 0.6), inertias=(3.0, 1.0), gravity=9.81),
          smcarm.thesis.arm("thesis-printed")]
SMOOTH = smcarm.Friction(viscous=(15.0, 15.0), coulomb=(6.0, 6.0), law="tanh", epsilon=0.05)

ARRAYS = ("t", "q", "dq", "qd", "dqd", "tau", "fhat", "friction", "s", "integrals",
          "controller_state")


def _assert_same_run(a, b):
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.status == b.status and a.message == b.message
    assert a.stats.keys() == b.stats.keys()
    for k in a.stats:
        x, y = a.stats[k], b.stats[k]
        assert x == y or (math.isnan(x) and math.isnan(y)), k


# -- batches -----------------------------------------------------------------------------

def test_sampled_batch_of_three_plants_equals_three_single_runs():
    ctrl = smcarm.AFSTSMC.preset("table-5.3")
    frictions = [smcarm.thesis.friction(), smcarm.thesis.friction("sin"), SMOOTH]
    settings = smcarm.Sampled(rate=1000)
    batch = smcarm.simulate_batch(PLANTS, ctrl, friction=frictions, settings=settings,
                                  t_final=2.0)
    assert len(batch) == 3
    for arm, fr, got in zip(PLANTS, frictions, batch):
        _assert_same_run(got, smcarm.simulate(arm, ctrl, friction=fr, settings=settings,
                                              t_final=2.0))
    # the runs really are different plants
    assert not np.allclose(batch[0].tau, batch[1].tau)
    assert not np.allclose(batch[0].tau, batch[2].tau)


@pytest.mark.slow
def test_continuous_batch_of_three_plants_equals_three_single_runs():
    """Adaptive runs of one batch take different steps; each must be unaffected."""
    ctrl = smcarm.SMC(phi=0.05)
    settings = smcarm.Continuous(rtol=1e-6, atol=1e-9, output_dt=0.01)
    x0 = [(0.0, 0.0, 0.0, 0.0), (0.1, -0.1, 0.0, 0.0), (0.0, 0.2, 0.3, 0.0)]
    batch = smcarm.simulate_batch(PLANTS, ctrl, friction=SMOOTH, settings=settings,
                                  t_final=2.0, x0=x0)
    for arm, x, got in zip(PLANTS, x0, batch):
        _assert_same_run(got, smcarm.simulate(arm, ctrl, friction=SMOOTH, settings=settings,
                                              t_final=2.0, x0=x))
        np.testing.assert_array_equal(got.q[0], x[:2])
    assert len({r.stats["steps"] for r in batch}) > 1


def test_measurement_noise_reaches_the_controller_with_its_std_and_repeats_by_seed():
    """At the first sample every run has the same state, so a P controller's torque
    differs from the noiseless one by -Kp n: its spread over seeds is Kp q_std."""
    kp, q_std = 100.0, 1e-3
    ctrl = smcarm.PID(Kp=(kp, kp), Kd=(0.0, 0.0), Ki=(0.0, 0.0), gravity_compensation=False)
    settings = smcarm.Sampled(rate=1000)
    noises = [smcarm.MeasurementNoise(q_std=q_std, seed=s) for s in range(400)]
    runs = smcarm.simulate_batch(ARM, ctrl, noise=noises, settings=settings, t_final=0.01)
    clean = smcarm.simulate(ARM, ctrl, settings=settings, t_final=0.01)
    d = np.array([r.tau[0] - clean.tau[0] for r in runs])
    np.testing.assert_allclose(d.std(axis=0), kp * q_std, rtol=0.15)  # 4 standard errors
    assert abs(np.corrcoef(d.T)[0, 1]) < 0.2  # the joints draw independent noise
    _assert_same_run(smcarm.simulate(ARM, ctrl, noise=noises[7], settings=settings, t_final=0.01),
                     runs[7])
    assert not np.array_equal(runs[0].tau, runs[1].tau)
    np.testing.assert_array_equal(runs[0].q[0], clean.q[0])  # the plant's state is not noisy


FAST_CASES = {
    "afstsmc, thesis-code, sgn friction": (smcarm.thesis.arm("thesis-code"),
                                            smcarm.AFSTSMC.preset("appendix"),
                                            smcarm.thesis.friction(), smcarm.Disturbance(), 1),
    "afsmc, physical, sin friction, noise disturbance, 3 substeps": (
        ARM, smcarm.AFSMC(), smcarm.thesis.friction(law="sin"),
        smcarm.Disturbance(kind="noise", amplitude=(2.0, -1.0), frequency=5.0), 3),
    "stsmc, thesis-printed, tanh friction, step disturbance": (
        smcarm.thesis.arm("thesis-printed"), smcarm.STSMC(), SMOOTH,
        smcarm.Disturbance(kind="step", amplitude=(1.0, 1.0), start=0.3), 1),
    "pid, diverging": (ARM, smcarm.PID(Kp=1e5, Kd=0.0), smcarm.Friction(), smcarm.Disturbance(), 1),
}


@pytest.mark.parametrize("case", list(FAST_CASES))
def test_two_link_fast_path_gives_the_generic_steps_numbers_bit_for_bit(case, monkeypatch):
    from smcarm.simulation import run
    arm, ctrl, friction, disturbance, substeps = FAST_CASES[case]
    settings = smcarm.Sampled(rate=500, substeps=substeps, method="rk4")

    def go():
        return smcarm.simulate(arm, ctrl, friction=friction, disturbance=disturbance,
                               settings=settings, t_final=1.0, x0=[0.1, -0.2, 0.3, 0.0])

    fast = go()
    monkeypatch.setattr(run, "TWO_LINK_FAST_PATH", False)
    _assert_same_run(fast, go())


PATH_CASES = {
    "afstsmc, sgn friction": (smcarm.AFSTSMC.preset("appendix"), smcarm.thesis.friction(),
                              smcarm.Disturbance(), 1),
    "afsmc, sin friction, noise disturbance, 3 substeps": (
        smcarm.AFSMC(), smcarm.thesis.friction(law="sin"),
        smcarm.Disturbance(kind="noise", amplitude=(2.0, -1.0), frequency=5.0), 3),
    "stsmc, tanh friction, step disturbance": (
        smcarm.STSMC(), SMOOTH, smcarm.Disturbance(kind="step", amplitude=(1.0, 1.0), start=0.3), 1),
    "ctc": (smcarm.CTC(), smcarm.thesis.friction(), smcarm.Disturbance(), 1),
}


@pytest.mark.parametrize("case", list(PATH_CASES))
def test_two_link_closed_form_and_chain_algorithms_give_the_same_runs(case):
    """The thesis arm runs on its closed form; the same arm as a chain runs on the
    recursive algorithms. The closed loop amplifies rounding (sgn switching), so the
    comparison is over 0.3 s, where the two agree to far below the state's size."""
    ctrl, friction, disturbance, substeps = PATH_CASES[case]
    closed = smcarm.thesis.arm()
    chain = smcarm.Arm(chain=closed.as_chain())
    assert closed.is_two_link_planar and not chain.is_two_link_planar
    settings = smcarm.Sampled(rate=2000, substeps=substeps)
    a, b = (smcarm.simulate(arm, ctrl, friction=friction, disturbance=disturbance,
                            settings=settings, t_final=0.3, x0=[0.1, -0.2, 0.3, 0.0])
            for arm in (closed, chain))
    assert a.ok and b.ok
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.dq, a.dq, rtol=0, atol=1e-8)
    np.testing.assert_allclose(b.tau, a.tau, rtol=1e-8, atol=1e-8)


def test_batch_of_mismatched_lengths_names_the_argument():
    with pytest.raises(ValueError, match="controllers"):
        smcarm.simulate_batch(PLANTS, [smcarm.SMC(), smcarm.SMC()], t_final=0.1)
    with pytest.raises(ValueError, match="one class"):
        smcarm.simulate_batch(ARM, [smcarm.SMC(), smcarm.STSMC()], t_final=0.1)


# -- failure statuses ----------------------------------------------------------------------

def _message_time(message):
    m = re.search(r"t = ([0-9.eE+-]+) s", message)
    assert m, message
    return float(m.group(1))


def test_sampled_run_leaving_q_max_is_diverged_at_the_right_sample_and_joint():
    q_max = 0.1
    free = smcarm.simulate(ARM, smcarm.CTC(), settings=smcarm.Sampled(), t_final=2.0)
    first_out = np.nonzero(np.any(np.abs(free.q) > q_max, axis=1))[0][0]
    joint = int(np.argmax(np.abs(free.q[first_out]) > q_max)) + 1
    r = smcarm.simulate(ARM, smcarm.CTC(), settings=smcarm.Sampled(q_max=q_max), t_final=2.0)
    assert r.status == "diverged" and not r.ok
    assert r.stats["joint"] == joint == 1
    assert r.stats["t_status"] == pytest.approx(free.t[first_out], abs=1e-12)
    assert f"joint {joint}" in r.message
    assert _message_time(r.message) == pytest.approx(free.t[first_out], rel=1e-3)
    # everything before it is recorded, and inside the bound
    np.testing.assert_array_equal(r.q, free.q[:first_out])
    assert np.all(np.abs(r.q) <= q_max)


def test_continuous_run_leaving_q_max_names_joint_two():
    ref = smcarm.Sinusoid(amplitude=(0.0, 0.5))  # only joint 2 moves
    r = smcarm.simulate(ARM, smcarm.CTC(), reference=ref, t_final=2.0,
                        settings=smcarm.Continuous(rtol=1e-8, atol=1e-10, q_max=0.1))
    assert r.status == "diverged"
    assert r.stats["joint"] == 2 and "joint 2" in r.message
    t = r.stats["t_status"]
    # q2 ≈ 0.5 sin t leaves 0.1 near asin(0.2); the run stops at the end of that step
    assert math.asin(0.2) - 0.05 < t < math.asin(0.2) + 0.1
    assert _message_time(r.message) == pytest.approx(t, rel=1e-3)
    assert r.t[-1] <= t


def test_high_gain_at_a_low_rate_blows_up_and_is_reported():
    """Kd T / λmin(M) >> 2: the sampled derivative feedback is unstable (Euler-like
    overshoot each sample), |dq| grows geometrically and crosses dq_max."""
    ctrl = smcarm.PID(Kp=(0.0, 0.0), Kd=(1e5, 1e5), gravity_compensation=True)
    r = smcarm.simulate(ARM, ctrl, settings=smcarm.Sampled(rate=100), t_final=2.0)
    assert r.status == "diverged"
    assert r.stats["t_status"] < 0.5
    assert re.search(r"joint [12]", r.message) and "diverged at t = " in r.message
    assert np.all(np.isfinite(r.q))


def test_diverged_sampled_run_counts_the_steps_it_took():
    ctrl = smcarm.PID(Kp=(0.0, 0.0), Kd=(1e5, 1e5))
    r = smcarm.simulate(ARM, ctrl, settings=smcarm.Sampled(rate=100, substeps=2), t_final=2.0)
    assert r.status == "diverged"
    taken = int(round(r.stats["t_status"] * 100)) * 2
    assert r.stats["evaluations"] == taken * FIXED_STEP["rk4"].stages  # consistent already
    assert r.stats["steps"] == taken


def test_completed_sampled_run_counts_steps_and_evaluations():
    r = smcarm.simulate(ARM, smcarm.SMC(), t_final=1.0,
                        settings=smcarm.Sampled(rate=500, substeps=3, method="dp5"))
    assert r.ok and r.stats["steps"] == 500 * 3
    assert r.stats["evaluations"] == 500 * 3 * FIXED_STEP["dp5"].stages


def test_continuous_horizon_shorter_than_output_spacing_still_reaches_t_final():
    r = smcarm.simulate(ARM, smcarm.SMC(phi=0.05), settings=smcarm.Continuous(output_dt=1e-3),
                        t_final=4e-4)
    assert r.ok and r.stats["steps"] >= 1
    np.testing.assert_array_equal(r.t, [0.0, 4e-4])


def test_step_budget_ends_the_run_with_its_status():
    r = smcarm.simulate(ARM, smcarm.SMC(), friction=smcarm.thesis.friction(), t_final=2.0,
                        settings=smcarm.Continuous(max_steps=50))
    assert r.status == "step-budget" and not r.ok
    assert r.stats["steps"] == 50
    assert "50" in r.message and "step budget" in r.message
    assert r.stats["t_status"] < 2.0 and r.t[-1] <= r.stats["t_status"]
    assert _message_time(r.message) == pytest.approx(r.stats["t_status"], rel=1e-3)


# -- settings validation -----------------------------------------------------------------------

@pytest.mark.parametrize("make, field", [
    (lambda: smcarm.Continuous(rtol=-1e-3), "rtol"),
    (lambda: smcarm.Continuous(rtol=0.0), "rtol"),
    (lambda: smcarm.Continuous(rtol=math.nan), "rtol"),
    (lambda: smcarm.Continuous(atol=0.0), "atol"),
    (lambda: smcarm.Continuous(max_step=0.0), "max_step"),
    (lambda: smcarm.Continuous(first_step=-1.0), "first_step"),
    (lambda: smcarm.Continuous(max_steps=0), "max_steps"),
    (lambda: smcarm.Continuous(max_steps=2.5), "max_steps"),
    (lambda: smcarm.Continuous(output_dt=0.0), "output_dt"),
    (lambda: smcarm.Continuous(q_max=-1.0), "q_max"),
    (lambda: smcarm.Sampled(rate=0), "rate"),
    (lambda: smcarm.Sampled(rate=-10.0), "rate"),
    (lambda: smcarm.Sampled(rate=math.inf), "rate"),
    (lambda: smcarm.Sampled(method="rk45"), "method"),
    (lambda: smcarm.Sampled(substeps=0), "substeps"),
    (lambda: smcarm.Sampled(substeps=True), "substeps"),
    (lambda: smcarm.Sampled(output_every=1.5), "output_every"),
    (lambda: smcarm.Sampled(dq_max=0.0), "dq_max"),
])
def test_bad_settings_raise_value_error_naming_the_field(make, field):
    with pytest.raises(ValueError, match=rf"^{field}\b"):
        make()


def test_bad_simulate_arguments_raise_value_error():
    with pytest.raises(ValueError, match="t_final"):
        smcarm.simulate(ARM, smcarm.SMC(), t_final=0.0)
    with pytest.raises(ValueError, match="t_final"):
        smcarm.simulate(ARM, smcarm.SMC(), t_final=0.0105, settings=smcarm.Sampled(rate=1000))
    with pytest.raises(ValueError, match="settings"):
        smcarm.simulate(ARM, smcarm.SMC(), settings={"rtol": 1e-3})
    with pytest.raises(ValueError, match="x0"):
        smcarm.simulate(ARM, smcarm.SMC(), x0=[0.0, 0.0, 0.0])


def test_settings_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        smcarm.Sampled().rate = 10.0


# -- export ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def afstsmc_run(thesis_arm, thesis_friction):
    return smcarm.simulate(thesis_arm, smcarm.AFSTSMC.preset("table-5.3"),
                           friction=thesis_friction, t_final=0.5)


def test_to_pandas_columns(afstsmc_run):
    r = afstsmc_run
    df = r.to_pandas()
    per_joint = ("q", "dq", "qd", "dqd", "e", "s", "tau", "fhat", "friction")
    want = ({"t"} | {f"{c}{j}" for c in per_joint for j in (1, 2)}
            | {f"int_{n}{j}" for n in QUAD for j in (1, 2)} | set(r.state_labels))
    assert set(df.columns) == want and len(df.columns) == len(want)
    assert len(df) == len(r.t) == 501
    assert r.state_labels == ("z1", "z2") + tuple(f"theta{j}_{l}" for j in (1, 2)
                                                  for l in range(1, 6))
    np.testing.assert_array_equal(df["t"], r.t)
    np.testing.assert_array_equal(df["e2"], r.q[:, 1] - r.qd[:, 1])
    np.testing.assert_array_equal(df["tau1"], r.tau[:, 0])
    np.testing.assert_array_equal(df["friction2"], r.friction[:, 1])
    np.testing.assert_array_equal(df["int_ISE1"], r.integrals[:, 2 * QUAD.index("ISE")])
    np.testing.assert_array_equal(df["theta2_3"], r.controller_state[:, 2 + 5 + 2])
    # the plant's friction column is the thesis law at the recorded velocity
    np.testing.assert_allclose(df["friction1"], 15 * df["dq1"] + 6 * np.sign(df["dq1"]),
                               rtol=1e-14, atol=1e-14)


def test_save_writes_npz_and_metrics_json_and_no_temporary_files(afstsmc_run, tmp_path):
    r = afstsmc_run
    out = tmp_path / "runs"
    npz, mjson = r.save(out / "afstsmc")
    assert npz == out / "afstsmc.npz" and mjson == out / "afstsmc.metrics.json"
    assert sorted(p.name for p in out.iterdir()) == ["afstsmc.metrics.json", "afstsmc.npz"]
    with np.load(npz) as data:
        assert set(data.files) == set(r.columns()) | {"meta"}
        np.testing.assert_array_equal(data["q1"], r.q[:, 0])
        meta = json.loads(str(data["meta"]))
    assert meta["controller"] == "afstsmc" and meta["status"] == "ok"
    assert meta["settings"]["rate"] == 1000.0
    doc = json.loads(mjson.read_text())
    assert doc["status"] == "ok"
    iae = [m for m in doc["metrics"] if (m["metric"], m["joint"], m["grid"]) == ("IAE", 1, "dense")]
    assert len(iae) == 1 and iae[0]["value"] == r.metric("IAE", 1, "dense")


def test_save_is_atomic_when_writing_fails(afstsmc_run, tmp_path, monkeypatch):
    r = afstsmc_run
    npz, mjson = r.save(tmp_path / "run")
    before = npz.read_bytes(), mjson.read_bytes()

    def broken(f, **kw):
        f.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", broken)  # runs are saved uncompressed (fast)
    with pytest.raises(OSError, match="disk full"):
        r.save(tmp_path / "run")
    # the old files are intact and no temporary file is left behind
    assert (npz.read_bytes(), mjson.read_bytes()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.metrics.json", "run.npz"]
    with pytest.raises(OSError):
        r.save(tmp_path / "fresh")
    assert not (tmp_path / "fresh.npz").exists() and not (tmp_path / "fresh.metrics.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.metrics.json", "run.npz"]


def _strict(text):
    def refuse(const):
        raise ValueError(f"{const} is not JSON (RFC 8259)")
    return json.loads(text, parse_constant=refuse)


def test_metrics_json_is_strict_json(afstsmc_run, tmp_path):
    _, mjson = afstsmc_run.save(tmp_path / "run")
    _strict(mjson.read_text())


def test_save_works_for_any_output_spacing(tmp_path):
    r = smcarm.simulate(ARM, smcarm.SMC(phi=0.05), t_final=1.0,
                        settings=smcarm.Continuous(output_dt=0.02))
    assert r.ok
    try:
        npz, mjson = r.save(tmp_path / "run")
    finally:
        # whatever happens, never one file of the pair without the other
        names = sorted(p.name for p in tmp_path.iterdir())
        assert names in ([], ["run.metrics.json", "run.npz"]), names
    assert npz.exists() and mjson.exists()


def test_save_then_load_gives_the_same_result(afstsmc_run, tmp_path):
    r = afstsmc_run
    npz, _ = r.save(tmp_path / "run", key="abc")
    back = smcarm.Result.load(npz)
    for name in ("t", "q", "dq", "qd", "dqd", "tau", "fhat", "friction", "s", "integrals",
                 "controller_state"):
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name))
    assert (back.controller, back.status, back.message, back.state_labels, back.joint_names) == \
        (r.controller, r.status, r.message, r.state_labels, r.joint_names)
    a, b = back.metrics(), r.metrics()
    assert [{k: x for k, x in m.items() if k != "value"} for m in a] == \
        [{k: x for k, x in m.items() if k != "value"} for m in b]
    np.testing.assert_array_equal([m["value"] for m in a], [m["value"] for m in b])  # nan == nan
    from smcarm.simulation.result import saved_key
    assert saved_key(npz) == "abc"


def test_repr_is_short_and_says_what_ran(afstsmc_run):
    text = repr(afstsmc_run)
    iae = afstsmc_run.integral("IAE")
    assert text == (f"Result('afstsmc', ok, 501 samples, t 0..0.5 s, IAE [{iae[0]:.4g}, "
                    f"{iae[1]:.4g}] rad·s)")
    failed = dataclasses.replace(afstsmc_run, status="diverged", message="diverged at t = 1 s")
    assert repr(failed).endswith("'diverged at t = 1 s')") and "IAE" not in repr(failed)


def test_export_csv_and_mat(afstsmc_run, tmp_path):
    from scipy.io import loadmat

    r = afstsmc_run
    csv, mat = r.export(tmp_path / "run", ("csv", "mat"))
    assert (csv.name, mat.name) == ("run.csv", "run.mat")
    cols = r.columns()
    header, *lines = csv.read_text().splitlines()
    assert header.split(",") == list(cols)
    assert len(lines) == r.t.size
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    for k, name in enumerate(cols):
        np.testing.assert_array_equal(table[:, k], cols[name])  # %.17g: exact
    data = loadmat(mat)
    n, size = r.n_joints, r.t.size
    assert data["t"].shape == (size, 1)
    np.testing.assert_array_equal(data["t"].ravel(), r.t)
    for name in ("q", "dq", "qd", "dqd", "e", "s", "tau", "fhat", "friction"):  # N×n matrices
        assert data[name].shape == (size, n), name
        np.testing.assert_array_equal(data[name], getattr(r, name))
    np.testing.assert_array_equal(data["int_IAE"][-1], r.integral("IAE"))
    assert [str(x[0]) for x in data["joint_names"].ravel()] == list(r.joint_names) \
        == ["joint1", "joint2"]
    assert data["controller_state"].shape == (size, len(r.state_labels))
    assert [str(x[0]) for x in data["state_labels"].ravel()] == list(r.state_labels)
    assert str(data["controller"][0]) == r.controller
    assert not {"q1", "q2", "dq1", "tau1", "tau2"} & set(data)  # one matrix, not a column each
    with pytest.raises(ValueError, match="formats must hold"):
        r.export(tmp_path / "run", ("xlsx",))
    named = dataclasses.replace(r, joint_names=("shoulder", "elbow"))
    (other,) = named.export(tmp_path / "named", ("mat",))
    assert [str(x[0]) for x in loadmat(other)["joint_names"].ravel()] == ["shoulder", "elbow"]
    other.unlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.mat"]


def test_to_xarray_names_the_joints():
    """The run as a Dataset: (t, joint) signals with the arm's joint names as
    coordinates, the integrals, the controller's states by label; the values are the
    result's arrays, unchanged."""
    pytest.importorskip("xarray")
    arm = smcarm.Arm(robot="panda")
    reference = smcarm.Sinusoid(amplitude=0.1, frequency=0.5)
    r = smcarm.simulate(arm, smcarm.CTC(Kp=100.0, Kd=20.0), reference=reference, t_final=0.05)
    assert r.ok, r.message
    ds = r.to_xarray()
    assert list(ds["joint"].values) == list(arm.joint_names) and len(arm.joint_names) == 7
    assert ds["q"].dims == ("t", "joint") and ds.sizes["t"] == r.t.size
    np.testing.assert_array_equal(ds["t"], r.t)
    np.testing.assert_array_equal(ds["tau"], r.tau)
    np.testing.assert_array_equal(ds["e"].sel(joint=arm.joint_names[3]), r.q[:, 3] - r.qd[:, 3])
    np.testing.assert_array_equal(ds["int_ISE"], r.integrals[:, 2 * 7:3 * 7])
    assert ds.attrs["status"] == "ok" and ds.attrs["controller"] == r.controller
    frame = ds["q"].to_pandas()
    assert list(frame.columns) == list(arm.joint_names)
    np.testing.assert_array_equal(frame[arm.joint_names[6]].to_numpy(), r.q[:, 6])


def test_to_xarray_keeps_the_controller_states_and_the_motor_signals(afstsmc_run):
    pytest.importorskip("xarray")
    ds = afstsmc_run.to_xarray()
    assert list(ds["state"].values) == list(afstsmc_run.state_labels)
    np.testing.assert_array_equal(ds["controller_state"], afstsmc_run.controller_state)
    assert "current" not in ds  # a run without motors has no motor signals
    r = smcarm.load_scenario("physical-motors")
    run = smcarm.experiment.run_one(dataclasses.replace(r, t_final=0.05), "smc").result
    ds = run.to_xarray()
    np.testing.assert_array_equal(ds["current"], run.current)
    np.testing.assert_array_equal(ds["supply_energy"], run.supply_energy)
