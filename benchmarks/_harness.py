"""The timing harness: smcarm's side of the benchmark and the comparison with the baseline.

`smcarm_setup` builds the benchmarked plant and controllers from the package presets and
refuses to run if they no longer hold the gains `_baselines` transcribes; `time_smcarm`
times `smcarm.simulate`; `row` compares one smcarm run with one baseline run (speed-up,
IAE to 3 significant figures, trajectory deviation) and the ``*_target`` functions
judge the issue's targets; `measure_startup` times import + first simulate in a fresh
interpreter.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np

from _baselines import CENTRES, COULOMB, EPS, GAINS, GAMMA, GRID, M1, M2, R1, R2, SIGMA, THETA0, VISCOUS

TARGET_SAMPLED_S = 10e-3   # sampled-data 10-s run, per controller
TARGET_SAMPLED_RATIO = 300.0
TARGET_CONTINUOUS_RATIO = 100.0

def smcarm_setup():
    import smcarm
    arm = smcarm.thesis.arm("thesis-code")
    friction = smcarm.thesis.friction()
    ctrls = {
        "smc": smcarm.SMC.preset("table-5.4"),
        "stsmc": smcarm.STSMC.preset("table-5.4"),
        "afsmc": smcarm.AFSMC.preset("table-5.4", basis=smcarm.FuzzyBasis.code()),
        "afstsmc": smcarm.AFSTSMC.preset("appendix"),
    }
    check_gains(arm, friction, ctrls)
    return smcarm, arm, friction, ctrls


def check_gains(arm, friction, ctrls):
    """Refuse to compare if the package's presets no longer hold the transcribed gains."""
    problems = []

    def want(what, got, expected):
        if not np.allclose(np.atleast_1d(got).astype(float), expected, rtol=1e-12, atol=0):
            problems.append(f"{what}: package has {got}, baseline uses {expected}")

    want("arm masses", arm.masses, [M1, M2])
    want("arm lengths", arm.lengths, [R1, R2])
    want("arm inertias", arm.inertias, [0.0, 0.0])
    want("friction viscous", friction.viscous, [VISCOUS] * 2)
    want("friction coulomb", friction.coulomb, [COULOMB] * 2)
    if arm.model != "thesis-code" or friction.law != "sgn":
        problems.append(f"model {arm.model!r}, friction law {friction.law!r}")
    for name, c in ctrls.items():
        g = GAINS[name]
        if getattr(c, "quirks", ()):  # the thesis's variants of the laws have them
            problems.append(f"{name}: quirks {c.quirks} set")
        for field in ("c", "K", "k_sqrt", "k_int"):
            if field in g:
                want(f"{name}.{field}", getattr(c, field), [g[field]] * 2)
        if g.get("fuzzy"):
            want(f"{name}.gamma", c.gamma, [GAMMA] * 2)
            want(f"{name}.theta0", c.theta0, [THETA0])
            want(f"{name}.basis.width", c.basis.width, [SIGMA])
            want(f"{name}.basis.epsilon", c.basis.epsilon, [EPS])
            want(f"{name}.basis.centres", c.basis.centres, CENTRES)
    if problems:
        raise SystemExit("baseline transcription out of date with the package presets:\n  "
                         + "\n  ".join(problems))


def perturbed_iae(smcarm, arm, friction, ctrl, settings, horizon, deltas):
    """IAE per joint of the runs from q1(0) = ±delta (rad) for each delta: how far
    rounding-size changes of the initial state move the index (the loop's sensitivity)."""
    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", smcarm.SolverWarning)
        for d in [x for delta in deltas for x in (delta, -delta)]:
            r = smcarm.simulate(arm, ctrl, friction=friction, settings=settings, t_final=horizon,
                                x0=[d, 0.0, 0.0, 0.0])
            out.append([r.metric("IAE", j, "0.05") for j in (1, 2)])
    return out


