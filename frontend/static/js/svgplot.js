// Small time-series plots drawn as inline SVG, for pages that need nothing more than lines over
// dates (the fleet's wear and feature trends): no plotting library to load and start, so the
// plot is there as soon as its data is. Date axes in local time, as the plotly plots have; a
// point's value is its tooltip (an SVG <title>). Only fixed labels and numbers are written, and
// always as text nodes (never markup).
"use strict";

const SvgPlot = (() => {
  const NS = "http://www.w3.org/2000/svg";
  const FONT = '"Open Sans", verdana, arial, sans-serif';
  const MONTHS = ["Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"];
  const DASH = { solid: null, dot: "2,3", dash: "6,4" };

  function el(tag, attrs, text) {
    const e = document.createElementNS(NS, tag);
    for (const [k, v] of Object.entries(attrs || {})) if (v !== undefined && v !== null) e.setAttribute(k, String(v));
    if (text !== undefined) e.textContent = String(text);
    return e;
  }

  const p2 = (n) => String(n).padStart(2, "0");
  /** "YYYY-MM-DD HH:MM (local time)", the hover text of a point. */
  function when(ms) {
    const d = new Date(ms);
    return `${d.getFullYear()}-${p2(d.getMonth() + 1)}-${p2(d.getDate())} ${p2(d.getHours())}:${p2(d.getMinutes())} (local time)`;
  }

  /** Linear ticks: about `n` round values covering [lo, hi]. */
  function linearTicks(lo, hi, n) {
    const raw = (hi - lo) / Math.max(1, n);
    const p = 10 ** Math.floor(Math.log10(raw));
    const f = raw / p;
    const step = (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * p;
    const out = [];
    for (let v = Math.ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
    return { ticks: out, step };
  }
  function tickText(v, step) {
    const digits = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
    return Math.abs(v) >= 1e5 || (v !== 0 && Math.abs(v) < 1e-3) ? v.toExponential(1) : v.toFixed(digits);
  }

  /** Date ticks in local time over [lo, hi] ms: at most `n`, on round hours, days or months;
   * each label two lines (time over day within a few days, day over year beyond). */
  function dateTicks(lo, hi, n) {
    const H = 3600e3, D = 24 * H;
    const span = hi - lo;
    const steps = [[H, "h"], [2 * H, "h"], [3 * H, "h"], [6 * H, "h"], [12 * H, "h"], [D, "d"], [2 * D, "d"], [7 * D, "d"],
      [14 * D, "d"], [30 * D, "m"], [91 * D, "m"], [182 * D, "m"], [365 * D, "y"]];
    let [step, unit] = steps.find(([s]) => span / s <= n) || [Math.ceil(span / n / (365 * D)) * 365 * D, "y"];
    const out = [];
    const d = new Date(lo);
    if (unit === "h") {
      d.setMinutes(0, 0, 0);
      const hours = step / H;
      d.setHours(Math.ceil(d.getHours() / hours) * hours);
      while (d.getTime() < lo) d.setHours(d.getHours() + hours);
      for (; d.getTime() <= hi; d.setHours(d.getHours() + hours)) out.push(d.getTime());
    } else if (unit === "d") {
      d.setHours(0, 0, 0, 0);
      if (d.getTime() < lo) d.setDate(d.getDate() + 1);
      for (; d.getTime() <= hi; d.setDate(d.getDate() + step / D)) out.push(d.getTime());
    } else {
      const months = unit === "y" ? 12 * Math.round(step / (365 * D)) : Math.round(step / (30 * D));
      d.setHours(0, 0, 0, 0); d.setDate(1);
      if (unit === "y") d.setMonth(0);
      while (d.getTime() < lo) d.setMonth(d.getMonth() + months);
      for (; d.getTime() <= hi; d.setMonth(d.getMonth() + months)) out.push(d.getTime());
    }
    const byTime = span <= 3 * D;
    return out.map((ms) => {
      const t = new Date(ms);
      const day = `${p2(t.getDate())} ${MONTHS[t.getMonth()]}`;
      return { ms, lines: byTime ? [`${p2(t.getHours())}:${p2(t.getMinutes())}`, day] : [day, String(t.getFullYear())] };
    });
  }

  /** x range of these times: a day either side of one point (or of points within an hour),
   * else 4 % of the span either side. */
  function timeRange(ms) {
    const lo = Math.min(...ms), hi = Math.max(...ms);
    const span = hi - lo;
    if (span < 3600e3) return [lo - 86400e3, hi + 86400e3];
    return [lo - 0.04 * span, hi + 0.04 * span];
  }

  /** Draw into `box` (a `.plot` element) and redraw when its width changes. `spec`:
   * { title, ylabel, yrange: [lo, hi], bands: [{from, to, color, label}],
   *   hlines: [{y, color, dash, label, below}], series: [{name, color, x: ms[], y: [], lo: [], hi: [],
   *   unit, legend}], legend: [{name, color, dash, marker}] } */
  function render(box, spec) {
    const draw = () => {
      const W = Math.max(240, Math.round(box.clientWidth || 600));
      const H0 = Math.max(200, Math.round(parseFloat(getComputedStyle(box).minHeight) || 300));
      // legend rows under the plot: entries flow left to right, wrapping at the width
      const entries = spec.legend || [];
      const rows = []; let x = 0;
      for (const e of entries) {
        const w = 40 + 6.5 * e.name.length;
        if (!rows.length || x + w > W - 16) { rows.push([]); x = 0; }
        rows[rows.length - 1].push({ e, x }); x += w;
      }
      const M = { l: 60, r: 16, t: 36, b: 46 + 19 * rows.length + (rows.length ? 6 : 0) };
      const Hgt = H0 + Math.max(0, M.b - 90);
      const pw = W - M.l - M.r, ph = Hgt - M.t - M.b;
      const [x0, x1] = spec.xrange; const [y0, y1] = spec.yrange;
      const X = (v) => M.l + ((v - x0) / (x1 - x0 || 1)) * pw;
      const Y = (v) => M.t + ph - ((v - y0) / (y1 - y0 || 1)) * ph;
      const svg = el("svg", { class: "svgplot", width: W, height: Hgt, viewBox: `0 0 ${W} ${Hgt}`, role: "img",
        "font-family": FONT, "font-size": 12, "aria-label": spec.title });
      const clipId = `clip-${box.id || Math.random().toString(36).slice(2)}`;
      const defs = el("defs"); const clip = el("clipPath", { id: clipId });
      clip.append(el("rect", { x: M.l, y: M.t, width: pw, height: ph })); defs.append(clip); svg.append(defs);
      svg.append(el("text", { x: M.l, y: 22, "font-size": 13, fill: "#444" }, spec.title));
      const plot = el("g", { "clip-path": `url(#${clipId})` });
      for (const b of spec.bands || []) {
        const top = Math.min(b.to, y1);
        if (b.from >= top) continue;
        plot.append(el("rect", { x: M.l, width: pw, y: Y(top), height: Y(b.from) - Y(top), fill: b.color, "fill-opacity": 0.12 }));
      }
      // grid and axes
      const yt = linearTicks(y0, y1, Math.max(3, Math.floor(ph / 45)));
      const grid = el("g", { stroke: "#eee", "stroke-width": 1 });
      for (const v of yt.ticks) {
        grid.append(el("line", { x1: M.l, x2: M.l + pw, y1: Y(v), y2: Y(v) }));
        svg.append(el("text", { class: "ytick", x: M.l - 6, y: Y(v) + 4, "text-anchor": "end", fill: "#444" }, tickText(v, yt.step)));
      }
      const xt = dateTicks(x0, x1, Math.max(3, Math.min(8, Math.floor(pw / 100))));
      for (const t of xt) {
        grid.append(el("line", { x1: X(t.ms), x2: X(t.ms), y1: M.t, y2: M.t + ph }));
        const lab = el("text", { class: "xtick", x: X(t.ms), y: M.t + ph + 16, "text-anchor": "middle", fill: "#444" });
        t.lines.forEach((s, i) => lab.append(el("tspan", { x: X(t.ms), dy: i ? 14 : 0 }, s)));
        svg.append(lab);
      }
      svg.insertBefore(grid, svg.children[2] || null);
      svg.append(plot);
      svg.append(el("rect", { x: M.l, y: M.t, width: pw, height: ph, fill: "none", stroke: "#ccc" }));
      if (spec.ylabel) {
        svg.append(el("text", { x: 14, y: M.t + ph / 2, transform: `rotate(-90 14 ${M.t + ph / 2})`, "text-anchor": "middle", fill: "#444" }, spec.ylabel));
      }
      for (const b of spec.bands || []) {
        const top = Math.min(b.to, y1);
        if (b.label && b.from < top) {
          svg.append(el("text", { class: "band-label", x: M.l + 4, y: (Y(b.from) + Y(top)) / 2 + 3, "font-size": 10, fill: "#52606d" }, b.label));
        }
      }
      for (const l of spec.hlines || []) {
        if (l.y < y0 || l.y > y1) continue;
        plot.append(el("line", { x1: M.l, x2: M.l + pw, y1: Y(l.y), y2: Y(l.y), stroke: l.color, "stroke-width": 1.2, "stroke-dasharray": DASH[l.dash || "solid"] }));
        svg.append(el("text", { class: "hline-label", x: M.l + pw - 3, y: Y(l.y) + (l.below ? 11 : -3), "text-anchor": "end", "font-size": 10, fill: l.color }, l.label));
      }
      for (const s of spec.series) {
        const g = el("g", { class: "series", "data-name": s.name });
        const pts = s.x.map((xv, i) => [xv, s.y[i], i]).filter(([, yv]) => yv !== null && yv !== undefined && Number.isFinite(Number(yv)));
        if (s.lo && s.hi) {
          for (const [xv, yv, i] of pts) {
            const lo = s.lo[i], hi = s.hi[i];
            if (lo === null || lo === undefined || hi === null || hi === undefined) continue;
            const cx = X(xv);
            g.append(el("path", { d: `M${cx - 4},${Y(hi)}h8M${cx},${Y(hi)}V${Y(lo)}M${cx - 4},${Y(lo)}h8`, stroke: s.errorColor || s.color, "stroke-width": 1.2, fill: "none" }));
          }
        }
        if (pts.length > 1) {
          g.append(el("polyline", { points: pts.map(([xv, yv]) => `${X(xv).toFixed(1)},${Y(yv).toFixed(1)}`).join(" "), fill: "none", stroke: s.color, "stroke-width": s.width || 1.5 }));
        }
        for (const [xv, yv, i] of pts) {
          const c = el("circle", { cx: X(xv).toFixed(1), cy: Y(yv).toFixed(1), r: s.size || 3.5, fill: s.color });
          const iv = s.lo && s.hi && s.lo[i] !== null && s.lo[i] !== undefined ? ` (${GW.fmt(s.lo[i], 3)} – ${GW.fmt(s.hi[i], 3)})` : "";
          c.append(el("title", {}, `${when(xv)}\n${s.name}: ${GW.fmt(yv, 3)}${s.unit ? ` ${s.unit}` : ""}${iv}`));
          g.append(c);
        }
        plot.append(g);
      }
      rows.forEach((row, r) => {
        const ly = Hgt - 8 - 19 * (rows.length - 1 - r);
        for (const { e, x: lx } of row) {
          const g = el("g", { class: "legend-item" });
          g.append(el("line", { x1: 8 + lx, x2: 8 + lx + 28, y1: ly - 4, y2: ly - 4, stroke: e.color, "stroke-width": 1.5, "stroke-dasharray": DASH[e.dash || "solid"] }));
          if (e.marker) g.append(el("circle", { cx: 8 + lx + 14, cy: ly - 4, r: 3.5, fill: e.color }));
          g.append(el("text", { x: 8 + lx + 34, y: ly, "font-size": 11, fill: "#444" }, e.name));
          svg.append(g);
        }
      });
      while (box.firstChild) box.removeChild(box.firstChild);
      box.append(svg);
      return W;
    };
    let width = draw();
    if (typeof ResizeObserver === "function" && !box.svgplotObserved) {
      box.svgplotObserved = true;
      let queued = false;
      new ResizeObserver(() => {
        if (queued || !box.isConnected) return;
        queued = true;
        requestAnimationFrame(() => { queued = false; if (Math.round(box.clientWidth) !== width) width = draw(); });
      }).observe(box);
    }
    box.svgplotSpec = spec;
  }

  /** Wear over time (mm): estimates with their intervals as error bars, the condition bands
   * named at the left, the alarm thresholds labelled (rise solid, clear dotted: the
   * hysteresis), and a legend. `pts`: [{t, wear, lo, hi}], `th`: the asset's thresholds. */
  function trend(box, pts, th) {
    const ms = pts.map((p) => new Date(p.t).getTime());
    const num = (v) => (v === null || v === undefined ? null : Number(v));
    const top = Math.max(0.42, ...pts.map((p) => num(p.hi) || 0)) * 1.02;
    const TH = [["warning_rise_mm", "warning", "#ef6c00", "solid"], ["warning_fall_mm", "warning clears", "#ef6c00", "dot"],
      ["alarm_rise_mm", "alarm", "#c62828", "solid"], ["alarm_fall_mm", "alarm clears", "#c62828", "dot"]];
    const hlines = TH.map(([k, label, color, dash]) => ({ v: Number((th || {})[k]), label, color, dash }))
      .filter((l) => Number.isFinite(l.v))
      .map((l) => ({ y: l.v, color: l.color, dash: l.dash, below: l.dash === "dot", label: `${l.label} ${GW.fmt(l.v, 2)} mm` }));
    render(box, {
      title: "wear depth over time", ylabel: "wear, mm", xrange: timeRange(ms), yrange: [0, top],
      bands: GW.WEAR_BANDS_MM.map((b) => ({ from: b.from, to: b.to, color: GW.CONDITION_COLOURS[b.condition], label: b.condition.replace("_", " ") })),
      hlines,
      series: [{ name: "wear estimate", color: "#1565c0", errorColor: "rgba(21,101,192,0.55)", unit: "mm", x: ms,
        y: pts.map((p) => num(p.wear)), lo: pts.map((p) => num(p.lo)), hi: pts.map((p) => num(p.hi)) }],
      legend: [{ name: "wear estimate", color: "#1565c0", marker: true }, { name: "alarm / warning from", color: "#c62828" },
        { name: "clears below (hysteresis)", color: "#c62828", dash: "dot" }],
    });
  }

  /** Several series over the same times on one y axis (padded to the data), with a legend.
   * `series`: [{name, color, y: []}], `times`: API times (ISO 8601). */
  function timeLines(box, times, series, { title = "", ylabel = "" } = {}) {
    const ms = times.map((t) => new Date(t).getTime());
    const ys = series.flatMap((s) => s.y).filter((v) => v !== null && v !== undefined && Number.isFinite(Number(v))).map(Number);
    let lo = ys.length ? Math.min(...ys) : 0, hi = ys.length ? Math.max(...ys) : 1;
    if (hi - lo < 1e-12) { const d = Math.abs(hi) * 0.1 || 1; lo -= d; hi += d; }
    const pad = 0.06 * (hi - lo);
    render(box, { title, ylabel, xrange: timeRange(ms), yrange: [lo - pad, hi + pad], bands: [], hlines: [],
      series: series.map((s) => ({ name: s.name, color: s.color, x: ms, y: s.y, size: 3, width: 1.2 })),
      legend: series.map((s) => ({ name: s.name, color: s.color, marker: true })) });
  }

  return { trend, timeLines, render, dateTicks, linearTicks };
})();
