"""Reports a depot keeps: a recording's diagnosis as PDF and an asset's trend as CSV.

The PDF is drawn with fpdf2 (pure Python, no browser or native library at run time): the
diagnosis card, the amplitude spectrum with the mesh harmonics and shaft sidebands the server
located (never teeth assumed here), and the asset's wear trend with its interval and alarm
thresholds. Plots are vector polylines on a linear scale, so the report stays small and its
text (the wear, the condition) is searchable and extractable.
"""

from __future__ import annotations

import csv
import datetime as dt
import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from fpdf import FPDF

from app.crud import recordings as rec_crud
from app.services import trends

TREND_FEATURES = ("rms", "kurtosis", "peak_to_peak", "crest_factor", "sideband_index",
                  "sideband_level_factor", "fm4", "na4")
CSV_COLUMNS = ("recording_id", "recorded_at", "wear_mm", "wear_lo_mm", "wear_hi_mm",
               "condition", "motion", "alarm", *TREND_FEATURES)
CARD_FEATURES = (("rms", "RMS", "m/s2"), ("kurtosis", "kurtosis", ""),
                 ("peak_to_peak", "peak-to-peak", "m/s2"), ("crest_factor", "crest factor", ""),
                 ("sideband_index", "sideband index", ""),
                 ("sideband_level_factor", "sideband level factor", ""), ("fm0", "FM0", ""),
                 ("fm4", "FM4", ""), ("na4", "NA4", ""), ("er", "ER", ""))
# Characters the PDF core fonts (latin-1) lack, in the words the service writes
_ASCII = str.maketrans({"\u2013": "-", "\u2014": "-", "\u2212": "-", "\u00d7": "x",
                        "\u2264": "<=", "\u2265": ">=", "\u2019": "'", "\u201c": '"',
                        "\u201d": '"', "\u2026": "...", "\u2192": "->"})
CONDITION_RGB = {"healthy": (46, 125, 50), "early_wear": (249, 168, 37),
                 "worn": (239, 108, 0), "severe": (198, 40, 40), "unknown": (117, 117, 117)}


def _text(s: Any) -> str:
    """A string the core fonts can draw (unknown characters become '?')."""
    return str(s).translate(_ASCII).encode("latin-1", "replace").decode("latin-1")


