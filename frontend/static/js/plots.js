// Plot helpers on plotly.js (served from the plotly Python package, never a CDN).
// Only fixed labels and numbers go into plotly text; names from the API never do.
"use strict";

const Plots = (() => {
  const CONFIG = { responsive: true, displaylogo: false, modeBarButtonsToRemove: ["sendDataToCloud"] };
  const BASE = {
    margin: { l: 60, r: 16, t: 36, b: 46 }, font: { size: 12 },
    paper_bgcolor: "#fff", plot_bgcolor: "#fff", showlegend: false,
  };

  // a legend under the plot, anchored to the foot of the figure (not to the plot area, whose
  // height changes with the screen), so it never runs into the x-axis title on a phone
  const LEGEND_BELOW = { orientation: "h", yref: "container", y: 0, yanchor: "bottom", x: 0, font: { size: 11 } };

  /** Bottom margin (px) that holds the x-axis title and a legend of `entries` under the plot
   * `el`: on a narrow screen the legend wraps to more rows, and the margin grows with it. */
  function legendMargin(el, entries, longest = 24) {
    const width = (el && el.clientWidth) || 600;
    const perRow = Math.max(1, Math.floor(width / (40 + 6.5 * longest)));
    return 62 + 19 * Math.ceil(entries / perRow);
  }

  function layout(extra) {
    const out = Object.assign({}, BASE, extra);
    out.margin = Object.assign({}, BASE.margin, extra && extra.margin);
    return out;
  }

  // plotly.js is never a blocking script. Pages that draw on their first load
  // (<body data-plotly="eager">, app/api/routes/pages.py) preload it with the page and start it
  // here, before their own requests go out, so it is parsed while the service answers; the
  // others (upload, calibration) load it with their first plot.
  const PLOTLY_SRC = "/static/vendor/plotly-gearwatch.min.js";
  let loading = null;
  function ready() {
    if (typeof Plotly !== "undefined") return Promise.resolve();
    if (!loading) {
      loading = new Promise((resolve, reject) => {
        const s = document.createElement("script");
        s.src = PLOTLY_SRC;
        s.onload = () => resolve();
        s.onerror = () => { loading = null; reject(new Error("the plotting library could not be loaded: reload the page")); };
        document.head.append(s);
      });
    }
    return loading;
  }
  if (document.body && document.body.dataset.plotly === "eager") ready().catch(() => {});

  // tick labels are drawn where they fall: plotly's default ("hide past div") measures every
  // label's box to hide those past the figure's edge, a forced layout per label (a fifth of a
  // plot's drawing); the margins keep them inside the figure
  const TICKS = { ticklabeloverflow: "allow" };
  // every axis of these helpers is numeric: said, so plotly does not scan the data for dates
  // and categories to guess it (draw() callers with other axes say theirs)
  const LINEAR = { type: "linear" };

  async function draw(el, traces, lay) {
    await ready();
    const full = layout(lay);
    for (const k of Object.keys(full)) if (/^[xy]axis\d*$/.test(k)) full[k] = Object.assign({}, TICKS, full[k]);
    if (!full.xaxis) full.xaxis = Object.assign({}, TICKS);
    if (!full.yaxis) full.yaxis = Object.assign({}, TICKS);
    for (const t of traces) if (t.colorbar) t.colorbar = Object.assign({}, TICKS, t.colorbar);
    // a legend of many rows (a phone) takes its room below the plot, not out of the plot
    if (full.margin.b > 110) full.height = (parseFloat(getComputedStyle(el).minHeight) || 300) + full.margin.b - 90;
    return Plotly.newPlot(el, traces, full, CONFIG);
  }

  /** Marker lines from the server's answer: the spectrum's located mesh harmonics and shaft
   * sidebands (on the asset's gearbox), or only the diagnosis' 1x mesh when that is all there is.
   * Never tooth counts assumed here. */
  function markerLines(spec, meshHz) {
    const lines = [];
    const harm = (spec && spec.harmonics) || [];
    if (harm.length) {
      for (const m of harm) lines.push({ hz: Number(m.hz), kind: "mesh", label: `${m.harmonic}× mesh`, harmonic: m.harmonic });
    } else if (meshHz) {
      lines.push({ hz: Number(meshHz), kind: "mesh", label: "1× mesh", harmonic: 1 });
    }
    for (const sb of (spec && spec.sidebands) || []) {
      const hz = Number(sb.predicted_hz !== undefined ? sb.predicted_hz : sb.hz);
      const shaft = sb.shaft === "wheel" ? "fw" : "fp";
      const n = Math.abs(Number(sb.order));
      lines.push({ hz, kind: "sideband", shaft, harmonic: sb.harmonic, order: sb.order,
        label: `${sb.order > 0 ? "+" : "−"}${n}${shaft === "fp" ? " fp" : " fw"}` });
    }
    return lines.filter((l) => Number.isFinite(l.hz));
  }

  /** Shapes and annotations: mesh harmonics solid and labelled, sidebands dotted; sideband
   * labels (zooms) horizontal on three staggered rows, one dropped where it would overlap. */
  function markers(lines, xmin, xmax, { labelSidebands = false, widthPx = 600 } = {}) {
    const shapes = []; const annotations = [];
    const span = Math.max(1e-9, xmax - xmin);
    const gap = 42 / Math.max(120, widthPx - 80);  // a label is ~40 px wide: fraction of the x axis
    const lastX = [-Infinity, -Infinity, -Infinity];
    const visible = lines.filter((l) => l.hz >= xmin && l.hz <= xmax).sort((a, b) => a.hz - b.hz);
    for (const l of visible) {
      const mesh = l.kind === "mesh";
      shapes.push({
        type: "line", xref: "x", yref: "paper", x0: l.hz, x1: l.hz, y0: 0, y1: 1,
        line: { color: mesh ? "#c62828" : (l.shaft === "fp" ? "#1565c0" : "#6a1b9a"),
          width: mesh ? 1.5 : 1, dash: mesh ? "solid" : "dot" },
        name: mesh ? "mesh" : "sideband",
      });
      if (mesh) {
        annotations.push({ x: l.hz, y: 1, xref: "x", yref: "paper", yanchor: "bottom", text: l.label,
          showarrow: false, font: { size: 11, color: "#c62828" } });
      } else if (labelSidebands) {
        // a label is ~7 % of a zoom plot wide: take the first row where it does not touch the last one
        const row = [0, 1, 2].find((r) => (l.hz - lastX[r]) / span > gap);
        if (row === undefined) continue;
        lastX[row] = l.hz;
        annotations.push({ x: l.hz, y: 0.97 - 0.07 * row, xref: "x", yref: "paper", yanchor: "top", text: l.label,
          showarrow: false, bgcolor: "rgba(255,255,255,0.85)",
          font: { size: 10, color: l.shaft === "fp" ? "#1565c0" : "#6a1b9a" } });
      }
    }
    return { shapes, annotations };
  }

  /** Amplitude spectrum with the server's mesh harmonics and sidebands marked; measured
   * sidebands as dots; a legend says which line is which. */
  function spectrum(el, spec, meshHz, { xmin = 0, xmax = null, title = "Amplitude spectrum", sidebands = [],
    labelSidebands = false, unit = "m/s²", legend: withLegend = true } = {}) {
    const f = spec.freq; const a = spec.amp;
    const hi = xmax === null ? f[f.length - 1] : xmax;
    const i0 = lowerBound(f, xmin); const i1 = Math.min(f.length, lowerBound(f, hi) + 1);
    const traces = [{ x: f.slice(i0, i1), y: a.slice(i0, i1), type: "scatter", mode: "lines",
      line: { color: "#37474f", width: 1 }, name: "spectrum", hovertemplate: "%{x:.1f} Hz<br>%{y:.3g}<extra></extra>" }];
    const sb = sidebands.filter((s) => s.hz >= xmin && s.hz <= hi);
    if (sb.length) {
      traces.push({ x: sb.map((s) => s.hz), y: sb.map((s) => s.amplitude), type: "scatter", mode: "markers",
        marker: { color: "#1565c0", size: 7, symbol: "diamond" }, name: "measured sidebands",
        hovertemplate: "sideband %{x:.1f} Hz<br>%{y:.3g}<extra></extra>" });
    }
    const lines = markerLines(spec, meshHz);
    const m = markers(lines, xmin, hi, { labelSidebands, widthPx: el.clientWidth || 600 });
    // legend entries for the marker lines (shapes have none): empty traces with the same style
    const legend = [["mesh harmonic k·f_m", "#c62828", "solid"], ["sideband ± n·f_p (pinion)", "#1565c0", "dot"],
      ["sideband ± n·f_w (wheel)", "#6a1b9a", "dot"]]
      .filter(([, , dash], i) => (i === 0 ? lines.some((l) => l.kind === "mesh") : lines.some((l) => l.kind === "sideband" && l.shaft === (i === 1 ? "fp" : "fw"))))
      .map(([name, color, dash]) => ({ x: [null], y: [null], type: "scatter", mode: "lines", name, line: { color, dash, width: 1.5 }, hoverinfo: "skip" }));
    return draw(el, traces.concat(legend), { title: { text: title, font: { size: 13 } }, shapes: m.shapes, annotations: m.annotations,
      xaxis: { ...LINEAR, title: { text: "frequency, Hz" }, range: [xmin, hi] }, yaxis: { ...LINEAR, title: { text: `amplitude, ${unit}` } },
      margin: { t: 48, b: withLegend ? legendMargin(el, traces.length + legend.length) : 46 }, showlegend: withLegend, legend: LEGEND_BELOW });
  }

  function lowerBound(arr, x) {
    let lo = 0; let hi = arr.length;
    while (lo < hi) { const mid = (lo + hi) >> 1; if (arr[mid] < x) lo = mid + 1; else hi = mid; }
    return lo;
  }

  /** Line plot of one or more (x, y) series (`xaxis`: extra x-axis settings). */
  function lines(el, series, { title = "", xlabel = "", ylabel = "", shapes = [], showlegend = false, xaxis = {} } = {}) {
    const named = series.filter((s) => s.name && s.showlegend !== false);
    const longest = Math.max(8, ...named.map((s) => String(s.name).length));
    const traces = series.map((s) => ({ x: s.x, y: s.y, type: "scatter", mode: s.mode || "lines", name: s.name || "",
      line: { width: s.width || 1.2, color: s.color }, marker: { size: s.size || 4, color: s.color },
      fill: s.fill, fillcolor: s.fillcolor, showlegend: s.showlegend }));
    return draw(el, traces, { title: { text: title, font: { size: 13 } }, xaxis: Object.assign({ ...LINEAR, title: { text: xlabel } }, xaxis),
      yaxis: { ...LINEAR, title: { text: ylabel } }, shapes, showlegend, legend: LEGEND_BELOW,
      margin: { b: showlegend ? legendMargin(el, named.length, longest) : 46 } });
  }

  /** Wear alarm bands (healthy / early / worn / severe) as horizontal or vertical rectangles. */
  function wearBands(axis = "y") {
    return GW.WEAR_BANDS_MM.map((b) => (axis === "y"
      ? { type: "rect", xref: "paper", yref: "y", x0: 0, x1: 1, y0: b.from, y1: b.to, layer: "below",
        fillcolor: GW.CONDITION_COLOURS[b.condition], opacity: 0.12, line: { width: 0 } }
      : { type: "rect", xref: "x", yref: "paper", y0: 0, y1: 1, x0: b.from, x1: b.to, layer: "below",
        fillcolor: GW.CONDITION_COLOURS[b.condition], opacity: 0.12, line: { width: 0 } }));
  }

  function heatmap(el, { x, y, z, title, xlabel, ylabel, zlabel }) {
    // the right margin holds the colour bar (plotly would otherwise widen it and draw again)
    return draw(el, [{ x, y, z, type: "heatmap", colorscale: "Viridis", colorbar: { title: { text: zlabel || "" } } }],
      { title: { text: title, font: { size: 13 } }, xaxis: { ...LINEAR, title: { text: xlabel } },
        yaxis: { ...LINEAR, title: { text: ylabel } }, margin: { r: 96 } });
  }

  return { ready, draw, spectrum, lines, heatmap, markers, markerLines, wearBands, layout, CONFIG };
})();
