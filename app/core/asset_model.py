"""An asset's model: the reference gearbox with the asset's stored overrides, or its twin.

Below both storage (``app.crud``) and the services: the stored row keeps dotted geometry
overrides (``{"gear_pair.teeth_pinion": 23}``), optionally the gearbox's bearings and
tachometer under ``"layout"`` (``{"layout": {"bearings": [...], "tachometer": {...}}}``, the
``[[bearings]]`` and ``[tachometer]`` tables of a gearbox file, ``simulator.gearbox_file``), the
calibrated ``effects`` and, once ``POST /api/v1/assets/{id}/baseline`` has fitted one, its
current twin (a gearbox file, any number of stages, ``app.db.models.AssetTwin``); this module
turns them into the :class:`simulator.params.Gearbox` every analysis uses, and into its model
hash.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from functools import lru_cache
from typing import Any, Protocol

from simulator.params import Gearbox, gearbox_from_dict, reference_gearbox

LAYOUT_KEY = "layout"  # the stored gear train, bearings and tachometer of an asset
LAYOUT_PARTS = ("input_shaft", "stages", "bearings", "tachometer")
TWIN_KEY = "twin"  # the overrides' key of the twin: {"id", "version", "gearbox_toml"}


class StoredTwin(Protocol):
    """What a stored twin row holds (``app.db.models.AssetTwin``)."""

    id: int
    version: int
    gearbox_toml: str


class StoredModel(Protocol):
    """What a stored asset row holds of its model (``app.db.models.GearboxRow``)."""

    geometry: Mapping[str, Any] | None
    effects: Mapping[str, Any] | None
    twin: StoredTwin | None


def overrides(geometry: Mapping[str, Any] | None,
              effects: Mapping[str, Any] | None = None,
              twin: StoredTwin | None = None) -> dict[str, Any]:
    """The :func:`gearbox_for` overrides of a model: dotted geometry keys, plus ``effects``
    (the calibrated extra effects) when there are any, plus the twin (under ``"twin"``:
    its id, version and gearbox file) when the asset has one."""
    out = dict(geometry or {})
    if effects:
        out["effects"] = {k: dict(v) for k, v in effects.items()}
    if twin is not None:
        out[TWIN_KEY] = {"id": int(twin.id), "version": int(twin.version),
                         "gearbox_toml": str(twin.gearbox_toml)}
    return out


def model_overrides(row: StoredModel | None) -> dict[str, Any] | None:
    """The overrides of an asset's current model (geometry, calibrated effects and current
    twin); None for no asset (the reference gearbox)."""
    if row is None:
        return None
    return overrides(row.geometry, row.effects, getattr(row, "twin", None))


@lru_cache(maxsize=64)
def gearbox_from_toml(text: str, name: str = "twin") -> Gearbox:
    """The :class:`simulator.params.Gearbox` of a gearbox file's text (cached: a twin is read
    by every diagnosis of its asset); ``ValueError`` says what is wrong with it."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"the gearbox file is not valid TOML: {exc}") from None
    return gearbox_from_dict(data, name=str(data.get("name", name)))


def twin_of(model: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """``{"id", "version"}`` of the twin a model's overrides name, or None."""
    tw = (model or {}).get(TWIN_KEY)
    return None if not tw else {"id": int(tw["id"]), "version": int(tw["version"])}


def gearbox_for(model: Mapping[str, Any] | None) -> Gearbox:
    """The :class:`simulator.params.Gearbox` of an asset: its twin's gearbox file when it has
    one (the twin supersedes the geometry overrides and layout: it was fitted from them), else
    the reference gearbox with the asset's dotted overrides and its stored bearings and
    tachometer (``"layout"``); and, under ``"effects"``, its calibrated effects (see
    :func:`overrides`). ``ValueError`` names a bad key."""
    if not model:
        return reference_gearbox()
    changes = dict(model)
    tw = changes.pop(TWIN_KEY, None)
    if tw:
        gb = gearbox_from_toml(str(tw["gearbox_toml"]))
        effects = changes.get("effects")
        return gb.replace(effects={k: dict(v) for k, v in effects.items()}) if effects else gb
    layout = changes.pop(LAYOUT_KEY, None)
    gb = reference_gearbox().replace(**changes)
    return with_layout(gb, layout) if layout else gb


def with_layout(gb: Gearbox, layout: Mapping[str, Any]) -> Gearbox:
    """``gb`` with the gear train, bearings and tachometer of ``layout``, checked as a gearbox
    file's tables are (``ValueError`` in words: ``simulator.gearbox_file.GearboxFileError``).

    Without ``stages`` the train is ``gb``'s own (one pair: shafts ``pinion`` and ``wheel``).
    With them, the first stage is the gear pair of the geometry: its tooth counts must be
    the geometry's (one place holds them), and the later stages take the pair's module,
    helix, pressure angle and face width."""
    unknown = sorted(set(layout) - set(LAYOUT_PARTS))
    if unknown:
        raise ValueError(f"`layout` has unknown part(s) {unknown}; expected some of "
                         f"{list(LAYOUT_PARTS)}")
    train = gb.train()
    data = gb.to_dict()
    stages = [{"name": s.name, "pinion_shaft": s.pinion_shaft,
               "wheel_shaft": s.wheel_shaft, "teeth_pinion": s.teeth_pinion,
               "teeth_wheel": s.teeth_wheel} for s in train.stages]
    input_shaft = train.input_shaft
    if layout.get("stages"):
        stages = [dict(s) for s in layout["stages"]]
        gp = gb.gear_pair
        first = (stages[0].get("teeth_pinion"), stages[0].get("teeth_wheel"))
        if first != (gp.teeth_pinion, gp.teeth_wheel):
            raise ValueError(f"the first stage is the gear pair: its teeth {first[0]}/{first[1]} "
                             f"must be the pair's {gp.teeth_pinion}/{gp.teeth_wheel} "
                             f"(`gear_pair.teeth_pinion`, `gear_pair.teeth_wheel`)")
        input_shaft = str(layout.get("input_shaft") or stages[0]["pinion_shaft"])
    elif layout.get("input_shaft"):
        raise ValueError("`input_shaft` goes with `stages`: give the gear train it belongs to")
    data["input"] = {"shaft": input_shaft,
                     "speed_range_hz": list(gb.operation.shaft_speed_range_hz)}
    data["stages"] = stages
    if layout.get("bearings"):
        data["bearings"] = [dict(b) for b in layout["bearings"]]
    if layout.get("tachometer"):
        data["tachometer"] = dict(layout["tachometer"])
    return gearbox_from_dict(data, name=gb.name)


def model_hash(geometry: Mapping[str, Any] | None,
               effects: Mapping[str, Any] | None = None,
               twin: StoredTwin | None = None) -> str:
    """The model hash of geometry overrides, calibrated effects and twin (validates them)."""
    return gearbox_for(overrides(geometry, effects, twin)).model_hash()
