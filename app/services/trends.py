"""Wear trend of an asset and its alarm level with hysteresis.

The level rises as soon as the estimated wear reaches a rise threshold and falls only when the
wear drops below the lower fall threshold, so a gearbox hovering at a boundary does not make
the alarm flicker. Thresholds follow the condition classes of the library issue (early wear
from 0.1 mm, worn from 0.2 mm, severe from 0.3 mm): warning at "worn", alarm at "severe".
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from app.core.alarms import (  # noqa: F401 - the defaults, re-exported for the services
    ALARM_FALL_MM,
    ALARM_RISE_MM,
    THRESHOLDS,
    WARNING_FALL_MM,
    WARNING_RISE_MM,
)

LEVELS = ("normal", "warning", "alarm")


def alarm_levels(wear_mm: Sequence[float | None],
                 thresholds: Mapping[str, float] | None = None) -> list[str]:
    """Alarm level after each wear estimate (oldest first); ``None`` keeps the level.

    ``thresholds`` (keys of ``THRESHOLDS``, mm) replaces the defaults, e.g. an asset's own.
    """
    th = {**THRESHOLDS, **(thresholds or {})}
    warning_rise, warning_fall = th["warning_rise_mm"], th["warning_fall_mm"]
    alarm_rise, alarm_fall = th["alarm_rise_mm"], th["alarm_fall_mm"]
    level = 0
    out: list[str] = []
    for w in wear_mm:
        if w is not None:
            if level == 2:
                if w < alarm_fall:
                    level = 1 if w >= warning_fall else 0
            elif w >= alarm_rise:
                level = 2
            elif level == 1:
                level = 0 if w < warning_fall else 1
            elif w >= warning_rise:
                level = 1
        out.append(LEVELS[level])
    return out