def time_smcarm(smcarm, arm, friction, ctrl, settings, horizon, repeat, budget):
    """Best wall time of ``simulate`` over up to ``repeat`` runs (at least one, stopping
    once ``budget`` seconds are spent) after an untimed warm-up on a short run."""
    warm_t = GRID if settings.mode == "continuous" else 0.01
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", smcarm.SolverWarning)
        smcarm.simulate(arm, ctrl, friction=friction, settings=settings, t_final=warm_t)
        times = []
        spent = 0.0
        while len(times) < repeat and (not times or spent < budget):
            t0 = time.perf_counter()
            r = smcarm.simulate(arm, ctrl, friction=friction, settings=settings, t_final=horizon)
            dt = time.perf_counter() - t0
            times.append(dt)
            spent += dt
    return dict(wall_s=min(times), wall_all_s=times, evaluations=r.stats["evaluations"],
                steps=r.stats["steps"], rejected=r.stats["rejected"],
                collapsed_steps=r.stats["collapsed_steps"], status=r.status, ok=r.ok,
                t_end_s=float(r.t[-1]) if len(r.t) else 0.0,
                message=r.message, iae=[r.metric("IAE", j, "0.05") for j in (1, 2)],
                iae_dense=[float(x) for x in r.integral("IAE")], t=r.t, q=r.q)


# ======================================================================================
# comparison
# ======================================================================================

def tol_3sf(a: float, b: float) -> float:
    """Half a unit of the third significant figure of the larger of |a|, |b|."""
    big = max(abs(a), abs(b))
    return 0.0 if big == 0.0 else 0.5 * 10.0 ** (math.floor(math.log10(big)) - 2)


