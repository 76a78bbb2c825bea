"""Default alarm thresholds of the wear trend, with hysteresis (mm of wear).

Below the services and the storage functions alike: the alarm logic is in
:mod:`app.services.trends`, the per-asset overrides in :mod:`app.crud.fleet`.
"""

WARNING_RISE_MM = 0.20  # worn (the wear matcher's classes)
WARNING_FALL_MM = 0.17  # 0.03 mm hysteresis, about the spread of one wear estimate
ALARM_RISE_MM = 0.30  # severe
ALARM_FALL_MM = 0.27
THRESHOLDS = {"warning_rise_mm": WARNING_RISE_MM, "warning_fall_mm": WARNING_FALL_MM,
              "alarm_rise_mm": ALARM_RISE_MM, "alarm_fall_mm": ALARM_FALL_MM}
