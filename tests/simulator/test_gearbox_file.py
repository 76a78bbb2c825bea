"""Gearbox files of any parallel-axis train: kinematics, bearing orders, and every refusal."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from simulator.gearbox_file import GearboxFileError
from simulator.params import (
    REFERENCE_GEARBOX_PATH,
    gearbox_from_dict,
    gearbox_toml,
    load_gearbox,
    reference_gearbox,
)

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "gearboxes"

TWO_STAGE = {
    "input": {"shaft": "in", "speed_range_hz": [10.0, 50.0]},
    "stages": [
        {"name": "s1", "pinion_shaft": "in", "wheel_shaft": "mid", "teeth_pinion": 32,
         "teeth_wheel": 96, "normal_module_mm": 2.0, "face_width_mm": 20.0,
         "helix_angle_deg": 0.0, "normal_pressure_angle_deg": 20.0},
        {"name": "s2", "pinion_shaft": "mid", "wheel_shaft": "out", "teeth_pinion": 48,
         "teeth_wheel": 80, "normal_module_mm": 2.0, "face_width_mm": 20.0,
         "helix_angle_deg": 0.0, "normal_pressure_angle_deg": 20.0},
    ],
    "bearings": [{"name": "b1", "shaft": "in", "rolling_elements": 8,
                  "element_diameter_mm": 7.9375, "pitch_diameter_mm": 33.5026,
                  "contact_angle_deg": 0.0}],
    "sensor": {"shaft": "in", "direction_deg": 0.0},
    "tachometer": {"shaft": "in", "pulses_per_rev": 10, "channel": "tach"},
}


def _file(**changes):
    d = copy.deepcopy(TWO_STAGE)
    for path, value in changes.items():
        keys = path.split("__")
        tgt = d
        for k in keys[:-1]:
            tgt = tgt[int(k)] if isinstance(tgt, list) else tgt[k]
        if value is DROP:
            if isinstance(tgt, list):
                del tgt[int(keys[-1])]
            else:
                tgt.pop(keys[-1])
        else:
            tgt[keys[-1]] = value
    return d


DROP = object()


def test_two_stage_kinematics_and_bearing_orders():
    gb = gearbox_from_dict(TWO_STAGE)
    train = gb.train()
    assert_allclose([train.ratios[s] for s in ("in", "mid", "out")], [1.0, 1 / 3, 0.2])
    assert_allclose(train.mesh_hz(30.0), [960.0, 480.0])
    b = train.bearings[0]
    # ER-10K published orders: BPFO 3.05, BPFI 4.95, BSF 1.99, FTF 0.38
    assert_allclose([b.bpfo, b.bpfi, b.bsf, b.ftf], [3.052, 4.948, 1.992, 0.3815], atol=2e-3)
    assert gb.gear_pair.teeth_pinion == 32 and gb.stage_gearbox(1).gear_pair.teeth_pinion == 48
    assert train.tachometer.pulses_per_rev == 10 and not train.warnings


def test_file_round_trip_and_reference_unchanged():
    gb = gearbox_from_dict(TWO_STAGE, name="x")
    back = gearbox_from_dict(tomllib.loads(gearbox_toml(gb)), name="x")
    assert back == gb and back.model_hash() == gb.model_hash()
    ref = reference_gearbox()
    assert ref.layout is None and load_gearbox(REFERENCE_GEARBOX_PATH).model_hash() == \
        ref.model_hash()
    train = ref.train()  # the single stage of the reference file
    assert len(train.stages) == 1 and train.mesh_hz(73.0) == [73.0 * 36]


@pytest.mark.parametrize("name", ["phm09-spur", "phm09-helical"])
def test_examples_load(name):
    gb = load_gearbox(EXAMPLES / f"{name}.toml")
    train = gb.train()
    assert len(train.stages) == 2 and len(train.bearings) == 3
    # documented: stage-1 mesh = 2 x stage-2 mesh, output at f_in / 5
    m1, m2 = train.mesh_hz(30.0)
    assert_allclose(m1, 2 * m2) and assert_allclose(train.ratios["output"], 0.2)


def test_missing_geometry_is_a_warning_not_a_refusal():
    d = _file(stages__0__face_width_mm=DROP)
    gb = gearbox_from_dict(d)
    assert any("face_width_mm" in w for w in gb.train().warnings)
    assert gb.stage_gearbox(0).gear_pair.face_width_mm == gb.gear_pair.face_width_mm


REFUSALS = {
    "teeth": ({"stages__0__teeth_pinion": 5}, "teeth_pinion"),
    "same_shaft": ({"stages__0__wheel_shaft": "in"}, "both on shaft"),
    "missing_teeth": ({"stages__1__teeth_wheel": DROP}, "lacks `teeth_wheel`"),
    "unknown_stage_key": ({"stages__0__modul": 2.0}, "unknown key"),
    "two_speeds": ({"stages__1__wheel_shaft": "in"}, "another stage turns it"),
    "not_connected": ({"stages__1__pinion_shaft": "x"}, "not connected"),
    "input_unknown": ({"input__shaft": "nowhere"}, "carries no gear"),
    "speed_range": ({"input__speed_range_hz": [50.0, 10.0]}, "speed_range_hz"),
    "helix": ({"stages__0__helix_angle_deg": 60.0}, "helix_angle_deg"),
    "module": ({"stages__0__normal_module_mm": -1.0}, "normal_module_mm"),
    "dup_stage": ({"stages__1__name": "s1"}, "used twice"),
    "bearing_shaft": ({"bearings__0__shaft": "nowhere"}, "bearings[0].shaft"),
    "bearing_elements": ({"bearings__0__rolling_elements": 2}, "rolling_elements"),
    "bearing_diameters": ({"bearings__0__element_diameter_mm": 40.0}, "smaller than the pitch"),
    "bearing_angle": ({"bearings__0__contact_angle_deg": 95.0}, "contact_angle_deg"),
    "sensor_shaft": ({"sensor__shaft": "nowhere"}, "sensor.shaft"),
    "sensor_direction": ({"sensor__direction_deg": 400.0}, "direction_deg"),
    "tach_ppr": ({"tachometer__pulses_per_rev": 0}, "pulses_per_rev"),
    "tach_shaft": ({"tachometer__shaft": "nowhere"}, "tachometer.shaft"),
    "no_stages": ({"stages": DROP}, "[[stages]]"),
    "empty_stages": ({"stages": []}, "at least one"),
}


@pytest.mark.parametrize("case", sorted(REFUSALS))
def test_refusal(case):
    changes, text = REFUSALS[case]
    with pytest.raises(GearboxFileError, match=None) as exc:
        gearbox_from_dict(_file(**changes))
    assert text in str(exc.value), str(exc.value)
    assert isinstance(exc.value, ValueError)
