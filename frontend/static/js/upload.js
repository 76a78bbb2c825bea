// Upload: drop a recording (and optionally its sidecar NAME.json / NAME.csv.json), pick the
// channel from the file's header with a preview of its first rows (read here, in the browser),
// fill the operating point, watch it upload and analyse, then read the diagnosis card and the
// spectrum with the mesh harmonics and sidebands the server located on the asset's gearbox.
"use strict";

document.addEventListener("DOMContentLoaded", () => {
  const { h } = GW;
  const main = GW.frame("Upload a recording", { role: "ingest" });
  const ACCEPT = ".csv,.gz,.wav,.npy,.json,.txt";
  const TIME_NAMES = ["time", "time_s", "t"];
  const PREVIEW_BYTES = 64 * 1024;
  const PREVIEW_ROWS = 5;
  let recordingFile = null;
  let assets = [];

  const fileInput = h("input", { type: "file", accept: ACCEPT, multiple: true, id: "file", class: "visually-hidden",
    "aria-label": "recording file" });
  const fileLabel = h("span", { class: "file" }, "Drop a CSV or WAV recording here, or click to choose");
  const sidecarLabel = h("div", { class: "muted small" },
    "A sidecar NAME.json (or NAME.csv.json) dropped with it fills the operating point.");
  const drop = h("div", { class: "drop", id: "drop", tabindex: "0", role: "button" }, fileLabel, sidecarLabel);
  const preview = h("div", { id: "preview" });

  const field = (name, label, attrs = {}) => h("label", {}, label, h("input", Object.assign({ name, id: `f-${name}` }, attrs)));
  const assetList = h("datalist", { id: "asset-list" });
  const channel = h("select", { name: "channel", id: "f-channel", disabled: true }, h("option", { value: "" }, "first column"));
  const NO_TACH = () => h("option", { value: "" }, "none (give the speed)");
  const tachChannel = h("select", { name: "tach_channel", id: "f-tach_channel", disabled: true }, NO_TACH());
  let gearboxTach = null;  // the asset's gearbox's tachometer, when it has one
  const form = h("form", { class: "fields", id: "fields" },
    field("asset", "asset (gearbox id)", { list: "asset-list", autocomplete: "off" }),
    h("label", {}, "channel", channel),
    h("label", {}, "units", h("select", { name: "units", id: "f-units" },
      h("option", { value: "m/s2" }, "m/s²"), h("option", { value: "g" }, "g"))),
    field("fs_hz", "sampling rate, Hz", { type: "number", step: "any", min: "0" }),
    field("rpm", "pinion speed, r/min", { type: "number", step: "any", min: "0" }),
    field("torque_nm", "torque, N m", { type: "number", step: "any", min: "0" }),
    h("label", {}, "tachometer column (speed from its pulses)", tachChannel),
    field("tach_ppr", "tachometer pulses per revolution", { type: "number", step: "1", min: "1" }),
    assetList);
  const gearboxLine = h("p", { class: "muted small", id: "gearbox-line" });
  const send = h("button", { class: "primary", type: "button", id: "send", disabled: true }, "Upload and diagnose");
  const progress = GW.progressBar();
  progress.hidden = true;
  const status = h("div", { id: "status", "aria-live": "polite" });
  const result = h("div", { id: "result" });
  main.append(h("section", { class: "card" }, drop, fileInput, preview, form, gearboxLine,
    h("div", { class: "actions" }, send), progress, status), result);

  /** The gearbox's tachometer column, when the file has it. */
  function pickTach() {
    const name = gearboxTach && gearboxTach.channel;
    if (name && [...tachChannel.options].some((o) => o.value === name)) tachChannel.value = name;
  }
  const setField = (name, v) => { if (v !== undefined && v !== null && v !== "") form.elements[name].value = String(v); };

  // The asset's gearbox (from the server) and its last recording's usual operating point.
  async function prefillFromAsset(id) {
    gearboxTach = null;
    GW.clear(gearboxLine);
    if (!assets.some((x) => x.id === id)) {
      if (id) gearboxLine.append(`A new asset ${id} gets the reference gearbox; `, h("a", { href: "/gearbox.html" }, "set its gearbox"), " first if it differs.");
      return;
    }
    try {
      const gb = await GW.api(`/assets/${encodeURIComponent(id)}/gearbox`);
      const v = gb.values || {};
      gearboxTach = gb.tachometer || null;
      gearboxLine.append(`Gearbox of ${id}: ${v["gear_pair.teeth_pinion"]}-tooth pinion, ${v["gear_pair.teeth_wheel"]}-tooth wheel`,
        gearboxTach ? `, tachometer on shaft ${gearboxTach.shaft} (${gearboxTach.pulses_per_rev} pulses per revolution). ` : ". ",
        h("a", { href: `/gearbox.html?asset=${encodeURIComponent(id)}` }, "Edit the gearbox"));
      if (gearboxTach) {
        if (!form.elements.tach_ppr.value) setField("tach_ppr", gearboxTach.pulses_per_rev);
        pickTach();
      }
    } catch (_) { /* gearbox line is a convenience */ }
    try {
      const last = ((await GW.api(`/recordings?asset=${encodeURIComponent(id)}&limit=1`)).items || [])[0];
      if (!last) return;
      for (const k of ["rpm", "torque_nm"]) if (!form.elements[k].value) setField(k, last[k]);
    } catch (err) { if (err.status !== 401) status.append(GW.note("warn", `The asset's history is unavailable: ${err.message}`)); }
  }
  form.elements.asset.addEventListener("change", () => prefillFromAsset(form.elements.asset.value.trim()));
  form.elements.fs_hz.addEventListener("input", () => form.elements.fs_hz.classList.remove("needed"));

  /** The first bytes of the file as text (gzip undone in the browser for .gz). */
  async function headText(file) {
    if (file.name.toLowerCase().endsWith(".gz")) {
      if (typeof DecompressionStream !== "function") return null;
      const reader = file.stream().pipeThrough(new DecompressionStream("gzip")).getReader();
      const chunks = []; let n = 0;
      while (n < PREVIEW_BYTES) {
        const { value, done } = await reader.read();
        if (done) break;
        chunks.push(value); n += value.length;
      }
      reader.cancel().catch(() => {});
      return new TextDecoder().decode(await new Blob(chunks).arrayBuffer());
    }
    return file.slice(0, PREVIEW_BYTES).text();
  }

  /** Header, columns and first rows of a delimited text recording; null when it is not one. */
  function parseHead(text) {
    const lines = text.split(/\r?\n/).filter((l) => l.trim() && !l.startsWith("#"));
    if (lines.length < 2) return null;
    const delim = [",", ";", "\t"].find((d) => lines[0].includes(d)) || /\s+/;
    const split = (l) => l.trim().split(delim).map((c) => c.trim());
    const first = split(lines[0]);
    const numeric = (c) => c !== "" && Number.isFinite(Number(c));
    const header = first.some((c) => !numeric(c)) ? first : null;
    const names = header || first.map((_, i) => `column ${i + 1}`);
    const rows = lines.slice(header ? 1 : 0, (header ? 1 : 0) + 200).map(split).filter((r) => r.length === names.length);
    const timeIdx = header ? names.findIndex((n) => TIME_NAMES.includes(n.toLowerCase())) : -1;
    let fs = null;
    if (timeIdx >= 0 && rows.length > 2) {
      const t = rows.map((r) => Number(r[timeIdx]));
      const dt = (t[t.length - 1] - t[0]) / (t.length - 1);
      if (dt > 0) fs = 1 / dt;
    }
    return { header, names, rows: rows.slice(0, PREVIEW_ROWS), timeIdx, fs };
  }

  async function showPreview(file) {
    GW.clear(preview); GW.clear(channel); GW.clear(tachChannel).append(NO_TACH());
    channel.append(h("option", { value: "" }, "first column"));
    channel.disabled = true; tachChannel.disabled = true;
    const lower = file.name.toLowerCase();
    if (!/\.(csv|txt)(\.gz)?$/.test(lower)) {
      preview.append(h("p", { class: "muted small" }, "WAV and .npy files are read by the service (first channel unless you name one)."));
      return;
    }
    let head;
    try { const text = await headText(file); head = text === null ? null : parseHead(text); } catch (_) { head = null; }
    if (!head) { preview.append(GW.note("warn", "The start of this file does not look like a CSV recording; the service will say what is wrong.")); return; }
    const chans = head.names.map((n, i) => [n, i]).filter(([, i]) => i !== head.timeIdx);
    GW.clear(channel);
    for (const [n] of chans) channel.append(h("option", { value: head.header ? n : "" }, n));
    channel.disabled = !head.header || chans.length < 2;
    for (const [n] of chans) tachChannel.append(h("option", { value: n }, n));
    tachChannel.disabled = !head.header || chans.length < 2;
    pickTach();
    if (head.fs) setField("fs_hz", Math.round(head.fs * 1000) / 1000);
    const cols = head.names;
    preview.append(
      h("p", { class: "muted small" }, head.header ? `${cols.length} columns` : "No header line: columns are numbered.",
        head.timeIdx >= 0 ? `; time column "${cols[head.timeIdx]}" gives ${GW.fmt(head.fs, 6)} Hz` : "; no time column: enter the sampling rate"),
      h("div", { class: "table-wrap" }, h("table", { id: "preview-table", class: "preview" },
        h("thead", {}, h("tr", {}, cols.map((c, i) => h("th", { class: i === head.timeIdx ? "time" : "" }, c)))),
        h("tbody", {}, head.rows.map((r) => h("tr", {}, r.map((c) => h("td", { class: "num" }, c))))))));
    if (head.timeIdx < 0 && !form.elements.fs_hz.value) form.elements.fs_hz.classList.add("needed");
  }

  async function takeFiles(files) {
    const list = Array.from(files);
    const sidecar = list.find((f) => f.name.toLowerCase().endsWith(".json"));
    const rec = list.find((f) => !f.name.toLowerCase().endsWith(".json"));
    if (rec) {
      recordingFile = rec;
      fileLabel.textContent = `${rec.name} (${(rec.size / 1024).toFixed(1)} kB)`;
      send.disabled = false;
      await showPreview(rec);
    }
    if (sidecar) {
      try {
        const meta = JSON.parse(await sidecar.text());
        for (const k of ["asset", "rpm", "torque_nm", "fs_hz", "units", "channel"]) setField(k, meta[k]);
        sidecarLabel.textContent = `operating point read from ${sidecar.name}`;
      } catch (err) {
        GW.clear(status).append(GW.note("warn", `${sidecar.name} is not valid JSON (${err.message}); fill the fields by hand.`));
      }
    }
    if (form.elements.asset.value) prefillFromAsset(form.elements.asset.value.trim());
  }

  drop.addEventListener("click", () => fileInput.click());
  drop.addEventListener("keydown", (e) => { if (e.key === "Enter" || e.key === " ") { e.preventDefault(); fileInput.click(); } });
  fileInput.addEventListener("change", () => takeFiles(fileInput.files));
  for (const ev of ["dragenter", "dragover"]) drop.addEventListener(ev, (e) => { e.preventDefault(); drop.classList.add("over"); });
  for (const ev of ["dragleave", "drop"]) drop.addEventListener(ev, (e) => { e.preventDefault(); drop.classList.remove("over"); });
  drop.addEventListener("drop", (e) => takeFiles(e.dataTransfer.files));

  send.addEventListener("click", async () => {
    if (!recordingFile) return;
    const tach = tachChannel.value;
    if (!form.elements.rpm.value.trim() && !tach) {
      GW.clear(status).append(GW.note("error", "Enter the pinion speed (r/min), or choose the tachometer column: the mesh frequency and the wear both need the speed."));
      form.elements.rpm.focus();
      return;
    }
    const ppr = form.elements.tach_ppr.value.trim();
    if (tach && !(Number.isInteger(Number(ppr)) && Number(ppr) >= 1) && !gearboxTach) {
      GW.clear(status).append(GW.note("error", "Enter the tachometer's pulses per revolution (a whole number, e.g. 1 or 60)."));
      form.elements.tach_ppr.focus();
      return;
    }
    const fd = new FormData();
    fd.append("file", recordingFile, recordingFile.name);
    for (const k of ["asset", "rpm", "torque_nm", "fs_hz", "units", "channel", ...(tach ? ["tach_channel", "tach_ppr"] : [])]) {
      const v = String(form.elements[k].value || "").trim();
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
    const normal = await Cards.normalRange(data.asset);
    result.append(
      h("h2", {}, "Diagnosis"), Cards.diagnosis(data.diagnosis || {}, warnings, normal),
      h("div", { class: "actions" },
        h("a", { href: `/recording.html?id=${encodeURIComponent(id)}`, id: "open-recording" }, "Open the recording"),
        h("a", { href: `/context.html?id=${encodeURIComponent(id)}` }, "Diagnosis in context"),
        h("a", { href: `/calibration.html?id=${encodeURIComponent(id)}` }, "Calibrate the model on it")));
    const plot = h("div", { class: "plot tall", id: "spectrum" });
    result.append(h("h2", {}, "Spectrum"), plot);
    try {
      const spec = Shapes.spectrum(await GW.api(`/recordings/${encodeURIComponent(id)}/spectrum`));
      const mesh = spec.meshHz || (data.diagnosis && data.diagnosis.mesh_hz);
      const hi = mesh ? Math.min(spec.freq[spec.freq.length - 1], 3.4 * mesh) : null;
      await Plots.spectrum(plot, spec, mesh, { xmax: hi, sidebands: ((data.diagnosis || {}).features || {}).sidebands || [],
        unit: spec.unit });
    } catch (err) {
      GW.showError(plot, err);
    }
  }

  GW.api("/assets").then((payload) => {
    assets = Shapes.assets(payload);
    for (const a of assets) assetList.append(h("option", { value: a.id }));
    const pre = GW.param("asset");
    if (pre) { setField("asset", pre); prefillFromAsset(pre); }
  }).catch((err) => { if (err.status !== 401) status.append(GW.note("warn", `The asset list is unavailable: ${err.message}`)); });
});
