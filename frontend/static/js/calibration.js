// Calibration: the closed loop on a recording — residual before and after, the effects added with
// their evidence, and every candidate scored (the `calibrate --json` object of interfaces.md).
"use strict";

document.addEventListener("DOMContentLoaded", () => {
  const { h } = GW;
  const main = GW.frame("Calibration", { role: "ingest" });
  const field = (name, label, attrs = {}) => h("label", {}, label, h("input", Object.assign({ name, id: `c-${name}` }, attrs)));
  const form = h("form", { class: "fields card", id: "cal-form" },
    h("label", {}, "recording file (CSV, WAV, .npy)", h("input", { type: "file", name: "file", id: "c-file", accept: ".csv,.gz,.wav,.npy" })),
    field("asset", "asset", { autocomplete: "off" }),
    field("rpm", "pinion speed, r/min", { type: "number", step: "any", min: "0" }),
    field("torque_nm", "torque, N m", { type: "number", step: "any", min: "0" }),
    field("fs_hz", "sampling rate, Hz (if no time column)", { type: "number", step: "any", min: "0" }),
    h("label", {}, "units", h("select", { name: "units", id: "c-units" }, h("option", { value: "m/s2" }, "m/s²"), h("option", { value: "g" }, "g"))),
    h("div", { class: "actions" }, h("button", { class: "primary", type: "submit" }, "Calibrate")));
  const progress = GW.progressBar(); progress.hidden = true;
  const msg = h("div", { "aria-live": "polite" });
  const out = h("div", { id: "cal-result" });
  main.append(h("p", { class: "muted" }, "Fits the model to one recording: each candidate effect is tried and kept only when it ",
    "earns its place by reducing the residual."), form, progress, msg, out);

  const rid = GW.param("id");
  if (rid) {
    GW.api(`/recordings/${encodeURIComponent(rid)}`).then((r) => {
      for (const k of ["asset", "rpm", "torque_nm", "units"]) if (r[k] !== null && r[k] !== undefined) form.elements[k].value = String(r[k]);
      msg.append(GW.note("info", "Operating point taken from recording ", h("strong", {}, r.filename), "; choose the same file to calibrate on it."));
      showAssetState(r.asset);
    }).catch((err) => GW.showError(msg, err));
  }

  const confirmBox = h("div", { id: "cal-confirm" });
  form.after(confirmBox);
  let confirmed = false;

  // Undo: back to the asset's uncalibrated model (DELETE /assets/{asset}/calibration, admin).
  function undoButton(asset) {
    const b = h("button", { type: "button", id: "cal-undo" }, `Undo: back to the uncalibrated model of ${asset}`);
    b.addEventListener("click", async () => {
      b.disabled = true;
      try {
        await GW.api(`/assets/${encodeURIComponent(asset)}/calibration`, { method: "DELETE" });
        b.replaceWith(GW.note("info", `Asset ${asset} uses its uncalibrated model again (the calibration stays stored).`));
      } catch (err) { b.disabled = false; b.after(GW.note("error", err.message)); }
    });
    return b;
  }

  async function showAssetState(asset) {
    if (!asset) return;
    try {
      const a = await GW.api(`/assets/${encodeURIComponent(asset)}`);
      const eff = Object.keys(a.calibrated_effects || {});
      if (eff.length) {
        msg.append(GW.note("info", `Asset ${asset} is calibrated (${eff.join(", ")}). `, undoButton(asset)));
      }
    } catch (_) { /* an asset not registered yet has no calibration */ }
  }
  form.elements.asset.addEventListener("change", () => { confirmed = false; GW.clear(confirmBox); });

  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    GW.clear(msg); GW.clear(out);
    const file = form.elements.file.files[0];
    if (!file) { msg.append(GW.note("error", "Choose the recording file to calibrate against.")); return; }
    const asset = form.elements.asset.value.trim();
    if (asset && !confirmed) {
      // ask before an asset's model changes: the service applies accepted effects to the asset
      GW.clear(confirmBox).append(GW.note("warn",
        `Effects the loop accepts will become the model of asset ${asset}: its later diagnoses use them `,
        "(you can undo this afterwards). ",
        h("button", { type: "button", class: "primary", id: "cal-apply", onclick: () => { confirmed = true; GW.clear(confirmBox); form.requestSubmit(); } },
          "Calibrate and apply"), " ",
        h("button", { type: "button", id: "cal-cancel", onclick: () => GW.clear(confirmBox) }, "Cancel")));
      return;
    }
    confirmed = false;
    const fd = new FormData();
    fd.append("file", file, file.name);
    for (const k of ["asset", "rpm", "torque_nm", "fs_hz", "units"]) {
      const v = form.elements[k].value.trim();
      if (v) fd.append(k, v);
    }
    progress.hidden = false; progress.set(0, "uploading");
    try {
      const { data } = await GW.upload("/calibrations", fd, (phase, frac) => {
        progress.set(phase === "upload" ? frac : null, phase === "upload" ? `uploading ${Math.round(frac * 100)} %` : "queued…");
      }, { Prefer: "respond-async" });
      // 202: the calibration runs as a job; follow its progress, then show its result
      const job = data && data.kind === "calibration" ? await GW.pollJob(data.id,
        (p, j) => progress.set(p, `${j.status === "queued" ? "queued" : "calibrating"} ${Math.round(p * 100)} %`)) : { result: data };
      progress.set(1, "done");
      const r = Shapes.jobResult(job);
      const asset = form.elements.asset.value.trim();
      if (asset && (r.applied || (r.effects_added || []).length)) {
        msg.append(GW.note("info", "The effects added are now the calibrated model of asset ",
          h("strong", {}, asset), "; its reference library is being rebuilt. ", undoButton(asset)));
      }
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
          h("td", { class: "num" }, GW.fmt(ef.error_reduction, 3)), h("td", {}, ef.evidence || ""))))))
        : GW.note("info", "No candidate effect earned its place: the model explains this recording as it is.")));
    const cands = r.candidates || [];
    out.append(h("section", { class: "card" }, h("h2", {}, "Every candidate, scored"), h("div", { class: "table-wrap" },
      h("table", { id: "candidates" }, h("thead", {}, h("tr", {}, ["candidate", "error after", "accepted"].map((c) => h("th", {}, c)))),
        h("tbody", {}, cands.map((c) => h("tr", {}, h("td", {}, c.name), h("td", { class: "num" }, GW.fmt(c.error_after, 3)),
          h("td", {}, c.accepted ? "yes" : "no"))))))));
  }
});
