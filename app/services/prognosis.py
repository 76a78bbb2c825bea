"""An asset's wear prognosis: its stored history, fitted by ``diagnostics.prognosis`` through
the analysis adapter; and the km to the limit of every asset for the fleet table."""

from __future__ import annotations

import hashlib
import json
import threading
from collections.abc import Mapping, Sequence
from typing import Any

from sqlalchemy.orm import Session

from app.core import asset_model
from app.core.config import Settings
from app.crud import assets as assets_crud
from app.crud import recordings as rec_crud
from app.schemas import AssetPublic
from app.services import analysis

_CACHE_SIZE = 512  # asset histories whose prognosis is kept (the fit is the same for the same
_cache: dict[str, dict[str, Any] | str] = {}  # history): result, or the refusal's reason
_lock = threading.Lock()


class PrognosisRefused(ValueError):
    """The asset's history does not support a prognosis; the message says why (API: 422)."""


def _fingerprint(history: Sequence[Mapping[str, Any]], model: Any, settings: Settings) -> str:
    payload = json.dumps([list(history), repr(model), settings.WEAR_HEALTHY_BELOW_MM,
                          settings.WEAR_EARLY_BELOW_MM, settings.WEAR_WORN_BELOW_MM,
                          settings.WHEEL_DIAMETER_MM], default=str, sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()


def _prognose(settings: Settings, geometry: Mapping[str, Any] | None,
              history: list[dict[str, Any]]) -> dict[str, Any]:
    key = _fingerprint(history, geometry, settings)
    with _lock:
        hit = _cache.get(key)
    if hit is None:
        try:
            hit = analysis.prognosis(
                history, gearbox=analysis.gearbox_for(geometry),
                thresholds_mm=(settings.WEAR_HEALTHY_BELOW_MM, settings.WEAR_EARLY_BELOW_MM,
                               settings.WEAR_WORN_BELOW_MM),
                wheel_diameter_mm=settings.WHEEL_DIAMETER_MM)
        except ValueError as exc:  # the numerics' refusal, with its reason
            hit = str(exc)
        with _lock:
            _cache[key] = hit
            while len(_cache) > _CACHE_SIZE:
                _cache.pop(next(iter(_cache)))
    if isinstance(hit, str):
        raise PrognosisRefused(hit)
    return dict(hit)


def asset_prognosis(*, session: Session, settings: Settings, asset: str) -> dict[str, Any]:
    """The prognosis object of interfaces.md for ``asset``; LookupError for an unknown asset,
    :class:`PrognosisRefused` when its history does not support one."""
    gb = assets_crud.get_gearbox(session=session, asset=asset)
    if gb is None:
        raise LookupError(f"no asset `{asset}`; list them with GET /api/v1/assets")
    history = rec_crud.prognosis_histories(session=session, assets=[asset]).get(asset, [])
    out = _prognose(settings, asset_model.model_overrides(gb), history)
    out["asset"] = asset
    return out


def add_km_to_limit(*, session: Session, settings: Settings, items: list[AssetPublic]) -> None:
    """Set ``km_to_limit`` of every asset of the fleet list (None where no prognosis: only
    the histories of assets with odometer readings are read)."""
    histories = rec_crud.prognosis_histories(
        session=session, assets=rec_crud.assets_with_odometer(session=session))
    for item in items:
        history = histories.get(item.asset)
        if not history:
            continue
        gb = assets_crud.get_gearbox(session=session, asset=item.asset)
        try:
            item.km_to_limit = _prognose(settings, asset_model.model_overrides(gb),
                                         history).get("km_to_limit")
        except PrognosisRefused:
            item.km_to_limit = None
