// Plot helpers on plotly.js (served from the plotly Python package, never a CDN).
// Only fixed labels and numbers go into plotly text; names from the API never do.
"use strict";

const Plots = (() => {
  const CONFIG = { responsive: true, displaylogo: false, modeBarButtonsToRemove: ["sendDataToCloud"] };
  const BASE = {
    margin: { l: 60, r: 16, t: 36, b: 46 }, font: { size: 12 },
    paper_bgcolor: "#fff", plot_bgcolor: "#fff", showlegend: false,
  };

  function layout(extra) {
    const out = Object.assign({}, BASE, extra);
    out.margin = Object.assign({}, BASE.margin, extra && extra.margin);
    return out;
  }

  function draw(el, traces, lay) {
    return Plotly.newPlot(el, traces, layout(lay), CONFIG);
  }

  /** Mesh harmonics k*f_m (k = 1..nHarm) and shaft sidebands k*f_m +- n*f_s (n = 1..nSide). */
  function meshLines(meshHz, nHarm = 3, nSide = 3, teeth = GW.TEETH) {
    const shafts = GW.shaftsFromMesh(meshHz, teeth);
    const lines = [];
    for (let k = 1; k <= nHarm; k++) {
      lines.push({ hz: k * meshHz, kind: "mesh", label: `${k}× mesh`, harmonic: k, order: 0 });
      for (const [name, fs] of [["fp", shafts.pinion], ["fw", shafts.wheel]]) {
        for (let n = 1; n <= nSide; n++) {
          for (const s of [-1, 1]) {
            lines.push({ hz: k * meshHz + s * n * fs, kind: "sideband", shaft: name, harmonic: k,
              order: s * n, label: `${s > 0 ? "+" : "−"}${n}${name}` });
          }
        }
      }
    }
    return lines;
  }

  /** Shapes and annotations marking mesh harmonics (solid, labelled) and sidebands (dotted). */
  function markers(meshHz, xmin, xmax, { labelSidebands = false, teeth = GW.TEETH } = {}) {
    const shapes = []; const annotations = [];
    for (const l of meshLines(meshHz, 3, 3, teeth)) {
      if (l.hz < xmin || l.hz > xmax) continue;
      const mesh = l.kind === "mesh";
      shapes.push({
        type: "line", xref: "x", yref: "paper", x0: l.hz, x1: l.hz, y0: 0, y1: 1,
        line: { color: mesh ? "#c62828" : (l.shaft === "fp" ? "#1565c0" : "#6a1b9a"),
          width: mesh ? 1.5 : 1, dash: mesh ? "solid" : "dot" },
        name: l.kind === "mesh" ? "mesh" : "sideband",
      });
      if (mesh || labelSidebands) {
        annotations.push({ x: l.hz, y: 1, xref: "x", yref: "paper", yanchor: "bottom",
          text: l.label, showarrow: false, font: { size: mesh ? 11 : 9, color: mesh ? "#c62828" : "#1565c0" },
          textangle: mesh ? 0 : -90 });
      }
    }
    return { shapes, annotations };
  }

  /** Amplitude spectrum with mesh harmonics and sidebands marked; measured sidebands as dots. */
  function spectrum(el, spec, meshHz, { xmin = 0, xmax = null, title = "Amplitude spectrum", sidebands = [],
    labelSidebands = false, unit = "m/s²", teeth = GW.TEETH } = {}) {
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
    const m = meshHz ? markers(meshHz, xmin, hi, { labelSidebands, teeth }) : { shapes: [], annotations: [] };
    return draw(el, traces, { title: { text: title, font: { size: 13 } }, shapes: m.shapes, annotations: m.annotations,
      xaxis: { title: { text: "frequency, Hz" }, range: [xmin, hi] }, yaxis: { title: { text: `amplitude, ${unit}` } },
      margin: { t: 48 } });
  }

  function lowerBound(arr, x) {
    let lo = 0; let hi = arr.length;
    while (lo < hi) { const mid = (lo + hi) >> 1; if (arr[mid] < x) lo = mid + 1; else hi = mid; }
    return lo;
  }

  /** Line plot of one or more (x, y) series. */
  function lines(el, series, { title = "", xlabel = "", ylabel = "", shapes = [], showlegend = false } = {}) {
    const traces = series.map((s) => ({ x: s.x, y: s.y, type: "scatter", mode: s.mode || "lines", name: s.name || "",
      line: { width: s.width || 1.2, color: s.color }, marker: { size: s.size || 4, color: s.color },
      fill: s.fill, fillcolor: s.fillcolor, showlegend: s.showlegend }));
    return draw(el, traces, { title: { text: title, font: { size: 13 } }, xaxis: { title: { text: xlabel } },
      yaxis: { title: { text: ylabel } }, shapes, showlegend, legend: { orientation: "h", y: -0.25 } });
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
    return draw(el, [{ x, y, z, type: "heatmap", colorscale: "Viridis", colorbar: { title: { text: zlabel || "" } } }],
      { title: { text: title, font: { size: 13 } }, xaxis: { title: { text: xlabel } }, yaxis: { title: { text: ylabel } } });
  }

  return { draw, spectrum, lines, heatmap, markers, meshLines, wearBands, layout, CONFIG };
})();
