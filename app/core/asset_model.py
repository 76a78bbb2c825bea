"""An asset's model: the reference gearbox with the asset's stored overrides.

Below both storage (``app.crud``) and the services: the stored row keeps dotted geometry
overrides (``{"gear_pair.teeth_pinion": 23}``), optionally the gearbox's bearings and
tachometer under ``"layout"`` (``{"layout": {"bearings": [...], "tachometer": {...}}}``, the
``[[bearings]]`` and ``[tachometer]`` tables of a gearbox file, ``simulator.gearbox_file``), and
the calibrated ``effects``; this module turns them into the :class:`simulator.params.Gearbox`
every analysis uses, and into its model hash.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

from simulator.params import Gearbox, gearbox_from_dict, reference_gearbox

LAYOUT_KEY = "layout"  # the stored bearings and tachometer of a one-pair gearbox
LAYOUT_PARTS = ("bearings", "tachometer")


class StoredModel(Protocol):
    """What a stored asset row holds of its model (``app.db.models.GearboxRow``)."""

    geometry: Mapping[str, Any] | None
    effects: Mapping[str, Any] | None


def overrides(geometry: Mapping[str, Any] | None,
              effects: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The :func:`gearbox_for` overrides of a model: dotted geometry keys, plus ``effects``
    (the calibrated extra effects) when there are any."""
    out = dict(geometry or {})
    if effects:
        out["effects"] = {k: dict(v) for k, v in effects.items()}
    return out


def model_overrides(row: StoredModel | None) -> dict[str, Any] | None:
    """The overrides of an asset's current model (geometry and calibrated effects); None for
    no asset (the reference gearbox)."""
    if row is None:
        return None
    return overrides(row.geometry, row.effects)


def gearbox_for(model: Mapping[str, Any] | None) -> Gearbox:
    """The :class:`simulator.params.Gearbox` of an asset: the reference gearbox with the
    asset's dotted overrides and, under ``"effects"``, its calibrated effects (see
    :func:`overrides`); ``ValueError`` names a bad key."""
    gb = reference_gearbox()
    if not model:
        return gb
    changes = dict(model)
    layout = changes.pop(LAYOUT_KEY, None)
    gb = gb.replace(**changes)
    return with_layout(gb, layout) if layout else gb


def with_layout(gb: Gearbox, layout: Mapping[str, Any]) -> Gearbox:
    """``gb`` (one gear pair, shafts ``pinion`` and ``wheel``) with the bearings and the
    tachometer of ``layout``, checked as a gearbox file's tables are (``ValueError`` in words:
    ``simulator.gearbox_file.GearboxFileError``)."""
    unknown = sorted(set(layout) - set(LAYOUT_PARTS))
    if unknown:
        raise ValueError(f"`layout` has unknown part(s) {unknown}; expected some of "
                         f"{list(LAYOUT_PARTS)}")
    train = gb.train()
    data = gb.to_dict()
    data["input"] = {"shaft": train.input_shaft,
                     "speed_range_hz": list(gb.operation.shaft_speed_range_hz)}
    data["stages"] = [{"name": s.name, "pinion_shaft": s.pinion_shaft,
                       "wheel_shaft": s.wheel_shaft, "teeth_pinion": s.teeth_pinion,
                       "teeth_wheel": s.teeth_wheel} for s in train.stages]
    if layout.get("bearings"):
        data["bearings"] = [dict(b) for b in layout["bearings"]]
    if layout.get("tachometer"):
        data["tachometer"] = dict(layout["tachometer"])
    return gearbox_from_dict(data, name=gb.name)


def model_hash(geometry: Mapping[str, Any] | None,
               effects: Mapping[str, Any] | None = None) -> str:
    """The model hash of geometry overrides and calibrated effects (validates both)."""
    return gearbox_for(overrides(geometry, effects)).model_hash()
