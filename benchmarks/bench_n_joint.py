#!/usr/bin/env python
"""n-joint speed: the Panda closed loop against a plain-Python loop around Pinocchio,
the two-link sampled rows against their plain-Python loop, and the cold compile.

(b) AF-STSMC on the ``panda`` preset (7 joints, its gains, friction and reference),
    sampled-data at 1 kHz for 10 s: ``smcarm.simulate`` against the same loop written
    by a user in Python with Pinocchio -- RK4 with one plant step per sample (four
    ``pin.aba`` calls), the controller from ``pin.crba``,
    ``pin.computeCoriolisMatrix`` and ``pin.computeGeneralizedGravity``, the fuzzy
    approximator and super-twisting terms in NumPy. Both must give the same IAE
    (checked: the loop is the same work). Targets: >= 10x and <= 50 ms per run.
(c) the thesis's four controllers on the two-link arm, sampled 1 kHz, 10 s, against
    the plain-Python loop of `_baselines` (the rows of bench_simulation.py). Target:
    >= 200x.
(d) cold compile: a fresh interpreter with an empty kernel cache running one
    two-link and one Panda simulation. Target: <= 60 s.
(e) the status and saturation checks (`Result.check_tracking`, `Result.saturation`) on
    the ``physical`` preset's AF-STSMC run (10 kHz, 10 s, with a torque limit so that
    the saturation share is computed): the whole path a CLI run takes
    (`experiment.run_one` and its metric records) with the checks and, in the same
    process and alternating, with them replaced by no-ops; and the checks alone on the
    finished result. Target: the checks cost <= 2 % of the run.

Per-call rigid-body timings (a) are `bench_rigid_body.py`'s.

    python benchmarks/bench_n_joint.py            # everything, about 2 minutes
    python benchmarks/bench_n_joint.py --no-cold  # without the cold compile
    python benchmarks/bench_n_joint.py --only checks   # (e) alone, about 20 s

A script, not a test: nothing here fails on a missed target.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def best_of(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


# -- (b) the Panda ---------------------------------------------------------------------


def panda_case():
    import smcarm

    scenario = smcarm.load_scenario("panda", ["simulation.preset=hardware-1k"])
    return scenario, "afstsmc"


def ours_panda(scenario, label):
    from smcarm.experiment import simulate_scenario

    return simulate_scenario(scenario, label)


def pinocchio_model(arm):
    import pinocchio as pin

    from smcarm.model import robots

    path = Path(robots.__file__).parent / "data" / "panda.urdf"
    full = pin.buildModelFromUrdf(str(path))
    locked = [i for i in range(1, full.njoints) if full.names[i] not in arm.joint_names]
    return pin.buildReducedModel(full, locked, pin.neutral(full))


def plain_python_panda(scenario, label, model):
    """The user's loop: sampled AF-STSMC at 1 kHz, one RK4 plant step per sample."""
    import pinocchio as pin

    data = model.createData()
    # the gains the simulator runs: the preset's acceleration-unit gains in N·m
    ctrl = scenario.controllers[label].in_torque_units(scenario.plant)
    n = scenario.n_joints
    ref = scenario.reference
    amp, w = np.broadcast_to(ref.amplitude, (n,)), np.broadcast_to(ref.frequency, (n,))
    ph, off = np.broadcast_to(ref.phase, (n,)), np.broadcast_to(ref.offset, (n,))
    b = np.broadcast_to(scenario.friction.viscous, (n,)).astype(float)
    fc = np.broadcast_to(scenario.friction.coulomb, (n,)).astype(float)
    c = np.broadcast_to(ctrl.c, (n,)).astype(float)
    k1 = np.broadcast_to(ctrl.k_sqrt, (n,)).astype(float)
    k2 = np.broadcast_to(ctrl.k_int, (n,)).astype(float)
    gamma = np.broadcast_to(ctrl.gamma, (n,)).astype(float)
    centres, width = np.array(ctrl.basis.centres), ctrl.basis.width
    period = 1.0 / scenario.settings.rate
    samples = int(round(scenario.t_final * scenario.settings.rate))

    def plant(q, dq, tau):
        return pin.aba(model, data, q, dq, tau - b * dq - fc * np.sign(dq))

    q = np.array(scenario.initial.q, dtype=float)
    dq = np.zeros(n)
    z = np.zeros(n)
    theta0 = np.broadcast_to(np.asarray(ctrl.theta0, dtype=float), (n,))  # per joint
    theta = np.repeat(theta0[:, None], centres.size, axis=1)
    iae = np.zeros(n)
    e_prev = None
    for k in range(samples + 1):
        t = k * period
        x = w * t + ph
        qd, dqd, ddqd = off + amp * np.sin(x), amp * w * np.cos(x), -amp * w * w * np.sin(x)
        e, de = q - qd, dq - dqd
        if e_prev is not None:
            iae += 0.5 * period * (np.abs(e) + np.abs(e_prev))
        e_prev = e
        if k == samples:
            break
        s = de + c * e
        dqr, ddqr = dqd - c * e, ddqd - c * de
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        u = M @ ddqr + pin.computeCoriolisMatrix(model, data, q, dq) @ dqr \
            + pin.computeGeneralizedGravity(model, data, q)
        mu = np.exp(-(((dq[:, None] - centres) / width) ** 2))
        xi = mu / mu.sum(axis=1, keepdims=True)
        tau = u - k1 * np.sqrt(np.abs(s)) * np.sign(s) + z + (theta * xi).sum(axis=1)
        dz, dtheta = -k2 * np.sign(s), -(s / gamma)[:, None] * xi
        a1 = plant(q, dq, tau)
        a2 = plant(q + 0.5 * period * dq, dq + 0.5 * period * a1, tau)
        a3 = plant(q + 0.5 * period * (dq + 0.5 * period * a1), dq + 0.5 * period * a2, tau)
        a4 = plant(q + period * (dq + 0.5 * period * a2), dq + period * a3, tau)
        q = q + period / 6.0 * (dq + 2 * (dq + 0.5 * period * a1) + 2 * (dq + 0.5 * period * a2)
                                + (dq + period * a3))
        dq = dq + period / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        z, theta = z + period * dz, theta + period * dtheta
    return iae


