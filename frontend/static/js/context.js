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
  const grid = h("div", { class: "grid" }, plots);
  main.append(head, grid);

  let rec = null;
  if (id) {
    try { rec = Shapes.recording(await GW.api(`/recordings/${encodeURIComponent(id)}`)); } catch (err) { grid.remove(); GW.showError(head, err); return; }
  } else {
    head.append(GW.note("info", "No recording chosen: showing the library alone. Open this page from a recording to place it on the curves."));
  }
  let lib;
  // the library this recording's diagnosis matches against: its asset's, or the reference one
  const which = rec && rec.asset ? `asset=${encodeURIComponent(rec.asset)}` : "reference=true";
  try { lib = Shapes.library(await GW.api(`/library?${which}&limit=10000`)); } catch (err) { grid.remove(); GW.showError(head, err); return; }
  if (!lib.signatures.length) {
    grid.remove();  // no curves to draw: no empty plot boxes either
    head.append(GW.note("warn", "The reference library is empty: ask an administrator to build it. Until then every diagnosis says unknown."),
      id ? h("p", {}, h("a", { href: `/recording.html?id=${encodeURIComponent(id)}` }, "Back to the recording")) : null);
    return;
  }

  // The library interpolated to the recording's operating point as the matcher does it
  // (diagnostics/matching.py): linear in shaft speed and in log torque between the bracketing
  // grid levels, clamped at the grid's edges (and then said so).
  const rpms = [...new Set(lib.signatures.map((s) => s.rpm))].sort((a, b) => a - b);
  const torques = [...new Set(lib.signatures.map((s) => s.torque))].sort((a, b) => a - b);
  const wears = [...new Set(lib.signatures.map((s) => s.wear))].sort((a, b) => a - b);
  const wantR = rec && rec.rpm ? Number(rec.rpm) : rpms[Math.floor(rpms.length / 2)];
  const wantT = rec && rec.torque_nm ? Number(rec.torque_nm) : torques[0];
  const bracket = (levels, x, f = (v) => v) => {
    if (levels.length === 1) return { pairs: [[levels[0], 1]], clamped: x !== levels[0] };
    const clamped = x < levels[0] || x > levels[levels.length - 1];
    const xc = Math.min(Math.max(x, levels[0]), levels[levels.length - 1]);
    let i = 0;
    while (i < levels.length - 2 && xc > levels[i + 1]) i++;
    const a = f(levels[i]), b = f(levels[i + 1]);
    const u = b > a ? (f(xc) - a) / (b - a) : 0;
    return { pairs: [[levels[i], 1 - u], [levels[i + 1], u]], clamped };
  };
  const br = bracket(rpms, wantR), bt = bracket(torques, wantT, Math.log);
  const key = (s) => `${s.wear}|${s.rpm}|${s.torque}`;
  const byKey = new Map(lib.signatures.map((s) => [key(s), s]));
  const curve = [];
  for (const w of wears) {
    const feat = {}, spread = {};
    let ok = true;
    for (const [k] of FEATURES) {
      let y = 0, sd = 0;
      for (const [r, wr] of br.pairs) for (const [t, wt] of bt.pairs) {
        if (wr * wt === 0) continue;
        const sig = byKey.get(`${w}|${r}|${t}`);
        const v = sig ? Number(sig.features[k]) : NaN;
        if (!Number.isFinite(v)) { ok = false; continue; }
        y += wr * wt * v; sd += wr * wt * Number(sig.spread[k] || 0);
      }
      feat[k] = y; spread[k] = sd;
    }
    if (ok) curve.push({ wear: w, features: feat, spread });
  }
  const clamped = br.clamped || bt.clamped;
  head.append(h("p", { class: "muted", id: "op-point" },
    `library curves interpolated to ${GW.fmt(wantR, 5)} r/min, ${GW.fmt(wantT, 4)} N m ` +
    "(linear in speed and log torque, as the matcher)",
    clamped ? ` · outside the library's grid (${GW.fmt(rpms[0], 5)}–${GW.fmt(rpms[rpms.length - 1], 5)} r/min, ` +
      `${GW.fmt(torques[0], 4)}–${GW.fmt(torques[torques.length - 1], 4)} N m): held at its nearest edge` : "",
    rec ? "" : " (no recording: the grid's middle speed and lowest torque)",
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