def _num(x: Any, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{float(x):.{digits}g}"


@dataclass
class ReportInput:
    """What the PDF shows; the route gathers it from the stored recording."""

    recording_id: int
    filename: str
    asset: str | None
    recorded_at: dt.datetime
    rpm: float | None
    torque_nm: float | None
    fs_hz: float
    diagnosis: Mapping[str, Any]
    warnings: Sequence[str]
    spectrum: Mapping[str, Any] | None  # analysis.spectrum(...) or None when not computable
    trend: Sequence[Mapping[str, Any]] = field(default_factory=list)  # trend_points(...)
    thresholds_mm: Mapping[str, float] = field(default_factory=lambda: dict(trends.THRESHOLDS))


def trend_points(*, session: Any, asset: str, limit: int,
                 thresholds: Mapping[str, float] | None = None) -> list[dict[str, Any]]:
    """The newest ``limit`` trend points of an asset, oldest first, each with the alarm level
    after it (hysteresis over the whole history, as ``GET /api/v1/assets/{id}/trend``)."""
    history = rec_crud.wear_history(session=session, asset=asset)
    levels = trends.alarm_levels([w for _, w in history], thresholds=thresholds)
    alarm_of = {rid: level for (rid, _), level in zip(history, levels, strict=True)}
    rows = rec_crud.trend_rows(session=session, asset=asset, features=TREND_FEATURES,
                               limit=limit)
    return [{**row, "alarm": alarm_of[row["recording_id"]]} for row in rows
            if row["recording_id"] in alarm_of]


def trend_csv(points: Sequence[Mapping[str, Any]]) -> str:
    """The trend as CSV (``CSV_COLUMNS``; times ISO 8601 in UTC, empty cells for no value)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for p in points:
        iv = p.get("wear_interval_mm") or [None, None]
        t = p["recorded_at"]
        if isinstance(t, dt.datetime):
            t = (t if t.tzinfo else t.replace(tzinfo=dt.UTC)).astimezone(dt.UTC)
            t = t.isoformat().replace("+00:00", "Z")
        feats = p.get("features") or {}
        row = [p["recording_id"], t, p.get("wear_mm"), iv[0], iv[1], p.get("condition"),
               p.get("motion"), p.get("alarm"), *(feats.get(k) for k in TREND_FEATURES)]
        w.writerow(["" if v is None else v for v in row])
    return buf.getvalue()


class _Plot:
    """A linear x-y frame on a PDF page (mm), mapping data to page coordinates."""

    def __init__(self, pdf: FPDF, x: float, y: float, w: float, h: float,
                 xr: tuple[float, float], yr: tuple[float, float]) -> None:
        self.pdf, self.x, self.y, self.w, self.h = pdf, x, y, w, h
        self.x0, self.x1 = xr if xr[1] > xr[0] else (xr[0] - 1, xr[0] + 1)
        self.y0, self.y1 = yr if yr[1] > yr[0] else (yr[0] - 1, yr[0] + 1)

    def px(self, v: float) -> float:
        return self.x + (v - self.x0) / (self.x1 - self.x0) * self.w

    def py(self, v: float) -> float:
        return self.y + self.h - (v - self.y0) / (self.y1 - self.y0) * self.h

    def frame(self, xlabel: str, ylabel: str, xticks: Sequence[tuple[float, str]]) -> None:
        pdf = self.pdf
        pdf.set_draw_color(90, 90, 90)
        pdf.set_line_width(0.2)
        pdf.rect(self.x, self.y, self.w, self.h)
        pdf.set_font("helvetica", size=7)
        pdf.set_text_color(60, 60, 60)
        for v, label in xticks:
            pdf.line(self.px(v), self.y + self.h, self.px(v), self.y + self.h + 1)
            pdf.text(self.px(v) - pdf.get_string_width(label) / 2, self.y + self.h + 4, label)
        for v in _ticks(self.y0, self.y1, 4):
            pdf.line(self.x - 1, self.py(v), self.x, self.py(v))
            label = _num(v, 3)
            pdf.text(self.x - 2 - pdf.get_string_width(label), self.py(v) + 1, label)
        pdf.text(self.x + self.w / 2 - pdf.get_string_width(xlabel) / 2, self.y + self.h + 8,
                 _text(xlabel))
        with pdf.rotation(90, self.x - 13, self.y + self.h / 2):
            pdf.text(self.x - 13 - pdf.get_string_width(ylabel) / 2, self.y + self.h / 2,
                     _text(ylabel))

    def polyline(self, xs: Sequence[float], ys: Sequence[float]) -> None:
        pts = [(self.px(a), self.py(min(max(b, self.y0), self.y1))) for a, b in zip(xs, ys,
                                                                                     strict=True)
               if a is not None and b is not None and self.x0 <= a <= self.x1]
        if len(pts) >= 2:
            self.pdf.polyline(pts)

    def vline(self, v: float, rgb: tuple[int, int, int], dashed: bool = False) -> None:
        if not self.x0 <= v <= self.x1:
            return
        self.pdf.set_draw_color(*rgb)
        if dashed:
            self.pdf.set_dash_pattern(dash=0.8, gap=0.8)
        self.pdf.line(self.px(v), self.y, self.px(v), self.y + self.h)
        self.pdf.set_dash_pattern()

    def hline(self, v: float, rgb: tuple[int, int, int], label: str, dashed: bool) -> None:
        if not self.y0 <= v <= self.y1:
            return
        self.pdf.set_draw_color(*rgb)
        if dashed:
            self.pdf.set_dash_pattern(dash=0.8, gap=0.8)
        self.pdf.line(self.x, self.py(v), self.x + self.w, self.py(v))
        self.pdf.set_dash_pattern()
        self.pdf.set_text_color(*rgb)
        self.pdf.set_font("helvetica", size=6)
        self.pdf.text(self.x + self.w + 1, self.py(v) + 1, _text(label))


def _ticks(lo: float, hi: float, n: int) -> list[float]:
    """About ``n`` round tick values between lo and hi."""
    span = hi - lo
    if span <= 0 or not math.isfinite(span):
        return [lo]
    step = 10 ** math.floor(math.log10(span / n))
    for m in (1, 2, 5, 10):
        if span / (m * step) <= n:
            step *= m
            break
    start = math.ceil(lo / step) * step
    return [start + i * step for i in range(int((hi - start) / step) + 1)]


def _card(pdf: FPDF, r: ReportInput) -> None:
    d = r.diagnosis
    cond = str(d.get("condition") or "unknown")
    pdf.set_font("helvetica", "B", 16)
    pdf.set_text_color(0, 0, 0)
    pdf.cell(0, 9, "GearWatch diagnosis report", new_x="LMARGIN", new_y="NEXT")
    pdf.set_font("helvetica", size=9)
    pdf.set_text_color(70, 70, 70)
    op = [f"asset {r.asset or '-'}", f"recording {r.recording_id}: {r.filename}",
          f"recorded {r.recorded_at:%Y-%m-%d %H:%M} UTC",
          f"{_num(r.rpm, 5)} r/min, {_num(r.torque_nm, 4)} N m, fs {_num(r.fs_hz, 6)} Hz"]
    pdf.multi_cell(0, 4.5, _text("  |  ".join(op)), new_x="LMARGIN", new_y="NEXT")
    pdf.ln(2)
    wear, iv = d.get("wear_mm"), d.get("wear_interval_mm") or []
    wear_text = "wear not estimated" if wear is None else f"wear {_num(wear, 2)} mm"
    if len(iv) == 2 and iv[0] is not None:
        wear_text += f"  (95 % interval {_num(iv[0], 2)} - {_num(iv[1], 2)} mm)"
    pdf.set_fill_color(*CONDITION_RGB.get(cond, CONDITION_RGB["unknown"]))
    pdf.set_text_color(255, 255, 255)
    pdf.set_font("helvetica", "B", 11)
    pdf.cell(38, 8, _text(cond.replace("_", " ")), fill=True, align="C")
    pdf.set_text_color(0, 0, 0)
    pdf.cell(0, 8, "  " + _text(wear_text), new_x="LMARGIN", new_y="NEXT")
    pdf.set_font("helvetica", size=9)
    line = (f"motion {d.get('motion') or '-'}   |   mesh frequency "
            f"{_num(d.get('mesh_hz'), 5)} Hz   |   model {d.get('model_version', '-')}")
    pdf.cell(0, 5, _text(line), new_x="LMARGIN", new_y="NEXT")
    for key in ("advice", "uncertainty", "observability"):
        v = d.get(key)
        if isinstance(v, str) and v:
            pdf.multi_cell(0, 4.5, _text(f"{key}: {v}"), new_x="LMARGIN", new_y="NEXT")
        elif isinstance(v, Mapping) and isinstance(v.get("words") or v.get("advice"), str):
            pdf.multi_cell(0, 4.5, _text(f"{key}: {v.get('words') or v.get('advice')}"),
                           new_x="LMARGIN", new_y="NEXT")
    feats = d.get("features") or {}
    rows = [(label, _num(feats[k], 4) + (f" {unit}" if unit else ""))
            for k, label, unit in CARD_FEATURES if isinstance(feats.get(k), int | float)]
    if rows:
        pdf.ln(1)
        pdf.set_font("helvetica", size=8)
        col = 0
        for label, value in rows:
            pdf.cell(30, 4.5, _text(label), border="B")
            pdf.cell(30, 4.5, value, border="B", align="R")
            col += 1
            if col % 3 == 0:
                pdf.ln(4.5)
            else:
                pdf.cell(3, 4.5, "")
        pdf.ln(6)
    if r.warnings:
        pdf.set_font("helvetica", "B", 9)
        pdf.set_text_color(180, 90, 0)
        pdf.cell(0, 5, "Warnings", new_x="LMARGIN", new_y="NEXT")
        pdf.set_font("helvetica", size=8)
        for w in r.warnings:
            pdf.multi_cell(0, 4, _text(f"- {w}"), new_x="LMARGIN", new_y="NEXT")
        pdf.set_text_color(0, 0, 0)


def _spectrum(pdf: FPDF, spec: Mapping[str, Any], y: float) -> None:
    f = list(spec.get("freq_hz") or [])
    a = list(spec.get("amplitude") or [])
    pdf.set_font("helvetica", "B", 10)
    pdf.set_text_color(0, 0, 0)
    pdf.text(20, y - 3, "Amplitude spectrum, mesh harmonics (red) and shaft sidebands (dotted)")
    if len(f) < 2:
        return
    mesh = spec.get("mesh_hz")
    hi = min(f[-1], 3.5 * mesh) if mesh else f[-1]
    top = max((v for x, v in zip(f, a, strict=True) if x <= hi), default=1.0) * 1.05
    p = _Plot(pdf, 30, y, 160, 55, (0.0, hi), (0.0, top))
    p.frame("frequency, Hz", "amplitude, m/s2",
            [(v, _num(v, 4)) for v in _ticks(0.0, hi, 8)])
    for s in spec.get("sidebands") or []:
        hz = s.get("predicted_hz", s.get("hz"))
        if hz is not None:
            p.vline(float(hz), (21, 101, 192) if s.get("shaft") != "wheel" else (106, 27, 154),
                    dashed=True)
    for hm in spec.get("harmonics") or []:
        if hm.get("hz") is not None:
            p.vline(float(hm["hz"]), (198, 40, 40))
            pdf.set_text_color(198, 40, 40)
            pdf.set_font("helvetica", size=6)
            pdf.text(p.px(float(hm["hz"])) + 0.5, y + 3, f"{hm.get('harmonic', '')}x mesh")
    pdf.set_draw_color(55, 71, 79)
    pdf.set_line_width(0.15)
    p.polyline(f, a)
    pdf.set_line_width(0.2)


def _trend(pdf: FPDF, r: ReportInput, y: float) -> None:
    pdf.set_font("helvetica", "B", 10)
    pdf.set_text_color(0, 0, 0)
    pdf.text(20, y - 3, _text(f"Wear trend of asset {r.asset or '-'} with its alarm thresholds"))
    pts = [p for p in r.trend if p.get("recorded_at") is not None]
    if not pts:
        pdf.set_font("helvetica", size=8)
        pdf.text(30, y + 5, "no trend: the recording has no asset")
        return
    ts = [p["recorded_at"].timestamp() for p in pts]
    t0, t1 = min(ts), max(ts)
    if t1 - t0 < 3600:  # one point (or a burst): show a day around it, not seconds
        t0, t1 = t0 - 43200, t1 + 43200
    ys = [v for p in pts for v in (p.get("wear_mm"), *(p.get("wear_interval_mm") or []))
          if v is not None]
    top = max([0.4, *ys, *r.thresholds_mm.values()]) * 1.05
    p = _Plot(pdf, 30, y, 150, 45, (t0, t1), (0.0, top))
    ticks = _ticks(t0, t1, 5)
    day = (t1 - t0) > 3 * 86400
    p.frame("date (UTC)", "wear, mm",
            [(v, dt.datetime.fromtimestamp(v, dt.UTC).strftime("%Y-%m-%d" if day
                                                               else "%m-%d %H:%M"))
             for v in ticks])
    for k, v in r.thresholds_mm.items():
        rgb = (198, 40, 40) if k.startswith("alarm") else (239, 108, 0)
        label = k.replace("_mm", "").replace("_", " ") + f" {_num(v, 2)}"
        p.hline(float(v), rgb, label, dashed="fall" in k)
    pdf.set_draw_color(120, 160, 210)
    for t, pt in zip(ts, pts, strict=True):
        iv = pt.get("wear_interval_mm") or []
        if len(iv) == 2 and iv[0] is not None and iv[1] is not None:
            pdf.line(p.px(t), p.py(min(iv[1], top)), p.px(t), p.py(max(iv[0], 0.0)))
    pdf.set_draw_color(21, 101, 192)
    wear = [pt.get("wear_mm") for pt in pts]
    p.polyline(ts, wear)
    pdf.set_fill_color(21, 101, 192)
    for t, v in zip(ts, wear, strict=True):
        if v is not None:
            pdf.circle(x=p.px(t), y=p.py(min(v, top)), radius=0.7, style="F")


def report_pdf(r: ReportInput) -> bytes:
    """The diagnosis report of one recording as PDF bytes (A4, one page)."""
    pdf = FPDF(format="A4", unit="mm")
    pdf.set_title(_text(f"GearWatch report, recording {r.recording_id}"))
    pdf.set_creator("GearWatch")
    pdf.set_auto_page_break(False)
    pdf.add_page()
    pdf.set_margins(15, 15, 15)
    pdf.set_xy(15, 15)
    _card(pdf, r)
    y = max(pdf.get_y() + 12, 110.0)
    if y + 140 > 287:  # a long card (many warnings): the plots on a second page
        pdf.add_page()
        y = 30.0
    if r.spectrum:
        _spectrum(pdf, r.spectrum, y)
    else:
        pdf.set_font("helvetica", size=8)
        pdf.text(20, y, "no spectrum: the recording has no speed (rpm)")
    _trend(pdf, r, y + 82)
    pdf.set_font("helvetica", size=7)
    pdf.set_text_color(120, 120, 120)
    pdf.text(15, 290, _text(f"generated {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC by GearWatch"))
    return bytes(pdf.output())
