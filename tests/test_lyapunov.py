"""The Lyapunov and reaching view (`smcarm.lyapunov`): the super-twisting reaching bound
against the algorithm simulated on its own and against Moreno & Osorio's closed form,
the gain condition refused before anything runs, the bound on an arm whose joint
meets its assumptions, and the thesis's Lyapunov function where its proof holds."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

import smcarm
from smcarm import lyapunov

from cli_helpers import call as run_cli


def simulated_convergence(k1, k2, x1, x2, rho, dt=2e-5, t_end=20.0):
    """When the super-twisting algorithm under perturbation ``rho(t, x1, x2)`` first
    reaches |x1| <= 1e-8, |x2| <= 1e-4: explicit Euler at ``dt``, many perturbations at
    once (arrays)."""
    x1, x2 = np.array(x1, dtype=float), np.array(x2, dtype=float)
    done = np.full(x1.shape, math.inf)
    t = 0.0
    while t < t_end and np.any(np.isinf(done)):
        arrived = (np.abs(x1) <= 1e-8) & (np.abs(x2) <= 1e-4) & np.isinf(done)
        done[arrived] = t
        r = rho(t, x1, x2)
        dx1 = -k1 * np.sqrt(np.abs(x1)) * np.sign(x1) + x2
        dx2 = -k2 * np.sign(x1) + r
        x1, x2, t = x1 + dt * dx1, x2 + dt * dx2, t + dt
    return done


@pytest.mark.parametrize("k1, k2, L, x1, x2", [
    (3.0, 2.0, 1.0, 0.5, -1.0),
    (2.5, 2.0, 1.0, -1.0, 0.5),
    (2.0, 1.0, 0.0, 1.0, 1.0),
])
def test_the_bound_holds_for_every_perturbation_simulated(k1, k2, L, x1, x2):
    bound = lyapunov.sta_reaching_bound(k1, k2, L, x1, x2)
    assert math.isfinite(bound.time) and bound.why == ""
    kinds = [lambda t, a, b: 0.0 * a,
             lambda t, a, b: L + 0.0 * a,
             lambda t, a, b: -L + 0.0 * a,
             lambda t, a, b: L * np.sign(a),       # pushes x2 away from where it must go
             lambda t, a, b: -L * np.sign(b),
             lambda t, a, b: L * np.sin(5.0 * t) + 0.0 * a]
    got = np.array([simulated_convergence(k1, k2, [x1], [x2], rho)[0] for rho in kinds])
    assert np.all(np.isfinite(got))
    assert np.all(got <= bound.time), (got, bound.time)
    # and it is a bound of the right size, not a number that holds by being huge
    assert bound.time <= 4.0 * got.max()


def test_the_bound_is_no_worse_than_moreno_and_osorio_closed_form():
    """Unperturbed, the paper's P = ½[[4k2 + k1², −k1], [−k1, 2]] and Q = (k1/2)[[2k2 +
    k1², −k1], [−k1, 1]] give T = 2 V^½(x0) / γ, γ = λmin(Q) λmin(P)^½ / λmax(P); the
    least bound over P, with γ exact for each P, is at most that."""
    for k1, k2, x1, x2 in [(2.0, 1.0, 1.0, 1.0), (1.5, 1.1, 1.0, 0.0), (5.0, 3.0, -0.2, 0.7)]:
        P = 0.5 * np.array([[4 * k2 + k1 ** 2, -k1], [-k1, 2.0]])
        Q = 0.5 * k1 * np.array([[2 * k2 + k1 ** 2, -k1], [-k1, 1.0]])
        lp, lq = np.linalg.eigvalsh(P), np.linalg.eigvalsh(Q)
        zeta = np.array([math.copysign(math.sqrt(abs(x1)), x1), x2])
        closed = 2 * math.sqrt(zeta @ P @ zeta) / (lq[0] * math.sqrt(lp[0]) / lp[-1])
        ours = lyapunov.sta_reaching_bound(k1, k2, 0.0, x1, x2).time
        exact = simulated_convergence(k1, k2, [x1], [x2], lambda t, a, b: 0.0 * a)[0]
        assert exact <= ours <= closed * (1 + 1e-9), (exact, ours, closed)


def test_no_bound_where_the_integral_gain_cannot_beat_the_perturbation():
    got = lyapunov.sta_reaching_bound(3.0, 1.0, 1.0, 1.0, 0.0)
    assert got.time == math.inf and "k2 > L" in got.why
    # and indeed rho = L sgn(x1) holds x2 where it starts: from x2(0) > 0, x1 settles
    # at (x2 / k1)² > 0 instead of reaching 0
    assert simulated_convergence(3.0, 1.0, [1.0], [0.5], lambda t, a, b: np.sign(a),
                                 t_end=5.0)[0] == math.inf


@pytest.mark.parametrize("cls", [smcarm.STSMC, smcarm.AFSTSMC])
def test_gains_that_break_the_super_twisting_condition_are_refused(cls):
    with pytest.raises(ValueError, match=r"k_int must exceed perturbation_bound.*k_int 2 "
                                         r"<= perturbation_bound 5"):
        cls(k_sqrt=1.0, k_int=2.0, perturbation_bound=5.0)
    with pytest.raises(ValueError, match=r"k_sqrt must be > 0 .*\(joint 2\)"):
        cls(k_sqrt=(1.0, 0.0), k_int=10.0, perturbation_bound=5.0)
    cls(k_sqrt=1.0, k_int=6.0, perturbation_bound=5.0)  # met: accepted


def test_the_condition_is_refused_in_one_line_before_anything_runs(tmp_path, no_simulation):
    code, out, err = run_cli(["run", "physical", "--controller", "stsmc", "--out",
                              str(tmp_path / "o"), "--set",
                              "controllers.stsmc.perturbation_bound=60"])
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "controllers.stsmc.k_int must exceed perturbation_bound" in lines[0]
    assert not (tmp_path / "o").exists()


ONE_JOINT = """\
<?xml version="1.0"?>
<robot name="one">
  <link name="base"/>
  <link name="arm">
    <inertial>
      <origin xyz="0.25 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="arm"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
  </joint>
