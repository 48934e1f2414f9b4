"""ModelOptions: validation with clear messages, round trips, the packed parameter array."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from uavcore.errors import InvalidOptionError
from uavcore.model import options as O
from uavcore.model.options import FAITHFUL, ModelOptions


def test_faithful_defaults_are_the_benchmark_constants() -> None:
    assert FAITHFUL.weights == (5.0, 1.0, 10.0, 1.0)
    assert FAITHFUL.turning_max == FAITHFUL.climb_max == 45.0
    assert FAITHFUL.j_pen is None and not FAITHFUL.extended


@pytest.mark.parametrize(("kw", "needle"), [
    ({"weights": (1.0, 2.0)}, "weights"),
    ({"weights": (1.0, -2.0, 0.0, 0.0)}, "weights"),
    ({"weights": (1.0, math.nan, 0.0, 0.0)}, "weights"),
    ({"weights": "abcd"}, "weights"),
    ({"turning_max": -1.0}, "turning_max"),
    ({"climb_max": 181.0}, "climb_max"),
    ({"climb_max": math.nan}, "climb_max"),
    ({"j_pen": 0.0}, "j_pen"),
    ({"j_pen": math.nan}, "j_pen"),
    ({"j_pen": "big"}, "j_pen"),
    ({"clearance_margin": -1.0}, "clearance_margin"),
    ({"clearance_margin": math.inf}, "clearance_margin"),
    ({"clearance_samples": 0}, "clearance_samples"),
    ({"clearance_samples": 2.5}, "clearance_samples"),
    ({"terrain_clearance": "yes"}, "terrain_clearance"),
    ({"finite_height_threats": 1}, "finite_height_threats"),
])
def test_invalid_options_name_the_bad_input(kw: dict, needle: str) -> None:
    with pytest.raises(InvalidOptionError, match=needle):
        ModelOptions(**kw)


def test_round_trip_through_json() -> None:
    opt = ModelOptions(weights=(1, 2, 3, 4), turning_max=30, j_pen=5e3, terrain_clearance=True,
                       clearance_margin=5.0, clearance_samples=20.0, finite_height_threats=True)
    assert opt.extended and isinstance(opt.clearance_samples, int)
    back = ModelOptions.from_dict(json.loads(json.dumps(opt.to_dict())))
    assert back == opt
    assert ModelOptions.from_dict(ModelOptions(j_pen=math.inf).to_dict()).j_pen == math.inf


def test_from_dict_rejects_unknown_keys() -> None:
    with pytest.raises(InvalidOptionError, match="turnig_max"):
        ModelOptions.from_dict({"turnig_max": 30.0})


def test_pack_layout() -> None:
    opt = ModelOptions(weights=(1, 2, 3, 4), turning_max=30, climb_max=60, terrain_clearance=True,
                       clearance_margin=7.0, clearance_samples=5, finite_height_threats=True)
    p = opt.pack(xmin=1, xmax=900, ymin=1, ymax=800, zmin=100, zmax=200, drone_size=1, danger_dist=10, j_pen=1e4)
    assert p.shape == (O.P_LEN,) and p.dtype == np.float64
    assert (p[[O.P_XMIN, O.P_XMAX, O.P_YMIN, O.P_YMAX, O.P_ZMIN, O.P_ZMAX]] == [1, 900, 1, 800, 100, 200]).all()
    assert (p[[O.P_DRONE, O.P_DANGER, O.P_JPEN]] == [1, 10, 1e4]).all()
    assert (p[[O.P_W1, O.P_W2, O.P_W3, O.P_W4]] == [1, 2, 3, 4]).all()
    assert (p[[O.P_TURN_MAX, O.P_CLIMB_MAX]] == [30, 60]).all()
    assert (p[[O.P_CLEARANCE, O.P_CLEAR_MARGIN, O.P_CLEAR_SAMPLES, O.P_FINITE_THREATS]] == [1, 7, 5, 1]).all()
    # the j_pen override wins over the instance's
    q = ModelOptions(j_pen=math.inf).pack(xmin=1, xmax=2, ymin=1, ymax=2, zmin=0, zmax=1, drone_size=1,
                                          danger_dist=0, j_pen=1e4)
    assert q[O.P_JPEN] == math.inf and q[O.P_CLEARANCE] == 0 and q[O.P_FINITE_THREATS] == 0
