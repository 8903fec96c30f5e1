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
