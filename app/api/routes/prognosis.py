"""An asset's wear prognosis: the km and date at which its wear reaches the severe limit."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Path

from app.api.deps import ReadKey, SessionDep, SettingsDep
from app.schemas import ASSET_PATTERN, ErrorPublic, PrognosisPublic
from app.services import prognosis as prognosis_service

router = APIRouter(prefix="/api/v1/assets", tags=["assets"])
ERRORS = {401: {"model": ErrorPublic}, 403: {"model": ErrorPublic}}


@router.get("/{asset}/prognosis", response_model=PrognosisPublic,
            responses={404: {"model": ErrorPublic},
                       422: {"model": ErrorPublic, "description": "the history does not "
                             "support a prognosis (fewer than 3 usable estimates, or no "
                             "wear growth): the reason"}, **ERRORS})
def get_prognosis(session: SessionDep, settings: SettingsDep, _key: ReadKey,
                  asset: str = Path(pattern=ASSET_PATTERN)) -> PrognosisPublic:
    """Archard wear-growth fit of the asset's wear estimates (each weighted by its interval)
    and the 90 % interval of the km and date at which the depth reaches the severe
    threshold; the plain weighted straight line under ``check``."""
    try:
        out = prognosis_service.asset_prognosis(session=session, settings=settings,
                                                asset=asset)
    except LookupError as exc:
        raise HTTPException(404, str(exc)) from exc
    except prognosis_service.PrognosisRefused as exc:
        raise HTTPException(422, str(exc)) from exc
    return PrognosisPublic(**out)
