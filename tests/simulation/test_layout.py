"""The packed arrays' declarations: blocks tile their array in declaration order, and
the kernels' start constants point where the Python side packs each field."""

import numpy as np
import pytest

from smcarm.simulation import estimators as est
from smcarm.simulation import kernel as k
from smcarm.simulation import layout as lay


def _tiles(slices, size):
    at = 0
    for s in slices:
        assert s.start == at and s.stop >= s.start
        at = s.stop
    assert at == size


@pytest.mark.parametrize("n, nc", [(1, 0), (2, 3), (7, 14)])
def test_state_and_row_blocks_tile_in_order(n, nc):
    for motors in (False, True):
        layout = lay.state_layout(n, nc, motors)
        assert list(layout) == [name for name, *_ in lay.STATE if motors or name != "drive"]
        _tiles(layout.values(), lay.state_size(n, nc, motors))
    row = lay.row_layout(n, nc)
    assert list(row) == ["t", *lay.SIGNALS, "integrals", "controller"]
    _tiles(row.values(), lay.row_size(n, nc))
    assert row["integrals"].stop - row["integrals"].start == lay.NQ * n
    assert row["controller"].stop - row["controller"].start == nc
    extra = lay.extra_layout(n, nc, True, True)
    _tiles([slice(0, lay.row_size(n, nc)), *extra.values()],
           lay.row_size(n, nc) + n * (len(lay.SENSOR_SIGNALS) + len(lay.MOTOR_SIGNALS)))


@pytest.mark.parametrize("n, nc", [(2, 0), (6, 4)])
def test_kernel_constants_are_the_declared_starts(n, nc):
    row, state = lay.row_layout(n, nc), lay.state_layout(n, nc, True)
    columns = dict(zip(["t", *lay.SIGNALS, "integrals", "controller"],
                       [k.COL_T, k.COL_Q, k.COL_DQ, k.COL_QD, k.COL_DQD, k.COL_TAU, k.COL_FHAT,
                        k.COL_FRICTION, k.COL_S, k.COL_INTS, k.COL_Z]))
    for name, where in columns.items():
        assert lay.at(where, n, nc) == row[name].start
    for name, where in zip(("q", "dq", "controller", "integrals", "drive"),
                           (k.X_Q, k.X_DQ, k.X_Z, k.X_INTS, k.X_DRIVE)):
        assert lay.at(where, n, nc) == state[name].start
    assert lay.at(lay.ROW_END, n, nc) == lay.row_size(n, nc)


@pytest.mark.parametrize("disturbance", [False, True])
def test_ekf_pack_starts_read_what_the_pack_holds(disturbance):
    n = 3
    f = est.EKF(measurement_std=(0.1, 0.2, 0.3), accel_std=(1.0, 2.0, 3.0),
                disturbance=disturbance, disturbance_std=(4.0, 5.0, 6.0),
                velocity_std0=7.0, disturbance_std0=8.0)
    ep = f.pack(n, 1e-3)
    assert ep[est.E_M] == (3 if disturbance else 2) * n
    assert ep[est.E_DIST] == float(disturbance)
    np.testing.assert_array_equal(ep[est.E_R:est.E_R + n], np.square([0.1, 0.2, 0.3]))
    qa = est.E_QA_AT[0] * n + est.E_QA_AT[1]
    qd = est.E_QD_AT[0] * n + est.E_QD_AT[1]
    np.testing.assert_array_equal(ep[qa:qa + n], [1.0, 4.0, 9.0])
    np.testing.assert_array_equal(ep[qd:qd + n], [16.0, 25.0, 36.0])
    assert ep[est.E_VAR_DQ0_AT[0] * n + est.E_VAR_DQ0_AT[1]] == 49.0
    assert ep[est.E_VAR_D0_AT[0] * n + est.E_VAR_D0_AT[1]] == 64.0
    assert ep.size == est.E_VAR_D0_AT[0] * n + est.E_VAR_D0_AT[1] + 1