</robot>
"""


#: gains 3, 2 per unit of inertia against a perturbation rate of at most 1 rad/s³
SUPER_TWISTING = """\
[controllers.stsmc]
c = 5.0
units = "acceleration"
k_sqrt = 3.0
k_int = 2.0
perturbation_bound = 1.0
"""


def one_joint_scenario(folder, controllers: str, disturbance: float):
    """A joint about the vertical: constant inertia 0.1 + 2 · 0.25² = 0.225 kg·m², no
    gravity, no Coulomb terms -- the super-twisting algorithm exactly, in s."""
    (folder / "one.urdf").write_text(ONE_JOINT)
    path = folder / "one.toml"
    path.write_text(textwrap.dedent(f"""\
        name = "one-joint"
        [arm]
        urdf = "one.urdf"
        [initial]
        q = [0.2]
        [reference]
        kind = "sinusoid"
        amplitude = [0.0]
        [disturbance]
        kind = "sinusoid"
        amplitude = [{disturbance!r}]
        frequency = 0.5
        [simulation]
        t_final = 6.0
        """) + textwrap.dedent(controllers))
    return path


def test_an_arm_joint_that_meets_the_assumptions_reaches_within_the_bound(tmp_path):
    m = 0.225
    # tau_d = a sin(π t): its rate is at most π a = L M with L = 1 rad/s³
    path = one_joint_scenario(tmp_path, SUPER_TWISTING, m / math.pi)
    sc = smcarm.load_scenario(path)
    arm = sc.plant
    assert np.allclose(arm.mass_matrix([0.0]), m) and np.allclose(arm.mass_matrix([1.3]), m)
    result = smcarm.simulate_scenario(sc, "stsmc")
    (view,) = lyapunov.reaching(sc, "stsmc", result)
    assert view.s0 == pytest.approx(1.0)          # c e(0) = 5 · 0.2
    assert math.isfinite(view.bound.time) and view.bound.why == ""
    assert 0.0 < view.time <= view.bound.time
    # the bound comes from the acceleration-unit gains: those of the law itself
    direct = lyapunov.sta_reaching_bound(3.0, 2.0, 1.0, 1.0, 0.0)
    assert view.bound.time == pytest.approx(direct.time, rel=0.02)


def test_the_report_shows_the_reaching_view(tmp_path):
    path = one_joint_scenario(tmp_path, SUPER_TWISTING + "[controllers.ctc]\n", 0.225 / math.pi)
    out = tmp_path / "out"
    code, _, err = run_cli(["compare", str(path), "--out", str(out)])
    assert code == 0, err
    md = (out / "report.md").read_text()
    section = md.split("## Reaching and Lyapunov")[1].split("\n## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| stsmc")]
    assert len(rows) == 1 and rows[0].rstrip().endswith("| yes |")
    assert "| ctc" not in section        # computed torque has no sliding variable
    assert (out / "figures" / "phase_portrait.png").stat().st_size > 10_000


def test_the_composite_lyapunov_function_decreases_where_its_proof_holds(tmp_path):
    """AF-SMC with a boundary layer on a constant-inertia joint without friction or
    disturbance: θ* = 0 represents the friction exactly (ω = 0), and 4.28 gives
    V̇ = −K s sat(s/φ) <= 0 along the continuous-time solution."""
    path = one_joint_scenario(tmp_path, """\
        [controllers.afsmc]
        c = 5.0
        K = 0.5
        phi = 0.05
        gamma = 0.1
        theta0 = 0.3
        basis = "text"
        """, 0.0)
    sc = smcarm.load_scenario(path, ["simulation.mode=continuous", "simulation.rtol=1e-10",
                                     "simulation.atol=1e-12"])
    result = smcarm.simulate_scenario(sc, "afsmc")
    tr = lyapunov.composite_lyapunov(sc, "afsmc", result)
    assert np.all(tr.theta_star == 0.0) and np.all(tr.residual == 0.0)
    assert tr.V_theta[0] == pytest.approx(0.5 * 0.1 * 5 * 0.3 ** 2)
    assert tr.V_s[-1] < 1e-3 * tr.V_s[0]      # s reaches its boundary layer and stays
    assert np.max(np.diff(tr.V)) <= 1e-9 * tr.V[0]
    # the weights' part is what the proof needs: without it V rises where s meets 0
    assert np.max(np.diff(tr.V_s)) > 1e-6 * tr.V[0]


def test_the_composite_lyapunov_function_is_only_for_adaptive_fuzzy_laws():
    sc = smcarm.load_scenario("physical")
    result = smcarm.simulate_scenario(sc, "stsmc")
    assert lyapunov.composite_lyapunov(sc, "stsmc", result) is None
    view = lyapunov.reaching(sc, "stsmc", result)   # no perturbation bound: no bound
    assert [v.bound for v in view] == [None, None]
    assert [v.time for v in view] == [result.metric("reaching_time", j) for j in (1, 2)]
