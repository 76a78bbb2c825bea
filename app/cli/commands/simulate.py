"""``gearwatch simulate``: a simulated pinion-housing recording (interfaces.md)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import typer

from diagnostics.jsonsafe import json_safe
from simulator.params import load_gearbox, reference_gearbox


def register(app: typer.Typer) -> None:
    @app.command()
    def simulate(
        rpm: float = typer.Option(..., "--rpm", help="pinion shaft speed, r/min"),
        torque_nm: float = typer.Option(..., "--torque-nm", help="pinion torque, N m"),
        wear_mm: float = typer.Option(0.0, "--wear-mm", help="flank wear depth h, mm (archard: "
                                      "the pinion flank's maximum)"),
        seconds: float = typer.Option(1.0, "--seconds", help="recorded duration after the "
                                      "start-up transient, s"),
        fs: float | None = typer.Option(None, "--fs", help="sampling rate, Hz (default: the "
                                        "gearbox file's measurement rate)"),
        out: Path | None = typer.Option(None, "--out", help="write CSV time_s,accel_m_s2 here"),  # noqa: B008
        method: str = typer.Option("rk4", "--method", help="rk4 (fixed step) or dp45 "
                                   "(adaptive Dormand-Prince)"),
        gearbox: Path | None = typer.Option(None, "--gearbox", help="gearbox TOML file "  # noqa: B008
                                            "(default: the reference gearbox)"),
        as_json: bool = typer.Option(False, "--json", help="print a JSON summary on stdout"),
    ) -> None:
        """Simulate the 6-DOF gear pair (with the effects the gearbox file declares) and output
        the pinion-housing acceleration."""
        # deferred: the numerics take seconds to import; other commands skip them
        from app.services import analysis
        from simulator.sweeps import stats_features

        gb = reference_gearbox() if gearbox is None else load_gearbox(gearbox)
        r = analysis.simulate(gb, rpm=rpm, torque_nm=torque_nm, wear_mm=wear_mm,
                              seconds=seconds, fs_hz=fs, method=method)
        a = r.accel_m_s2
        if out is not None:
            np.savetxt(out, np.column_stack([r.t_s, a]), delimiter=",", header="time_s,accel_m_s2",
                       comments="", fmt="%.9g")
            typer.echo(f"wrote {a.size} samples to {out}", err=True)
        if as_json:
            stats = np.array([a.size, a.sum(), (a**2).sum(), (a**3).sum(), (a**4).sum(),
                              a.min(), a.max()])
            rms, kurt, p2p = stats_features(stats)
            typer.echo(json.dumps(json_safe({
                "rms": rms, "kurtosis": kurt, "peak_to_peak": p2p, "mesh_hz": r.mesh_hz,
                "motion": r.motion, "pinion_hz": r.pinion_hz, "wheel_hz": r.wheel_hz,
                "fs_hz": r.fs_hz, "seconds": float(seconds), "wear_mm": float(wear_mm),
                "transient_mesh_periods": r.transient_periods,
                "motion_evidence": r.motion_evidence, "effects": list(r.effects),
            })))
        elif out is None:
            sys.stdout.write("time_s,accel_m_s2\n")
            np.savetxt(sys.stdout, np.column_stack([r.t_s, a]), delimiter=",", fmt="%.9g")
