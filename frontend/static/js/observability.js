// Where to record: the predicted width of the 95 % wear interval over the gearbox's speed and
// torque range (GET /api/v1/observability), as a heat map, with the advice for the narrowest.
"use strict";

document.addEventListener("DOMContentLoaded", () => {
  const { h } = GW;
  const main = GW.frame("Where to record");
  const asset = h("input", { name: "asset", id: "o-asset", placeholder: "reference gearbox" });
  const wear = h("input", { name: "wear_mm", id: "o-wear", type: "number", step: "any", min: "0", value: "0.2" });
  const form = h("form", { class: "fields" }, h("label", {}, "asset (empty: reference gearbox)", asset),
    h("label", {}, "wear depth to predict for, mm", wear),
    h("div", { class: "actions" }, h("button", { class: "primary", type: "submit" }, "Map")));
  const msg = h("div");
  const advice = h("p", { id: "o-advice", class: "advice" });
  const plot = h("div", { class: "plot tall", id: "observability" });
  main.append(h("section", { class: "card" }, h("h2", {}, "Predicted wear-interval width"),
    h("p", {}, "How precisely a recording taken at each operating point would locate the wear: the 95 % interval ",
      "width the diagnosis is predicted to give there. Narrow is good."), form, msg, advice, plot));

  async function draw() {
    GW.clear(msg); advice.textContent = "";
    const w = Number(wear.value);
    if (!Number.isFinite(w) || w < 0) { msg.append(GW.note("error", "the wear depth must be a non-negative number of mm, e.g. 0.2")); return; }
    const q = new URLSearchParams({ wear_mm: String(w) });
    if (asset.value.trim()) q.set("asset", asset.value.trim());
    msg.append(GW.note("info", "computing the map (the first request of a library takes several seconds)…"));
    try {
      const d = await GW.api(`/observability?${q}`);
      GW.clear(msg);
      advice.textContent = d.advice[0].toUpperCase() + d.advice.slice(1) + ".";
      await Plots.heatmap(plot, { x: d.rpm, y: d.torque_nm, z: d.interval_width_mm,
        title: `predicted 95 % interval width at ${GW.fmt(d.wear_mm, 2)} mm wear`,
        xlabel: "pinion speed, r/min", ylabel: "torque, N m", zlabel: "width, mm" });
    } catch (err) { GW.clear(msg); GW.showError(msg, err); }
  }
  form.addEventListener("submit", (e) => { e.preventDefault(); draw(); });
  draw();
});
