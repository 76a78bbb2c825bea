// Fleet: the asset tree train -> car -> gearbox coloured by condition; per gearbox the trend of
// wear and features over time with the alarm bands of the condition classes.
"use strict";

document.addEventListener("DOMContentLoaded", async () => {
  const { h } = GW;
  const main = GW.frame("Fleet");
  const treeBox = h("section", { class: "card", id: "tree-box" }, h("h2", {}, "Assets"));
  const detail = h("section", { id: "detail" }, GW.note("info", "Choose a gearbox to see its trend."));
  main.append(h("div", { class: "split" }, treeBox, detail));

  let assets;
  try { assets = Shapes.assets(await GW.api("/assets")); } catch (err) { GW.showError(treeBox, err); return; }
  if (!assets.length) {
    treeBox.append(GW.note("info", "No assets yet: ", h("a", { href: "/" }, "upload a recording"), " with an asset name."));
    return;
  }
  const byTrain = new Map();
  for (const a of assets) {
    if (!byTrain.has(a.train)) byTrain.set(a.train, new Map());
    const cars = byTrain.get(a.train);
    if (!cars.has(a.car)) cars.set(a.car, []);
    cars.get(a.car).push(a);
  }
  const RANK = { unknown: 0, healthy: 1, early_wear: 2, worn: 3, severe: 4 };
  const worst = (list) => list.reduce((w, a) => ((RANK[a.condition] || 0) > (RANK[w] || 0) ? a.condition : w), "unknown");
  const dot = (c) => h("span", { class: `dot cond-${GW.CONDITION_COLOURS[c] ? c : "unknown"}`, title: c });
  const buttons = [];
  const tree = h("ul", { class: "tree", id: "asset-tree" },
    [...byTrain.entries()].map(([train, cars]) => h("li", {},
      h("span", { class: "node" }, dot(worst([...cars.values()].flat())), " train ", train),
      h("ul", {}, [...cars.entries()].map(([car, boxes]) => h("li", {},
        h("span", { class: "node" }, dot(worst(boxes)), " car ", car),
        h("ul", {}, boxes.map((a) => {
          const b = h("button", { type: "button", class: "gearbox", "data-asset": a.id, "data-condition": a.condition },
            dot(a.condition), h("span", { class: "asset-name" }, a.gearbox),
            h("span", { class: "muted small" }, a.wear_mm !== undefined && a.wear_mm !== null ? `${GW.fmt(a.wear_mm, 2)} mm` : ""));
          b.addEventListener("click", () => show(a, b));
          buttons.push(b);
          return h("li", {}, b);
        })))))))));
  treeBox.append(tree);

  async function show(a, button) {
    for (const b of buttons) b.classList.toggle("selected", b === button);
    GW.clear(detail);
    const wearPlot = h("div", { class: "plot tall", id: "trend-wear" });
    const featPlot = h("div", { class: "plot", id: "trend-features" });
    const list = h("div", { class: "table-wrap" });
    detail.append(h("h2", {}, "Gearbox ", h("span", { "data-testid": "asset-title" }, a.id)), h("p", {}, GW.conditionBadge(a.condition), " ",
      h("span", { id: "alarm-level" }), 
      " ", h("a", { href: `/?asset=${encodeURIComponent(a.id)}` }, "upload a recording for it")), wearPlot, featPlot, list);
    let tr;
    try { tr = Shapes.trend(await GW.api(`/assets/${encodeURIComponent(a.id)}/trend`)); } catch (err) { GW.showError(wearPlot, err); return; }
    detail.querySelector("#alarm-level").textContent = tr.alarm ? `alarm level: ${tr.alarm}` : "";
    const pts = tr.points.filter((p) => p.t);
    if (!pts.length) { GW.clear(wearPlot).append(GW.note("info", "No recordings for this gearbox yet.")); return; }
    const t = pts.map((p) => p.t);
    const hasIv = pts.some((p) => p.lo !== null && p.lo !== undefined);
    await Plots.lines(wearPlot, [
      hasIv ? { x: t.concat([...t].reverse()), y: pts.map((p) => p.hi).concat(pts.map((p) => p.lo).reverse()),
        fill: "toself", fillcolor: "rgba(21,101,192,0.15)", color: "rgba(0,0,0,0)", name: "interval" } : null,
      { x: t, y: pts.map((p) => p.wear), mode: "lines+markers", color: "#1565c0", name: "wear estimate" },
    ].filter(Boolean), { title: "wear depth over time, with the alarm bands", xlabel: "time", ylabel: "wear, mm",
      shapes: Plots.wearBands("y").concat(alarmLines(tr.thresholds)) });
    Plotly.relayout(wearPlot, { "yaxis.range": [0, 0.42] });
    const feats = [["rms", "RMS", "#37474f"], ["kurtosis", "kurtosis", "#6a1b9a"], ["peak_to_peak", "peak-to-peak", "#ef6c00"]];
    await Plots.lines(featPlot, feats.map(([k, label, color]) => ({ x: t, y: pts.map((p) => p.features[k]),
      mode: "lines+markers", name: label, color })), { title: "features over time", xlabel: "time", showlegend: true });
    list.append(h("table", { id: "trend-table" },
      h("thead", {}, h("tr", {}, ["time", "wear, mm", "condition", "alarm", ""].map((c) => h("th", {}, c)))),
      h("tbody", {}, [...pts].reverse().map((p) => h("tr", {}, h("td", {}, p.t), h("td", { class: "num" }, GW.fmt(p.wear, 2)),
        h("td", {}, GW.conditionBadge(p.condition)), h("td", {}, p.alarm ?? "–"),
        h("td", {}, p.recording !== undefined ? h("a", { href: `/recording.html?id=${encodeURIComponent(p.recording)}` }, "open") : ""))))));
  }
  // Alarm thresholds of the trend (rise solid, fall dotted: the hysteresis of the alarm level).
  function alarmLines(th) {
    const out = [];
    for (const [k, v] of Object.entries(th || {})) {
      if (typeof v !== "number") continue;
      const alarm = k.startsWith("alarm");
      out.push({ type: "line", xref: "paper", yref: "y", x0: 0, x1: 1, y0: v, y1: v,
        line: { color: alarm ? "#c62828" : "#ef6c00", width: 1, dash: k.includes("fall") ? "dot" : "solid" } });
    }
    return out;
  }
  const pre = GW.param("asset");
  const first = buttons.find((b) => b.dataset.asset === pre) || buttons[0];
  first.click();
});
