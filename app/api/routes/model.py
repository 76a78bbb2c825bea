"""Model explorer data (read-only): mesh stiffness over a mesh period and the backlash function.

Thin routes over the simulator, through the adapter (``app.services.analysis``): the mesh
stiffness (seed Eq. 11-14 and the wear of Eq. 20-21, Fig. 2 and 5) and the dead zone with the
wear-widened half clearance (Eq. 16-18, 22-24, Fig. 3-4).
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from fastapi import APIRouter, HTTPException, Query
from pydantic import BaseModel

from app.api.deps import ReadKey
from app.schemas import ErrorPublic
from app.services import analysis

router = APIRouter(prefix="/api/v1/model", tags=["model"])
RESPONSES = {401: {"model": ErrorPublic}, 403: {"model": ErrorPublic}}
WearList = Annotated[list[float], Query(min_length=1, max_length=8)]
BACKLASH_SPAN = 3.0  # the function is drawn over +- 3 half clearances of the widest curve


class StiffnessCurvePublic(BaseModel):
    wear_mm: float
    angle_deg: list[float]
    stiffness_n_m: list[float]
    mean_n_m: float


class StiffnessPublic(BaseModel):
    contact_ratio_transverse: float
    contact_ratio_axial: float
    curves: list[StiffnessCurvePublic]


class BacklashCurvePublic(BaseModel):
    wear_mm: float
    half_backlash_m: float
    displacement_m: list[float]
    function_m: list[float]


class BacklashPublic(BaseModel):
    curves: list[BacklashCurvePublic]


def _check_wears(wear_mm: list[float]) -> list[float]:
    for w in wear_mm:
        if not np.isfinite(w) or not 0.0 <= w <= 2.0:
            raise HTTPException(422, f"`wear_mm` must be finite and in [0, 2] mm, got {w}")
    return wear_mm


@router.get("/stiffness", response_model=StiffnessPublic, responses=RESPONSES)
def stiffness(_key: ReadKey, wear_mm: WearList = [0.0],  # noqa: B006 - FastAPI query default
              points: Annotated[int, Query(ge=16, le=2048)] = 256) -> StiffnessPublic:
    """Mesh stiffness over one mesh period of the reference pair for each wear depth."""
    curves = analysis.stiffness_curves([float(w) for w in _check_wears(wear_mm)], points=points)
    return StiffnessPublic(
        contact_ratio_transverse=float(curves[0].contact_ratio_transverse),
        contact_ratio_axial=float(curves[0].contact_ratio_axial),
        curves=[StiffnessCurvePublic(wear_mm=float(c.wear_mm), angle_deg=c.angle_deg.tolist(),
                                     stiffness_n_m=c.stiffness_n_m.tolist(),
                                     mean_n_m=float(c.mean_n_m)) for c in curves])


@router.get("/backlash", response_model=BacklashPublic, responses=RESPONSES)
def backlash(_key: ReadKey, wear_mm: WearList = [0.0],  # noqa: B006 - FastAPI query default
             points: Annotated[int, Query(ge=11, le=4001)] = 401) -> BacklashPublic:
    """The backlash (dead-zone) function f(x) for each wear depth's half clearance."""
    bs = analysis.half_clearances_m([float(w) for w in _check_wears(wear_mm)])
    x = np.linspace(-BACKLASH_SPAN * max(bs), BACKLASH_SPAN * max(bs), points)
    return BacklashPublic(curves=[
        BacklashCurvePublic(wear_mm=float(w), half_backlash_m=b, displacement_m=x.tolist(),
                            function_m=analysis.backlash_function(x, b).tolist())
        for w, b in zip(wear_mm, bs, strict=True)])
