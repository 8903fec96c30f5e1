"""The path to hardware, timed: the deployable controller, the measurement chain, MuJoCo.

    python benchmarks/bench_hardware.py            # ~1 minute on 2 cores, kernels cached
    python benchmarks/bench_hardware.py --quick    # fewer repeats

Prints three tables, each with its ratios:

1. `DiscreteController.step` per call from Python, and `step_many` per sample (the
   same compiled step in one compiled loop): their difference is the Python call
   overhead (target: <= 10 us per `step` for AF-STSMC).
2. The sampled-data loop with the measurement chain (encoder + difference, encoder +
   EKF, with and without the disturbance state, delay + jitter) and with motors in
   the loop (voltage drive, current loop, current loop + encoder + EKF) against the
   plain loop: the cost factor of each.
3. The MuJoCo plant (`smcarm.backends.mujoco_plant`, Python around ``mj_step``)
   against smcarm's compiled plant, one run each at the same controller rate.

Each time is the best of several repeats (``time.perf_counter``), after a warm-up
call, so compilation is excluded. Nothing fails when a target is missed.
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import time

import numpy as np

import smcarm
from smcarm import DiscreteController, Sampled, simulate
from smcarm.simulation.drive import Motors
from smcarm.simulation.estimators import EKF
from smcarm.simulation.sensors import Sensors


def best(fn, repeats):
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def deploy_table(repeats):
    print("\n1. DiscreteController: Python call vs compiled loop (us)")
    print(f"{'arm':8s} {'controller':10s} {'estimator':10s} {'step':>8s} {'step_many/sample':>17s} "
          f"{'overhead':>9s} {'target':>7s}")
    cases = [("thesis", smcarm.thesis.arm(), smcarm.thesis.reference())]
    panda = smcarm.load_scenario("panda")
    cases.append(("panda", panda.plant, panda.reference))
    for arm_name, arm, ref in cases:
        n = arm.n_joints
        ctrls = ([smcarm.SMC(), smcarm.AFSTSMC()] if arm_name == "thesis"
                 else [panda.controllers["smc"], panda.controllers["afstsmc"]])
        for c in ctrls:
            for estimator in (None, "difference", EKF(encoder_counts=4096)):
                dc = DiscreteController(c, arm, rate=1000.0, reference=ref, estimator=estimator)
                N = 20000
                t = np.arange(N) * 1e-3
                q = 0.1 * np.sin(t)[:, None] * np.ones(n)
                dq = 0.1 * np.cos(t)[:, None] * np.ones(n)
                qk, dqk = np.ascontiguousarray(q[5]), np.ascontiguousarray(dq[5])
                if estimator is None:
                    def one(dc=dc, qk=qk, dqk=dqk):
                        s = dc.step
                        for k in range(2000):
                            s(0.001 * k, qk, dqk)
                    def many(dc=dc, t=t, q=q, dq=dq):
                        dc.step_many(t, q, dq)
                else:
                    def one(dc=dc, qk=qk):
                        s = dc.step
                        for k in range(2000):
                            s(0.001 * k, qk)
                    def many(dc=dc, t=t, q=q):
                        dc.step_many(t, q)
                per_call = best(one, repeats) / 2000 * 1e6
                per_sample = best(many, repeats) / N * 1e6
                name = "none" if estimator is None else ("difference" if estimator == "difference" else "ekf")
                target = "<= 10" if c.name == "afstsmc" else ""
                ok = "" if not target else (" met" if per_call - per_sample <= 10 else " MISSED")
                print(f"{arm_name:8s} {c.name:10s} {name:10s} {per_call:8.2f} {per_sample:17.2f} "
                      f"{per_call - per_sample:9.2f} {target:>7s}{ok}")


def sensors_table(repeats):
    print("\n2. Sampled-data loop with the measurement chain and motors vs the plain loop "
          "(1 kHz, 10 s; ms)")
    print(f"{'arm':8s} {'controller':10s} {'chain':34s} {'ms':>8s} {'factor':>7s}  status")
    ekf = Sensors(encoder_counts=4096, velocity="ekf")
    # the current loop at 10 kHz (10 plant steps per sample) against the same plant steps
    motors = Motors(gear_ratio=20.0, drive="current", current_rate=10_000.0)
    chains = [("plain", None, None, 1),
              ("encoder", Sensors(encoder_counts=4096), None, 1),
              ("encoder + difference", Sensors(encoder_counts=4096, velocity="difference",
                                               cutoff=50.0), None, 1),
              ("encoder + EKF", ekf, None, 1),
              ("encoder + EKF + disturbance", Sensors(encoder_counts=4096, velocity="ekf",
                                                      ekf_disturbance=True), None, 1),
              ("delay 2 + jitter", Sensors(delay=2, jitter=1e-4), None, 1),
              ("plain, 10 substeps", None, None, 10),
              ("motors, voltage drive, 10 substeps", None, Motors(gear_ratio=20.0), 10),
              ("motors, current loop 10 kHz", None, motors, 10),
              ("motors + encoder + EKF", ekf, motors, 10)]
    phys = smcarm.load_scenario("physical")
    panda = smcarm.load_scenario("panda")
    for arm_name, sc, label in (("thesis", phys, "afstsmc"), ("panda", panda, "afstsmc")):
        c = sc.controllers[label]
        base = {}
        for name, s, m, sub in chains:
            out = []

            # the controller's model knows the rotors, as a scenario's [motors] gives it
            cm = c if m is None else dataclasses.replace(c, model=m.with_rotors(c.model))

            def go(s=s, m=m, sub=sub, out=out, cm=cm):
                out.append(simulate(sc.plant, cm, reference=sc.reference, friction=sc.friction,
                                    settings=Sampled(rate=1000.0, substeps=sub), t_final=10.0,
                                    sensors=s, motors=m, x0=sc.initial.state(sc.n_joints)))
            ms = best(go, repeats) * 1e3
            base.setdefault(sub, ms)
            print(f"{arm_name:8s} {c.name:10s} {name:34s} {ms:8.2f} {ms / base[sub]:7.2f}  "
                  f"{out[-1].status}")
        print("(factors against the plain loop with the same plant steps per sample)")


def mujoco_table(repeats):
    print("\n3. MuJoCo plant vs smcarm plant, one run (AF-STSMC, 1 kHz controller, 2 s; ms)")
    try:
        from smcarm.backends.mujoco_plant import simulate_mujoco
    except ImportError:
        print("MuJoCo not installed: skipped")
        return
    print(f"{'arm':8s} {'smcarm plant':>26s} {'MuJoCo plant':>30s} {'ms smcarm':>10s} {'ms MuJoCo':>10s} "
          f"{'factor':>7s}")
    for arm_name, sc in (("thesis", smcarm.load_scenario("physical")), ("ur5", smcarm.load_scenario("ur5")),
                         ("panda", smcarm.load_scenario("panda"))):
        c = sc.controllers["afstsmc"]
        kw = dict(reference=sc.reference, friction=sc.friction, t_final=2.0,
                  x0=sc.initial.state(sc.n_joints))
        for sub, step in ((1, 1e-3), (10, 1e-4)):
            a = best(lambda: simulate(sc.plant, c, settings=Sampled(rate=1000.0, substeps=sub), **kw),
                     repeats) * 1e3
            b = best(lambda: simulate_mujoco(sc.plant, c, settings=Sampled(rate=1000.0), timestep=step,
                                             integrator="RK4", **kw), max(1, repeats // 3)) * 1e3
            print(f"{arm_name:8s} {f'RK4, {sub} substep(s)':>26s} {f'RK4, timestep {step:g} s':>30s} "
                  f"{a:10.2f} {b:10.1f} {b / a:7.0f}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="fewer repeats")
    args = p.parse_args(argv)
    repeats = 3 if args.quick else 7
    print(f"smcarm {smcarm.__version__} on {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, numpy {np.__version__}")
    deploy_table(repeats)
    sensors_table(repeats)
    mujoco_table(repeats)


if __name__ == "__main__":
    main()
