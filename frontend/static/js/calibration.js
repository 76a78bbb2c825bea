// Calibration: the closed loop on a recording — residual before and after, the effects added with
// their evidence, and every candidate scored (the `calibrate --json` object of interfaces.md).
"use strict";

document.addEventListener("DOMContentLoaded", () => {
  const { h } = GW;
  const main = GW.frame("Calibration");
  const rid = h("input", { name: "recording_id", id: "c-recording", value: GW.param("id") || "", placeholder: "recording id" });
  const form = h("form", { class: "fields card", id: "cal-form" }, h("label", {}, "recording", rid),
    h("div", { class: "actions" }, h("button", { class: "primary", type: "submit" }, "Calibrate")));
  const progress = GW.progressBar(); progress.hidden = true;
  const msg = h("div", { "aria-live": "polite" });
  const out = h("div", { id: "cal-result" });
  main.append(h("p", { class: "muted" }, "Fits the model to one recording: each candidate effect is tried and kept only when it ",
    "earns its place by reducing the residual."), form, progress, msg, out);

  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    GW.clear(msg); GW.clear(out);
    const id = rid.value.trim();
    if (!id) { msg.append(GW.note("error", "give the id of a stored recording (open one from the fleet page)")); return; }
    progress.hidden = false; progress.set(null, "calibrating…");
    try {
      let r = await GW.api("/calibrations", { method: "POST", body: { recording_id: /^\d+$/.test(id) ? Number(id) : id } });
      const jobId = r && r.error_before === undefined ? Shapes.pick(r, "job_id") : undefined;
      if (jobId !== undefined) r = Shapes.jobResult(await GW.pollJob(jobId, (p) => progress.set(p, `calibrating ${Math.round(p * 100)} %`)));
      progress.set(1, "done");
      await render(r);
    } catch (err) { progress.hidden = true; GW.showError(msg, err); }
  });

  async function render(r) {
    const bars = h("div", { class: "plot", id: "cal-error" });
    out.append(h("section", { class: "card" }, h("h2", {}, "Residual"), h("p", { class: "muted" }, r.metric || ""), bars));
    await Plots.draw(bars, [{ type: "bar", x: ["before", "after"], y: [r.error_before, r.error_after],
      marker: { color: ["#c62828", "#2e7d32"] }, text: [GW.fmt(r.error_before), GW.fmt(r.error_after)], textposition: "auto" }],
    { title: { text: "model-to-measurement error", font: { size: 13 } }, yaxis: { title: { text: "error" }, rangemode: "tozero" } });
    const effects = r.effects_added || [];
    out.append(h("section", { class: "card" }, h("h2", {}, "Effects added"),
      effects.length ? h("div", { class: "table-wrap" }, h("table", { id: "effects" },
        h("thead", {}, h("tr", {}, ["effect", "parameters", "error reduction", "evidence"].map((c) => h("th", {}, c)))),
        h("tbody", {}, effects.map((ef) => h("tr", {}, h("td", {}, ef.name),
          h("td", {}, Object.entries(ef.parameters || {}).map(([k, v]) => `${k} = ${typeof v === "number" ? GW.fmt(v, 4) : v}`).join(", ")),
          h("td", { class: "num" }, GW.fmt(ef.error_reduction, 3)), h("td", {}, ef.evidence || "")))))))
        : GW.note("info", "No candidate effect earned its place: the model explains this recording as it is.")));
    const cands = r.candidates || [];
    out.append(h("section", { class: "card" }, h("h2", {}, "Every candidate, scored"), h("div", { class: "table-wrap" },
      h("table", { id: "candidates" }, h("thead", {}, h("tr", {}, ["candidate", "error after", "accepted"].map((c) => h("th", {}, c)))),
        h("tbody", {}, cands.map((c) => h("tr", {}, h("td", {}, c.name), h("td", { class: "num" }, GW.fmt(c.error_after, 3)),
          h("td", {}, c.accepted ? "yes" : "no"))))))));
  }
});