# -- (c) the two-link rows -------------------------------------------------------------


def two_link_rows(repeat):
    import _baselines
    import _harness

    smcarm, arm, friction, ctrls = _harness.smcarm_setup()
    settings = smcarm.Sampled(rate=1000.0)
    rows = []
    for name, ctrl in ctrls.items():
        ours = _harness.time_smcarm(smcarm, arm, friction, ctrl, settings, 10.0, repeat, 3.0)
        base = _baselines.plain_fixed_step(name, 1000.0, 10.0, "numpy")
        rows.append((name, ours["wall_s"], base["wall_s"]))
    return rows


# -- (e) the status and saturation checks ---------------------------------------------

def checks_overhead(repeat):
    """(best with checks, best without, median of the checks alone, the status)."""
    from smcarm import experiment, load_scenario
    from smcarm.simulation.result import Result

    sc = load_scenario("physical", ["controllers.afstsmc.torque_limit=1000"])
    m = sc.metrics

    def whole():
        run = experiment.run_one(sc, "afstsmc")
        run.records()
        return run

    run = whole()  # warm
    real = Result.check_tracking, Result.saturation
    with_checks, without = [], []
    def checks(on):
        if on:
            Result.check_tracking, Result.saturation = real
        else:
            Result.check_tracking = lambda self, *a, **k: self
            Result.saturation = lambda self, *a, **k: None

    try:
        # alternating, in the order ABBA: the load on the machine and whatever the run
        # before leaves behind hit both alike
        for i in range(repeat):
            for on in ((True, False) if i % 2 == 0 else (False, True)):
                checks(on)
                (with_checks if on else without).append(best_of(whole, 1)[0])
    finally:
        Result.check_tracking, Result.saturation = real
    r = run.result
    alone = []
    for _ in range(200):
        fresh = dataclasses.replace(r)  # no cached peak error: the first judgement's cost
        t0 = time.perf_counter()
        fresh.check_tracking(m.tracking_bound, transient=m.transient)
        fresh.check_tracking(m.tracking_bound, transient=m.transient)  # as Run judges again
        fresh.saturation(m.transient)
        alone.append(time.perf_counter() - t0)
    return min(with_checks), min(without), float(np.median(alone)), r.status, r.t.size


