"""``GET /api/v1/observability``: predicted wear-interval width over the operating range."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Query
from pydantic import BaseModel, Field

from app.api.deps import ReadKey, SessionDep, asset_model_or_404
from app.schemas import ASSET_PATTERN, ErrorPublic
from app.services import analysis

router = APIRouter(prefix="/api/v1/observability", tags=["observability"])


class ObservabilityPublic(BaseModel):
    """Predicted 95 % interval width (mm) at each operating point of the model's library."""

    rpm: list[float] = Field(description="pinion speeds, r/min (columns)")
    torque_nm: list[float] = Field(description="torques, N m (rows)")
    interval_width_mm: list[list[float | None]] = Field(
        description="predicted interval width, mm; row = torque, column = speed")
    wear_mm: float = Field(description="wear depth the prediction is for, mm")
    library_key: str
    narrowest: dict[str, Any]
    advice: str


@router.get("", response_model=ObservabilityPublic,
            responses={401: {"model": ErrorPublic}, 403: {"model": ErrorPublic},
                       404: {"model": ErrorPublic}, 409: {"model": ErrorPublic}})
def get_observability(session: SessionDep, _key: ReadKey,
                      asset: Annotated[str | None, Query(pattern=ASSET_PATTERN, description=(
                          "the asset whose model to map (default: the reference gearbox)"))]
                      = None,
                      wear_mm: Annotated[float, Query(ge=0, le=2)] = 0.2
                      ) -> ObservabilityPublic:
    """Where to record: the predicted interval width over speed and torque, and the advice
    "record at ... for the narrowest interval"."""
    gearbox = asset_model_or_404(session, asset)
    out = analysis.observability(gearbox, wear_mm)
    if out is None:
        raise HTTPException(409, "the reference library of this model is not built yet: "
                                 "build it with POST /api/v1/library/builds (or `gearwatch "
                                 "library build`), then ask again")
    return ObservabilityPublic(**out)
