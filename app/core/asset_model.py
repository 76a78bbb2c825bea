"""An asset's model: the reference gearbox with the asset's stored overrides.

Below both storage (``app.crud``) and the services: the stored row keeps dotted geometry
overrides (``{"gear_pair.teeth_pinion": 23}``) and the calibrated ``effects``; this module turns
them into the :class:`simulator.params.Gearbox` every analysis uses, and into its model hash.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

from simulator.params import Gearbox, reference_gearbox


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
    return gb.replace(**dict(model)) if model else gb


def model_hash(geometry: Mapping[str, Any] | None,
               effects: Mapping[str, Any] | None = None) -> str:
    """The model hash of geometry overrides and calibrated effects (validates both)."""
    return gearbox_for(overrides(geometry, effects)).model_hash()