# -- (d) the cold compile --------------------------------------------------------------

COLD = """
import time; t0 = time.perf_counter()
import smcarm
arm = smcarm.thesis.arm()
smcarm.simulate(arm, smcarm.AFSTSMC(), t_final=0.01)
t1 = time.perf_counter()
smcarm.simulate_scenario(smcarm.load_scenario("panda", ["simulation.t_final=0.01"]), "afstsmc")
t2 = time.perf_counter()
smcarm.simulate(arm, smcarm.AFSTSMC(), settings=smcarm.Continuous(), t_final=0.01)
print(t1 - t0, t2 - t1, time.perf_counter() - t2)
"""


def cold_compile():
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "SMCARM_CACHE_DIR": cache}
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", COLD], env=env, capture_output=True,
                             text=True, check=True)
        total = time.perf_counter() - t0
    first, panda, continuous = (float(x) for x in out.stdout.split())
    return total, first, panda, continuous


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7, help="timed repeats of each of our runs")
    ap.add_argument("--no-cold", action="store_true", help="skip the cold compile")
    ap.add_argument("--only", choices=("checks",), help="run only (e), the status checks")
    args = ap.parse_args(argv)
    if args.only == "checks":
        return print_checks(args.repeat)

    scenario, label = panda_case()
    ours_panda(scenario, label)  # warm
    t_ours, r = best_of(lambda: ours_panda(scenario, label), args.repeat)
    model = pinocchio_model(scenario.plant)
    t_base, base_iae = best_of(lambda: plain_python_panda(scenario, label, model), 2)
    ours_iae = np.array([r.metric("IAE", j + 1, "dense") for j in range(scenario.n_joints)])
    agree = np.max(np.abs(ours_iae / base_iae - 1.0))
    ratio = t_base / t_ours
    print("(b) AF-STSMC, panda preset, sampled 1 kHz, 10 s (RK4, one plant step per sample)")
    print(f"    smcarm {t_ours * 1e3:8.1f} ms   plain Python + Pinocchio {t_base * 1e3:8.1f} ms   "
          f"ratio {ratio:6.1f}x   [>= 10x: {'met' if ratio >= 10 else 'NOT met'}; "
          f"<= 50 ms: {'met' if t_ours <= 0.05 else 'NOT met'}]")
    print(f"    IAE per joint agrees within {agree:.2e} (relative): the same work")

    print("(c) two-link, thesis-code plant, sampled 1 kHz, 10 s, vs the plain-Python loop")
    for name, ours, base in two_link_rows(args.repeat):
        ratio = base / ours
        print(f"    {name:8s} smcarm {ours * 1e3:6.2f} ms   plain Python {base * 1e3:8.1f} ms   "
              f"ratio {ratio:6.0f}x   [>= 200x: {'met' if ratio >= 200 else 'NOT met'}]")

    if not args.no_cold:
        total, first, panda, continuous = cold_compile()
        print("(d) cold compile (empty kernel cache, fresh interpreter)")
        print(f"    whole process {total:.1f} s: import + first two-link sampled run {first:.1f} s, "
              f"first Panda run {panda:.1f} s, first continuous run {continuous:.1f} s   "
              f"[<= 60 s: {'met' if total <= 60 else 'NOT met'}]")
    return print_checks(args.repeat)


def print_checks(repeat):
    t_with, t_without, alone, status, rows = checks_overhead(max(repeat, 7))
    extra = t_with / t_without - 1.0
    share = alone / t_without
    print("(e) status + saturation checks, physical AF-STSMC, sampled 10 kHz, 10 s "
          f"({rows} output rows, status {status})")
    print(f"    run + records: with checks {t_with * 1e3:7.1f} ms   without {t_without * 1e3:7.1f} "
          f"ms   ratio {t_with / t_without:.4f} ({100 * extra:+.2f} %)")
    print(f"    the checks alone on the result: {alone * 1e6:.0f} µs = {100 * share:.3f} % of the "
          f"run   [<= 2 %: {'met' if share <= 0.02 else 'NOT met'}]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
