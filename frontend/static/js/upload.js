// Upload: drop a CSV/WAV (and optionally its FILE.json sidecar), fill the operating point,
// watch it upload and analyse, then read the diagnosis card and the spectrum with the mesh marked.
"use strict";

document.addEventListener("DOMContentLoaded", () => {
  const { h } = GW;
  const main = GW.frame("Upload a recording");
  const ACCEPT = ".csv,.gz,.wav,.npy,.json";
  let recordingFile = null;
  let assets = [];

  const fileInput = h("input", { type: "file", accept: ACCEPT, multiple: true, id: "file", class: "visually-hidden",
    "aria-label": "recording file" });
  const fileLabel = h("span", { class: "file" }, "Drop a CSV or WAV recording here, or click to choose");
  const sidecarLabel = h("div", { class: "muted small" }, "A FILE.json sidecar dropped with it fills the operating point.");
  const drop = h("div", { class: "drop", id: "drop", tabindex: "0", role: "button" }, fileLabel, sidecarLabel);

  const field = (name, label, attrs = {}) => h("label", {}, label, h("input", Object.assign({ name, id: `f-${name}` }, attrs)));
  const assetList = h("datalist", { id: "asset-list" });
  const form = h("form", { class: "fields", id: "fields" },
    field("asset", "asset (train/car/gearbox)", { list: "asset-list", autocomplete: "off" }),
    field("rpm", "pinion speed, r/min", { type: "number", step: "any", min: "0" }),
    field("torque_nm", "torque, N m", { type: "number", step: "any", min: "0" }),
    field("fs_hz", "sampling rate, Hz (if no time column)", { type: "number", step: "any", min: "0" }),
    h("label", {}, "units", h("select", { name: "units", id: "f-units" },
      h("option", { value: "m/s2" }, "m/s²"), h("option", { value: "g" }, "g"))),
    assetList);
  const send = h("button", { class: "primary", type: "button", id: "send", disabled: true }, "Upload and diagnose");
  const progress = GW.progressBar();
  progress.hidden = true;
  const status = h("div", { id: "status", "aria-live": "polite" });
  const result = h("div", { id: "result" });
  main.append(h("section", { class: "card" }, drop, fileInput, form, h("div", { class: "actions" }, send), progress, status), result);

  const setField = (name, v) => { if (v !== undefined && v !== null && v !== "") form.elements[name].value = String(v); };

  // The asset's last recording gives its usual operating point.
  async function prefillFromAsset(id) {
    if (!assets.some((x) => x.id === id)) return;
    try {
      const last = ((await GW.api(`/recordings?asset=${encodeURIComponent(id)}&limit=1`)).items || [])[0];
      if (!last) return;
      for (const k of ["rpm", "torque_nm"]) if (!form.elements[k].value) setField(k, last[k]);
      if (!form.elements.units.value && last.units) setField("units", last.units);
    } catch (err) { if (err.status !== 401) status.append(GW.note("warn", `asset history unavailable: ${err.message}`)); }
  }
  form.elements.asset.addEventListener("change", () => prefillFromAsset(form.elements.asset.value));

  async function takeFiles(files) {
    const list = Array.from(files);
    const sidecar = list.find((f) => f.name.toLowerCase().endsWith(".json"));
    const rec = list.find((f) => !f.name.toLowerCase().endsWith(".json"));
    if (rec) {
      recordingFile = rec;
      fileLabel.textContent = `${rec.name} (${(rec.size / 1024).toFixed(1)} kB)`;
      send.disabled = false;
    }
    if (sidecar) {
      try {
        const meta = JSON.parse(await sidecar.text());
        for (const k of ["asset", "rpm", "torque_nm", "fs_hz", "units"]) setField(k, meta[k]);
        sidecarLabel.textContent = `operating point read from ${sidecar.name}`;
      } catch (err) {
        GW.clear(status).append(GW.note("warn", `${sidecar.name} is not valid JSON: ${err.message}`));
      }
    }
    if (form.elements.asset.value) prefillFromAsset(form.elements.asset.value);
  }

  drop.addEventListener("click", () => fileInput.click());
  drop.addEventListener("keydown", (e) => { if (e.key === "Enter" || e.key === " ") { e.preventDefault(); fileInput.click(); } });
  fileInput.addEventListener("change", () => takeFiles(fileInput.files));
  for (const ev of ["dragenter", "dragover"]) drop.addEventListener(ev, (e) => { e.preventDefault(); drop.classList.add("over"); });
  for (const ev of ["dragleave", "drop"]) drop.addEventListener(ev, (e) => { e.preventDefault(); drop.classList.remove("over"); });
  drop.addEventListener("drop", (e) => takeFiles(e.dataTransfer.files));

  send.addEventListener("click", async () => {
    if (!recordingFile) return;
    const fd = new FormData();
    fd.append("file", recordingFile, recordingFile.name);
    for (const k of ["asset", "rpm", "torque_nm", "fs_hz", "units"]) {
      const v = form.elements[k].value.trim();
      if (v) fd.append(k, v);
    }
    send.disabled = true; progress.hidden = false; GW.clear(status); GW.clear(result);
    progress.set(0, "uploading 0 %");
    try {
      const { status: code, data } = await GW.upload("/recordings", fd, (phase, frac) => {
        if (phase === "upload") progress.set(frac, `uploading ${Math.round(frac * 100)} %`);
        else progress.set(null, "analysing…");
      });
      progress.set(1, "done");
      if (code === 200) status.append(GW.note("info", "This file was already stored for this asset; showing its diagnosis."));
      await showResult(data);
    } catch (err) {
      progress.hidden = true;
      GW.showError(status, err);
    } finally {
      send.disabled = false;
    }
  });

  async function showResult(data) {
    const id = data.id;
    const { warnings } = Shapes.recording(data);
    const asset = assets.find((a) => a.id === data.asset);
    result.append(
      h("h2", {}, "Diagnosis"), Cards.diagnosis(data.diagnosis || {}, warnings),
      h("div", { class: "actions" },
        h("a", { href: `/recording.html?id=${encodeURIComponent(id)}`, id: "open-recording" }, "Open the recording"),
        h("a", { href: `/context.html?id=${encodeURIComponent(id)}` }, "Diagnosis in context"),
        h("a", { href: `/calibration.html?id=${encodeURIComponent(id)}` }, "Calibrate the model on it")));
    const plot = h("div", { class: "plot tall", id: "spectrum" });
    result.append(h("h2", {}, "Spectrum"), plot);
    try {
      const spec = Shapes.spectrum(await GW.api(`/recordings/${encodeURIComponent(id)}/spectrum`));
      const mesh = (data.diagnosis && data.diagnosis.mesh_hz) || spec.meshHz;
      const hi = mesh ? Math.min(spec.freq[spec.freq.length - 1], 3.4 * mesh) : null;
      await Plots.spectrum(plot, spec, mesh, { xmax: hi, sidebands: ((data.diagnosis || {}).features || {}).sidebands || [],
        unit: spec.unit, teeth: asset ? asset.teeth : GW.TEETH });
    } catch (err) {
      GW.showError(plot, err);
    }
  }

  GW.api("/assets").then((payload) => {
    assets = Shapes.assets(payload);
    for (const a of assets) assetList.append(h("option", { value: a.id }));
    const pre = GW.param("asset");
    if (pre) { setField("asset", pre); prefillFromAsset(pre); }
  }).catch((err) => { if (err.status !== 401) status.append(GW.note("warn", `asset list unavailable: ${err.message}`)); });
});