def agree_3sf(a: float, b: float) -> bool:
    """|a − b| within half a unit of the third significant figure of the larger."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return False
    return abs(a - b) <= tol_3sf(a, b)


def verdicts(ours_iae, base_iae, alternatives):
    """Per joint: "=" equal to 3 s.f.; "~" different, but the index is not reproducible
    to 3 s.f. under rounding; "≠" a difference that rounding does not explain.

    ``alternatives`` are (reference IAE, IAE of a rounding-level variant) pairs: smcarm
    from a q1(0) moved by 1e-15..1e-9 rad, and the baseline written in the other style.
    Their largest change is the spread; "~" when the smcarm-baseline difference is at
    most 3 spreads, i.e. of the size rounding alone produces."""
    out = []
    for j, (a, b) in enumerate(zip(ours_iae, base_iae)):
        if agree_3sf(a, b):
            out.append("=")
            continue
        spread = max((abs(alt[j] - ref[j]) for ref, alt in alternatives), default=0.0)
        out.append("~" if abs(a - b) <= 3.0 * spread else "≠")
    return out


def max_deviation(ours, base):
    """max |q_smcarm − q_baseline| over the common 1 ms samples."""
    n = min(len(ours["t"]), len(base["t"]))
    if n == 0 or not np.allclose(ours["t"][:n], base["t"][:n], atol=1e-9):
        return math.nan
    return float(np.max(np.abs(ours["q"][:n] - base["q"][:n])))


def row(controller, mode, setting, horizon, ours, base=None, baseline_kind=None, target=None,
        perturbed=None, other=None):
    r = dict(controller=controller, mode=mode, setting=setting, horizon_s=horizon,
             ours={k: v for k, v in ours.items() if k not in ("t", "q")})
    if base is not None:
        r["baseline_kind"] = baseline_kind
        r["baseline"] = {k: v for k, v in base.items() if k not in ("t", "q")}
        r["ratio"] = base["wall_s"] / ours["wall_s"]
        r["ratio_per_evaluation"] = ((base["wall_s"] / base["evaluations"])
                                     / (ours["wall_s"] / ours["evaluations"]))
        r["iae_agree_3sf"] = [agree_3sf(a, b) for a, b in zip(ours["iae"], base["iae"])]
        alternatives = [(ours["iae"], p) for p in perturbed or []]
        if perturbed is not None:
            r["ours_iae_perturbed_q1_0"] = perturbed
        if other is not None:
            r["baseline_other_style"] = {k: v for k, v in other.items() if k not in ("t", "q")}
            alternatives.append((base["iae"], other["iae"]))
        r["iae_verdict"] = verdicts(ours["iae"], base["iae"], alternatives)
        r["max_q_deviation_rad"] = max_deviation(ours, base)
    if target is not None:
        r["target"] = target
    return r


def sampled_target(ours_10s, r):
    """Sampled: 10-s run <= 10 ms and >= 300x the plain fixed-step loop."""
    reasons = []
    if ours_10s is not None and ours_10s["wall_s"] > TARGET_SAMPLED_S:
        reasons.append(f"{ours_10s['wall_s'] * 1e3:.1f} ms > 10 ms")
    if "ratio" in r and r["ratio"] < TARGET_SAMPLED_RATIO:
        reasons.append(f"ratio {r['ratio']:.0f} < 300")
    return dict(met=not reasons, reasons=reasons)


def continuous_target(r):
    """Continuous: >= 100x solve_ivp at equal tolerance, IAE equal to 3 s.f."""
    reasons = []
    if r["ratio"] < TARGET_CONTINUOUS_RATIO:
        reasons.append(f"ratio {r['ratio']:.0f} < 100")
    if not all(r["iae_agree_3sf"]):
        reasons.append("IAE differs at 3 s.f." + (" (rounding-sensitive)"
                                                   if "≠" not in r["iae_verdict"] else ""))
    if not (r["ours"]["ok"] and r["baseline"]["ok"]):
        reasons.append("a run did not complete")
    return dict(met=not reasons, reasons=reasons)


def check_mismatch(ours, base, perturb, other_baseline, no_cross_check, progress):
    """Sensitivity evidence for a comparison whose IAE differs at 3 s.f.: smcarm from
    perturbed initial states and, unless disabled, the baseline in the other style."""
    if all(agree_3sf(a, b) for a, b in zip(ours["iae"], base["iae"])):
        return None, None
    progress("  IAE differs at 3 s.f.: sensitivity reruns")
    return perturb(), (None if no_cross_check else other_baseline())


# ======================================================================================
# cold start
# ======================================================================================

STARTUP_CODE = r"""
import json, sys, time, warnings
t0 = time.perf_counter()
import smcarm
t1 = time.perf_counter()
arm, fr = smcarm.thesis.arm("thesis-code"), smcarm.thesis.friction()
c = smcarm.SMC.preset("table-5.4")
warnings.simplefilter("ignore")
smcarm.simulate(arm, c, friction=fr, settings=smcarm.Sampled(rate=1000), t_final=0.05)
t2 = time.perf_counter()
smcarm.simulate(arm, c, friction=fr, settings=smcarm.Continuous(), t_final=0.05)
t3 = time.perf_counter()
from smcarm._cache import configure
print(json.dumps({"import_s": t1 - t0, "first_sampled_s": t2 - t1,
                  "first_continuous_s": t3 - t2, "total_s": t3 - t0,
                  "cache_dir": configure().as_posix()}))
"""


def startup(env_extra=None):
    env = {**os.environ, **(env_extra or {})}
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", STARTUP_CODE], env=env, capture_output=True,
                       text=True, timeout=1800)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        return dict(error=p.stderr.strip().splitlines()[-1] if p.stderr else "failed",
                    process_wall_s=wall)
    out = json.loads(p.stdout.strip().splitlines()[-1])
    out["process_wall_s"] = wall
    return out


def measure_startup(cold: bool):
    res = {}
    # The cache is keyed on a hash of the package sources: if they changed since the
    # last compile, the first fresh process compiles. Prime once, then measure.
    res["warm_prime"] = startup()
    res["warm"] = startup()
    if cold:
        with tempfile.TemporaryDirectory(prefix="smcarm-cold-") as d:
            res["cold"] = startup({"SMCARM_CACHE_DIR": d})
    return res