# --- the model and reference packs (smcarm._packing) -----------------------------------

def test_starts_count_each_coefficient_and_refuse_a_name_twice():
    from smcarm._packing import index, pack, starts
    where = starts((("a", 0, 1), ("b", 2, 0), ("c", 1, 3)), head=4)
    assert where == {"a": (0, 4), "b": (0, 5), "c": (2, 5), "end": (3, 8)}
    assert [index(where[name], 5) for name in ("a", "b", "c", "end")] == [4, 5, 15, 23]
    with pytest.raises(ValueError, match="'a'"):
        starts((("a", 1, 0), ("a", 0, 1)))
    with pytest.raises(ValueError, match="'end'"):
        starts((("end", 1, 0),))
    blocks = (("a", 0, 1), ("b", 1, 0))
    np.testing.assert_array_equal(pack(blocks, 2, a=7, b=(1, 2)), [7, 1, 2])
    with pytest.raises(ValueError, match="block 'b' has 3 entries, its declaration 2"):
        pack(blocks, 2, a=7, b=(1, 2, 3))
    with pytest.raises(ValueError, match="no value for block 'b'"):
        pack(blocks, 2, a=7)
    with pytest.raises(ValueError, match="no block named"):
        pack(blocks, 2, a=7, b=(1, 2), c=3)


def _at(pack, where, n, size=1):
    from smcarm._packing import index
    i = index(where, n)
    return pack[i:i + size]


