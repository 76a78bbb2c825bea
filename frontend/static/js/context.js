// Diagnosis in context: the reference library's feature curves against wear at the recording's
// operating point (seed paper Fig. 9e, 10d) with the measurement placed on them.
"use strict";

document.addEventListener("DOMContentLoaded", async () => {
  const { h } = GW;
  const main = GW.frame("Diagnosis in context");
  const id = GW.param("id");
  const head = h("div", { id: "head" });
  const FEATURES = [["rms", "RMS", "m/s²"], ["kurtosis", "kurtosis", ""], ["peak_to_peak", "peak-to-peak", "m/s²"],
    ["sideband_index", "sideband index", ""]];
  const plots = FEATURES.map(([k]) => h("div", { class: "plot", id: `ctx-${k}` }));
  main.append(head, h("div", { class: "grid" }, plots));

  let rec = null;
  if (id) {
    try { rec = Shapes.recording(await GW.api(`/recordings/${encodeURIComponent(id)}`)); } catch (err) { GW.showError(head, err); return; }
  } else {
    head.append(GW.note("info", "No recording chosen: showing the library alone. Open this page from a recording to place it on the curves."));
  }
  let lib;
  try { lib = Shapes.library(await GW.api("/library")); } catch (err) { GW.showError(head, err); return; }
  if (!lib.signatures.length) { head.append(GW.note("warn", "The reference library is empty: build it with `gearwatch library build`.")); return; }

  // Nearest library grid point in (speed, torque), each axis scaled by its grid span.
  const rpms = [...new Set(lib.signatures.map((s) => s.rpm))].sort((a, b) => a - b);
  const torques = [...new Set(lib.signatures.map((s) => s.torque))].sort((a, b) => a - b);
  const span = (v) => Math.max(1e-9, v[v.length - 1] - v[0]);
  const wantR = rec && rec.rpm ? Number(rec.rpm) : rpms[Math.floor(rpms.length / 2)];
  const wantT = rec && rec.torque_nm ? Number(rec.torque_nm) : torques[0];
  let best = null;
  for (const r of rpms) for (const t of torques) {
    const dist = ((r - wantR) / span(rpms)) ** 2 + ((t - wantT) / span(torques)) ** 2;
    if (!best || dist < best.dist) best = { r, t, dist };
  }
  const curve = lib.signatures.filter((s) => s.rpm === best.r && s.torque === best.t).sort((a, b) => a.wear - b.wear);
  head.append(h("p", { class: "muted", id: "op-point" },
    `library curves at the nearest grid point ${GW.fmt(best.r, 5)} r/min, ${GW.fmt(best.t, 4)} N m`,
    rec ? ` (recording: ${GW.fmt(wantR, 5)} r/min, ${GW.fmt(wantT, 4)} N m)` : "",
    lib.hash ? ` · model ${String(lib.hash).slice(0, 12)}` : ""));
  if (rec) head.append(Cards.diagnosis(rec.diagnosis, rec.warnings));

  const d = rec ? rec.diagnosis : {};
  const f = d.features || {};
  for (const [i, [k, label, unit]] of FEATURES.entries()) {
    const x = curve.map((s) => s.wear);
    const y = curve.map((s) => Number(s.features[k]));
    const sd = curve.map((s) => Number(s.spread[k] || 0));
    const series = [
      { x: x.concat([...x].reverse()), y: y.map((v, j) => v + sd[j]).concat(y.map((v, j) => v - sd[j]).reverse()),
        fill: "toself", fillcolor: "rgba(21,101,192,0.15)", color: "rgba(0,0,0,0)", name: "library ± spread" },
      { x, y, mode: "lines+markers", color: "#1565c0", name: "library" },
    ];
    const shapes = Plots.wearBands("x");
    if (f[k] !== undefined && f[k] !== null) {
      shapes.push({ type: "line", xref: "paper", yref: "y", x0: 0, x1: 1, y0: f[k], y1: f[k], line: { color: "#c62828", dash: "dash", width: 1 } });
      if (d.wear_mm !== null && d.wear_mm !== undefined) {
        const iv = d.wear_interval_mm || [d.wear_mm, d.wear_mm];
        series.push({ x: [d.wear_mm], y: [f[k]], mode: "markers", color: "#c62828", size: 11, name: "this recording" });
        series.push({ x: [iv[0], iv[1]], y: [f[k], f[k]], mode: "lines", color: "#c62828", width: 4, name: "wear interval" });
      }
    }
    await Plots.lines(plots[i], series, { title: `${label} against wear`, xlabel: "uniform wear depth, mm",
      ylabel: unit ? `${label}, ${unit}` : label, shapes });
  }
});
