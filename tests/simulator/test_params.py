import dataclasses
import tomllib

import pytest

from simulator.params import (
    REFERENCE_GEARBOX_PATH,
    GearPair,
    Supports,
    gearbox_from_dict,
    load_gearbox,
    reference_gearbox,
)
from tests.conftest import SHARED

SHARED_GEARBOX = SHARED / "gearbox" / "reference-gearbox.toml"


def test_project_copy_equals_shared_gearbox():
    if not SHARED_GEARBOX.exists():
        pytest.skip(f"{SHARED_GEARBOX} absent: nothing to compare the project copy with")
    with SHARED_GEARBOX.open("rb") as a, REFERENCE_GEARBOX_PATH.open("rb") as b:
        assert tomllib.load(a) == tomllib.load(b)


def test_reference_values_from_table_1():
    gb = reference_gearbox()
    gp = gb.gear_pair
    assert (gp.teeth_pinion, gp.teeth_wheel) == (36, 90)
    assert gp.normal_module_mm == 7.0 and gp.helix_angle_deg == 26.0
    assert gp.face_width_mm == 70.0 and gp.youngs_modulus_pa == 2.1e11
    assert gb.mesh.half_backlash_um == 40.0
    assert gb.operation.shaft_speed_range_hz == (40.0, 80.0)


@pytest.mark.parametrize(
    ("cls", "kwargs", "field"),
    [
        (GearPair, {"teeth_pinion": 3}, "teeth_pinion"),
        (GearPair, {"face_width_mm": -1.0}, "face_width_mm"),
        (GearPair, {"poisson_ratio": 0.6}, "poisson_ratio"),
        (GearPair, {"helix_angle_deg": 50.0}, "helix_angle_deg"),
        (Supports, {"mesh_damping_ratio": float("nan")}, "mesh_damping_ratio"),
    ],
)
def test_bad_values_name_the_field(cls, kwargs, field):
    with pytest.raises(ValueError, match=f"`{field}`"):
        cls(**kwargs)


def test_frozen_and_replace():
    gb = reference_gearbox()
    with pytest.raises(dataclasses.FrozenInstanceError):
        gb.gear_pair.teeth_pinion = 20  # type: ignore[misc]
    gb2 = gb.replace(**{"mesh.half_backlash_um": 60.0})
    assert gb2.mesh.half_backlash_um == 60.0 and gb.mesh.half_backlash_um == 40.0
    assert gb2.model_hash() != gb.model_hash()
    assert gb.model_hash() == load_gearbox().model_hash()
    with pytest.raises(ValueError, match="no field"):
        gb.replace(**{"mesh.nope": 1})


def test_round_trip_and_unknown_keys():
    gb = reference_gearbox()
    assert gearbox_from_dict(gb.to_dict()).model_hash() == gb.model_hash()
    with pytest.raises(ValueError, match="unknown key"):
        gearbox_from_dict({"gear_pair": {"teeth": 3}})


def test_model_hash_is_memoised_but_follows_every_change() -> None:
    gb = reference_gearbox()
    h = gb.model_hash()
    assert gb.model_hash() == h and gb.model_hash("v2") != h
    assert gb.replace(**{"mesh.half_backlash_um": 41.0}).model_hash() != h
    calibrated = gb.replace(effects={"eccentricity": {"pinion_um": 5.0}})
    hc = calibrated.model_hash()
    assert hc != h
    calibrated.effects["eccentricity"]["pinion_um"] = 6.0  # mutated in place: not stale
    assert calibrated.model_hash() != hc
    assert gb == reference_gearbox()  # the memo is not part of equality