@pytest.mark.parametrize("n", [1, 3])
def test_friction_pack_holds_each_field_where_the_kernel_reads_it(n):
    from smcarm.model import friction as fr
    f = fr.Friction(viscous=tuple(range(1, n + 1)), coulomb=tuple(range(10, 10 + n)),
                    law="tanh", epsilon=0.25)
    fp = f.pack(n)
    assert fp.size == fr.F_END[0] * n + fr.F_END[1]
    assert _at(fp, fr.F_LAW, n)[0] == fr.TANH and _at(fp, fr.F_EPSILON, n)[0] == 0.25
    np.testing.assert_array_equal(_at(fp, fr.F_VISCOUS, n, n), f.viscous)
    np.testing.assert_array_equal(_at(fp, fr.F_COULOMB, n, n), f.coulomb)
    # and the kernel reads them: F_j = b_j dq + f_j tanh(dq / eps)
    dq = np.linspace(-1.0, 1.0, n)
    np.testing.assert_allclose(f.torque(dq), np.array(f.viscous) * dq
                               + np.array(f.coulomb) * np.tanh(dq / 0.25), rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", ["sinusoid", "step", "noise"])
def test_disturbance_pack_holds_each_field_where_the_kernel_reads_it(kind):
    from smcarm.model import disturbance as di
    n = 3
    d = di.Disturbance(kind=kind, amplitude=(1.0, -2.0, 3.0), frequency=2.5, phase=0.5,
                       start=0.75, seed=4)
    dp = d.pack(n)
    end = di.D_END if kind == "noise" else di.starts(di.PACK)["end"]
    assert dp.size == end[0] * n + end[1]
    assert _at(dp, di.D_KIND, n)[0] == di.KINDS[kind]
    assert _at(dp, di.D_FREQUENCY, n)[0] == 2.5
    assert _at(dp, di.D_PHASE, n)[0] == (0.75 if kind == "step" else 0.5)
    np.testing.assert_array_equal(_at(dp, di.D_AMPLITUDE, n, n), d.amplitude)
    if kind == "noise":
        m = di.NOISE_TERMS
        f = _at(dp, di.D_TERMS_FREQUENCY, n, m)
        assert np.all((f > 0) & (f <= 2.5)) and np.all(np.diff(f) > 0)
        np.testing.assert_array_equal(_at(dp, di.D_OMEGA, n, m), 2 * np.pi * f)
        assert np.isnan(_at(dp, di.D_GRID, n)[0]) and np.isnan(_at(dp, di.D_TIME, n)[0])
    if kind == "step":
        assert list(d.torque(0.7, n)) == [0, 0, 0] and list(d.torque(0.75, n)) == [1, -2, 3]


def test_reference_packs_hold_each_field_where_the_kernel_reads_it():
    import smcarm
    from smcarm.control import references as r
    n = 3
    s = r.Sinusoid(amplitude=(0.1, 0.2, 0.3), frequency=(1.0, 2.0, 3.0), phase=(0.0, 0.5, 1.0),
                   offset=(-1.0, 0.0, 1.0))
    rp = s.pack(n=n)
    assert rp[r.KIND_AT] == r.SINUSOID and rp[r.JOINTS_AT] == n
    for name, where in zip(("amplitude", "frequency", "phase", "offset"),
                           (r.S_AMPLITUDE, r.S_FREQUENCY, r.S_PHASE, r.S_OFFSET)):
        np.testing.assert_array_equal(_at(rp, where, n, n), getattr(s, name))
    t = 0.3
    q = s.evaluate(t, n=n)[0]
    np.testing.assert_allclose(q[:n], np.array(s.offset) + np.array(s.amplitude)
                               * np.sin(np.array(s.frequency) * t + np.array(s.phase)), atol=1e-15)
    step = r.Step(initial=(1.0, 2.0, 3.0), final=(4.0, 5.0, 6.0), time=0.5)
    rp = step.pack(n=n)
    assert _at(rp, r.ST_TIME, n)[0] == 0.5
    assert list(step.evaluate(0.4, n=n)[0][:n]) == [1, 2, 3]
    assert list(step.evaluate(0.5, n=n)[0][:n]) == [4, 5, 6]
    quintic = r.Quintic(start=(0.0, 1.0, 2.0), end=(1.0, 1.0, 0.0), t0=0.5, duration=2.0)
    rp = quintic.pack(n=n)
    np.testing.assert_array_equal(_at(rp, r.Q_STOP, n, n), quintic.end)
    assert (_at(rp, r.Q_T0, n)[0], _at(rp, r.Q_DURATION, n)[0]) == (0.5, 2.0)
    np.testing.assert_allclose(quintic.evaluate(1.5, n=n)[0][:n], [0.5, 1.0, 1.0], atol=1e-15)
    arm = smcarm.Arm.planar(masses=(1.0, 1.0), lengths=(1.0, 0.8))
    circle = r.CartesianCircle(centre=(1.0, 0.5), radius=0.2, rate=2.0, phase=0.1)
    rp = circle.pack(arm)
    np.testing.assert_array_equal(_at(rp, r.C_LENGTHS, 2, 2), (1.0, 0.8))
    line = r.CartesianLine(start=(1.2, 0.3), end=(0.6, 1.0), t0=0.0, duration=2.0, elbow="up")
    rp = line.pack(arm)
    np.testing.assert_array_equal(_at(rp, r.L_STOP, 2, 2), (0.6, 1.0))
    assert _at(rp, r.L_ELBOW, 2)[0] == r.ELBOWS["up"]
    # each path's joints reach its own point through forward kinematics
    for path, t, point in ((circle, 0.4, (1.0 + 0.2 * np.cos(0.9), 0.5 + 0.2 * np.sin(0.9))),
                           (line, 2.0, (0.6, 1.0))):
        q1, q2 = path.evaluate(t, arm)[0][:2]
        np.testing.assert_allclose((np.cos(q1) + 0.8 * np.cos(q1 + q2),
                                    np.sin(q1) + 0.8 * np.sin(q1 + q2)), point, atol=1e-12)


def test_a_reference_without_arm_or_n_takes_its_joints_from_its_own_values():
    from smcarm.control import references as r
    assert r.Sinusoid(amplitude=(0.1, 0.2, 0.3)).pack()[r.JOINTS_AT] == 3
    with pytest.raises(ValueError, match="give the arm or n"):
        r.Sinusoid(amplitude=0.1, frequency=1.0).pack()
