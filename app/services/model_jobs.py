"""The model explorer's jobs: a simulated recording's summary, the dynamic response at one
operating point, a bifurcation sweep (``POST /api/v1/simulations...``; ``params["geometry"]``
holds the asset's model overrides, ``app.core.asset_model.model_overrides``)."""

from __future__ import annotations

from typing import Any

from app.services import analysis
from app.services.job_kinds import ProgressFn, job_kind


@job_kind("simulation")
def simulation(params: dict[str, Any], progress: ProgressFn) -> dict[str, Any]:
    return analysis.simulate_summary(
        geometry=params.get("geometry"), rpm=params["rpm"], torque_nm=params["torque_nm"],
        wear_mm=params.get("wear_mm", 0.0), seconds=params.get("seconds", 1.0),
        fs_hz=params.get("fs_hz"), progress=progress)


@job_kind("response")
def response(params: dict[str, Any], progress: ProgressFn) -> dict[str, Any]:
    return analysis.response(
        geometry=params.get("geometry"), rpm=params["rpm"], torque_nm=params["torque_nm"],
        wear_mm=params.get("wear_mm", 0.0), seconds=params["seconds"],
        fs_hz=params.get("fs_hz"), max_points=params["max_points"], progress=progress)


@job_kind("bifurcation")
def bifurcation(params: dict[str, Any], progress: ProgressFn) -> dict[str, Any]:
    return analysis.bifurcation(
        geometry=params.get("geometry"), over=params["over"], start=params["start"],
        stop=params["stop"], points=params["points"], torque_nm=params["torque_nm"],
        rpm=params.get("rpm"), wear_mm=params.get("wear_mm", 0.0), periods=params["periods"],
        progress=progress)
