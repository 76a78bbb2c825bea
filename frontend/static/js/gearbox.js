// Gearbox of an asset: its place (train, car), geometry (teeth, module, helix, ...), sensor
// direction, gear train (stages on named shafts, editable; shaft speeds from the server), bearings
// with their defect orders and tachometer,
// read from and saved to the service (checked there), with the history of its changes.
// Every diagnosis and spectrum of the asset then uses this gearbox: the mesh and sideband
// markers come from the server's answer, never from tooth counts assumed in the browser.
"use strict";

document.addEventListener("DOMContentLoaded", async () => {
  const { h } = GW;
  const main = GW.frame("Gearbox of an asset");
  const pick = h("select", { id: "gb-asset", name: "asset" });
  const newId = h("input", { id: "gb-new", name: "new", placeholder: "new asset id, e.g. T12-C3-GB1", autocomplete: "off",
    pattern: "[A-Za-z0-9][A-Za-z0-9_.:\\-]{0,99}" });
  const head = h("section", { class: "card" },
    h("div", { class: "fields" }, h("label", {}, "asset", pick), h("label", {}, "or register a new one", newId)),
    h("div", { class: "actions" }, h("button", { type: "button", id: "gb-create" }, "Register the new asset")));
  const msg = h("div", { id: "gb-msg", "aria-live": "polite" });
  const body = h("div", { id: "gb-body" });
  main.append(head, msg, body);

  const isAdmin = await GW.can("admin");
  let assets = [];
  try { assets = Shapes.assets(await GW.api("/assets")); } catch (err) { GW.showError(msg, err); return; }
  const fill = (selected) => {
    GW.clear(pick);
    if (!assets.length) pick.append(h("option", { value: "" }, "no assets yet"));
    for (const a of assets) pick.append(h("option", { value: a.id, selected: a.id === selected }, a.id));
  };
  fill(GW.param("asset"));

  head.querySelector("#gb-create").addEventListener("click", async () => {
    const id = newId.value.trim();
    GW.clear(msg);
    if (!id || !newId.checkValidity()) {
      msg.append(GW.note("error", "Give the new asset an id of letters, digits and . _ : - (up to 100, starting with a letter or digit)."));
      return;
    }
    try {
      await GW.api("/assets", { method: "POST", body: { asset: id } });
      assets = Shapes.assets(await GW.api("/assets"));
      fill(id); newId.value = "";
      await show(id);
    } catch (err) { GW.showError(msg, err); }
  });
  pick.addEventListener("change", () => show(pick.value));

  const n = (v) => (v === "" || v === null || v === undefined ? NaN : Number(v));
  const cell = (attrs) => h("td", {}, h("input", Object.assign({ disabled: !isAdmin }, attrs)));

  /** One editable bearing row; its defect orders are the server's (shown once saved). */
  function bearingRow(b, shafts) {
    const shaft = h("select", { name: "shaft", disabled: !isAdmin, "aria-label": "shaft" },
      shafts.map((s) => h("option", { value: s, selected: s === b.shaft }, s)));
    const o = b.orders || {};
    const tr = h("tr", { class: "bearing-row" },
      cell({ name: "name", value: b.name || "", maxlength: "60", "aria-label": "bearing name", size: "12" }),
      h("td", {}, shaft),
      cell({ name: "rolling_elements", type: "number", min: "3", max: "200", step: "1", value: b.rolling_elements ?? "", "aria-label": "rolling elements" }),
      cell({ name: "element_diameter_mm", type: "number", min: "0", step: "any", value: b.element_diameter_mm ?? "", "aria-label": "element diameter, mm" }),
      cell({ name: "pitch_diameter_mm", type: "number", min: "0", step: "any", value: b.pitch_diameter_mm ?? "", "aria-label": "pitch diameter, mm" }),
      cell({ name: "contact_angle_deg", type: "number", min: "0", max: "89", step: "any", value: b.contact_angle_deg ?? 0, "aria-label": "contact angle, deg" }),
      ["bpfo", "bpfi", "bsf", "ftf"].map((k) => h("td", { class: "num", "data-order": k }, o[k] === undefined ? "–" : GW.fmt(o[k], 4))),
      h("td", {}, isAdmin ? h("button", { type: "button", class: "link", onclick: () => tr.remove() }, "remove") : null));
    return tr;
  }

  /** One editable stage row; the first stage is the gear pair above (its teeth mirror the
   * pair's fields), its mesh order the server's (shown once saved). */
  function stageRow(st, first, onRemove) {
    const teeth = (name, value) => cell({ name, type: "number", min: "8", max: "400", step: "1", value: value ?? "",
      "aria-label": name.replace("_", " "), disabled: !isAdmin || first, title: first ? "the gear pair's (above)" : "" });
    const tr = h("tr", { class: "stage-row" },
      cell({ name: "name", value: st.name || "", maxlength: "60", size: "8", "aria-label": "stage name" }),
      cell({ name: "pinion_shaft", value: st.pinion_shaft || "", maxlength: "60", size: "8", "aria-label": "pinion shaft" }),
      teeth("teeth_pinion", st.teeth_pinion),
      cell({ name: "wheel_shaft", value: st.wheel_shaft || "", maxlength: "60", size: "8", "aria-label": "wheel shaft" }),
      teeth("teeth_wheel", st.teeth_wheel),
      h("td", { class: "num", "data-mesh-order": "" }, st.mesh_order === undefined ? "–" : `${GW.fmt(st.mesh_order, 4)} × input`),
      h("td", {}, isAdmin && !first ? h("button", { type: "button", class: "link", onclick: () => { tr.remove(); onRemove(); } }, "remove") : null));
    return tr;
  }

  /** The shafts the stage rows name, in order of first mention. */
  function shaftsOf(stageBody) {
    const out = [];
    for (const tr of stageBody.querySelectorAll("tr")) {
      for (const k of ["pinion_shaft", "wheel_shaft"]) {
        const v = tr.querySelector(`[name=${k}]`).value.trim();
        if (v && !out.includes(v)) out.push(v);
      }
    }
    return out;
  }

  /** Refill a shaft select with ``shafts``, keeping its choice (marked when the train lost it). */
  function refillShafts(select, shafts, extra) {
    const cur = select.value;
    GW.clear(select);
    if (extra) select.append(extra());
    for (const s of shafts) select.append(h("option", { value: s, selected: s === cur }, s));
    if (cur && !shafts.includes(cur)) select.append(h("option", { value: cur, selected: true }, `${cur} (not in the train)`));
  }

  /** The gear train the rows hold ({input_shaft, stages}), or a message naming what is wrong. */
  function readTrain(stageBody, inputSel, pairTeeth) {
    const stages = [];
    for (const [i, tr] of [...stageBody.querySelectorAll("tr")].entries()) {
      const v = (name) => tr.querySelector(`[name=${name}]`).value.trim();
      const st = { name: v("name") || `stage${i + 1}`, pinion_shaft: v("pinion_shaft"), wheel_shaft: v("wheel_shaft"),
        teeth_pinion: i === 0 ? pairTeeth[0] : n(v("teeth_pinion")), teeth_wheel: i === 0 ? pairTeeth[1] : n(v("teeth_wheel")) };
      if (!st.pinion_shaft || !st.wheel_shaft) return `Stage ${st.name}: name the shafts of both its gears.`;
      if (st.pinion_shaft === st.wheel_shaft) return `Stage ${st.name}: its two gears must sit on two different shafts.`;
      for (const k of ["teeth_pinion", "teeth_wheel"]) {
        if (!Number.isInteger(st[k]) || st[k] < 8 || st[k] > 400) return `Stage ${st.name}: the ${k === "teeth_pinion" ? "pinion" : "wheel"} teeth must be a whole number from 8 to 400.`;
      }
      stages.push(st);
    }
    const one = stages.length === 1 && stages[0].pinion_shaft === "pinion" && stages[0].wheel_shaft === "wheel";
    return one ? { stages: [] } : { input_shaft: inputSel.value || stages[0].pinion_shaft, stages };
  }

  /** The layout the form holds ({bearings, tachometer}), or a message naming what is missing. */
  function readLayout(bearingBody, tachForm) {
    const bearings = [];
    for (const [i, tr] of [...bearingBody.querySelectorAll("tr")].entries()) {
      const v = (name) => tr.querySelector(`[name=${name}]`).value;
      const b = { name: v("name").trim(), shaft: v("shaft"), rolling_elements: n(v("rolling_elements")),
        element_diameter_mm: n(v("element_diameter_mm")), pitch_diameter_mm: n(v("pitch_diameter_mm")),
        contact_angle_deg: n(v("contact_angle_deg") || 0) };
      if (!b.name) return `Give bearing ${i + 1} a name.`;
      if (!Number.isInteger(b.rolling_elements) || b.rolling_elements < 3) return `Bearing ${b.name}: the number of rolling elements must be a whole number of at least 3.`;
      if (!(b.element_diameter_mm > 0) || !(b.pitch_diameter_mm > b.element_diameter_mm)) return `Bearing ${b.name}: the pitch diameter must be larger than the rolling-element diameter (both in mm).`;
      if (!(b.contact_angle_deg >= 0 && b.contact_angle_deg < 90)) return `Bearing ${b.name}: the contact angle must be between 0 and 90 degrees.`;
      bearings.push(b);
    }
    const shaft = tachForm.elements.shaft.value;
    let tachometer = null;
    if (shaft) {
      const ppr = n(tachForm.elements.pulses_per_rev.value);
      if (!Number.isInteger(ppr) || ppr < 1) return "Give the tachometer's pulses per revolution (a whole number of at least 1), or choose “no tachometer”.";
      tachometer = { shaft, pulses_per_rev: ppr, channel: tachForm.elements.channel.value.trim() || null };
    }
    return { bearings, tachometer };
  }

  async function show(id, savedNote) {
    GW.clear(body);
    delete body.dataset.asset;
    if (!id) { body.append(GW.note("info", "Register an asset to set its gearbox.")); return; }
    history.replaceState(null, "", `/gearbox.html?asset=${encodeURIComponent(id)}`);
    let gb, asset;
    try {
      [gb, asset] = await Promise.all([GW.api(`/assets/${encodeURIComponent(id)}/gearbox`), GW.api(`/assets/${encodeURIComponent(id)}`)]);
    } catch (err) { GW.showError(body, err); return; }
    const place = h("form", { class: "fields", id: "place-form" },
      h("label", {}, "train (optional)", h("input", { name: "train", value: Shapes.place(asset.train) || "", maxlength: "100", disabled: !isAdmin })),
      h("label", {}, "car (optional)", h("input", { name: "car", value: Shapes.place(asset.car) || "", maxlength: "100", disabled: !isAdmin })));
    const fieldInput = (f) => h("label", {}, `${f.label}${f.unit ? `, ${f.unit}` : ""}`,
      h("input", { type: "number", name: f.key, id: `gb-${f.key.replace(/\W/g, "-")}`, value: String(gb.values[f.key]),
        min: String(f.min), max: String(f.max), step: f.integer ? "1" : "any", required: true, disabled: !isAdmin,
        "data-label": f.label, "data-integer": f.integer ? "1" : "" }));
    const pairFields = gb.fields.filter((f) => f.key.startsWith("gear_pair."));
    const sensorFields = gb.fields.filter((f) => !f.key.startsWith("gear_pair."));
    const form = h("form", { id: "gearbox-form", novalidate: true },
      h("div", { class: "fields" }, pairFields.map(fieldInput)),
      h("h3", {}, "Sensor"),
      h("p", { class: "muted small", id: "gb-sensor" }, `Where it sits: ${gb.sensor.location}. `,
        "The direction is measured in the transverse plane from the line of action of the first stage."),
      h("div", { class: "fields" }, sensorFields.map(fieldInput)));
    const shafts = Object.keys(gb.shaft_ratios);
    const stageBody = h("tbody", {}, gb.stages.map((st, i) => stageRow(st, i === 0, () => onTrain())));
    const stages = h("div", { class: "table-wrap" }, h("table", { id: "gb-stages" },
      h("thead", {}, h("tr", {}, ["stage", "pinion shaft", "pinion teeth", "wheel shaft", "wheel teeth", "mesh order", ""].map((c) => h("th", {}, c)))),
      stageBody));
    const inputSel = h("select", { id: "gb-input-shaft", name: "input_shaft", disabled: !isAdmin },
      shafts.map((s) => h("option", { value: s, selected: s === gb.input_shaft }, s)));
    const addStage = isAdmin ? h("button", { type: "button", id: "gb-add-stage",
      onclick: () => {
        const rows = stageBody.querySelectorAll("tr");
        const last = rows[rows.length - 1];
        const from = last ? last.querySelector("[name=wheel_shaft]").value.trim() : "";
        stageBody.append(stageRow({ name: `stage${rows.length + 1}`, pinion_shaft: from, wheel_shaft: `shaft${rows.length + 2}` }, false, () => onTrain()));
        onTrain();
      } }, "Add a stage") : null;
    const ratios = h("div", {}, h("div", { class: "fields" }, h("label", {}, "input shaft (its speed is the declared one)", inputSel)),
      h("p", { class: "muted small", id: "gb-ratios" }, "Shaft speeds per input revolution, as saved: ",
        shafts.map((s) => `${s} ${GW.fmt(gb.shaft_ratios[s], 4)}`).join(", "), "."));
    const bearingBody = h("tbody", {}, gb.bearings.map((b) => bearingRow(b, shafts)));
    const bearings = h("div", { class: "table-wrap" }, h("table", { id: "gb-bearings" },
      h("thead", {}, h("tr", {}, ["name", "shaft", "rolling elements", "element Ø, mm", "pitch Ø, mm", "contact angle, deg",
        "BPFO", "BPFI", "BSF", "FTF", ""].map((c) => h("th", {}, c)))), bearingBody));
    const noBearings = h("p", { class: "muted", id: "gb-no-bearings", hidden: gb.bearings.length > 0 }, "No bearings given.");
    bearings.hidden = !gb.bearings.length;  // an empty table is only a header: shown with its first row
    const addBearing = isAdmin ? h("button", { type: "button", id: "gb-add-bearing",
      onclick: () => {
        bearingBody.append(bearingRow({ shaft: currentShafts[0], contact_angle_deg: 0 }, currentShafts));
        bearings.hidden = false; noBearings.hidden = true;
      } }, "Add a bearing") : null;
    const t = gb.tachometer || {};
    const tachForm = h("form", { class: "fields", id: "tach-form", novalidate: true },
      h("label", {}, "shaft", h("select", { name: "shaft", id: "gb-tach-shaft", disabled: !isAdmin },
        h("option", { value: "", selected: !gb.tachometer }, "no tachometer"),
        shafts.map((s) => h("option", { value: s, selected: s === t.shaft }, s)))),
      h("label", {}, "pulses per revolution", h("input", { name: "pulses_per_rev", id: "gb-tach-ppr", type: "number", min: "1", max: "10000", step: "1",
        value: t.pulses_per_rev ?? "", disabled: !isAdmin })),
      h("label", {}, "pulse column in the files (optional)", h("input", { name: "channel", id: "gb-tach-channel", maxlength: "100",
        value: t.channel || "", placeholder: "e.g. tach_V", disabled: !isAdmin })));
    const pairTeeth = () => ["gear_pair.teeth_pinion", "gear_pair.teeth_wheel"].map((k) => n(form.elements[k].value));
    const mirror = () => {
      const first = stageBody.querySelector("tr");
      if (!first) return;
      const [zp, zw] = pairTeeth();
      first.querySelector("[name=teeth_pinion]").value = Number.isFinite(zp) ? String(zp) : "";
      first.querySelector("[name=teeth_wheel]").value = Number.isFinite(zw) ? String(zw) : "";
    };
    function onTrain() {
      const now = shaftsOf(stageBody);
      if (!now.includes(inputSel.value)) inputSel.value = "";  // the input follows a renamed shaft
      refillShafts(inputSel, now);
      for (const sel of bearingBody.querySelectorAll("select[name=shaft]")) refillShafts(sel, now);
      refillShafts(tachForm.elements.shaft, now, () => h("option", { value: "" }, "no tachometer"));
      currentShafts = now;
    }
    let currentShafts = shafts;
    form.addEventListener("input", mirror);
    stageBody.addEventListener("input", onTrain);
    const by = h("input", { name: "by", id: "gb-by", placeholder: "your name (for the history)", maxlength: "60", disabled: !isAdmin });
    const save = h("button", { type: "button", class: "primary", id: "gb-save", disabled: !isAdmin }, "Save the gearbox");
    const saved = h("div", { "aria-live": "polite", id: "gb-saved" });
    body.append(h("section", { class: "card" },
      h("h2", {}, "Place in the fleet"), place,
      h("h2", {}, "Gear pair"),
      h("p", { class: "muted small" }, "Values not set here are those of the reference gearbox (the seed paper's 36/90 helical pair). ",
        "The mesh frequency of a recording is its pinion speed times the pinion's teeth."),
      form,
      h("h2", {}, "Gear train"),
      h("p", { class: "muted small" }, "Stages in power-flow order, each a gear pair on two named shafts. The first stage is the gear pair above ",
        "(its teeth are set there); later stages take its module, helix, pressure angle and face width."),
      stages, addStage, ratios,
      h("h2", {}, "Bearings"),
      h("p", { class: "muted small" }, "Defect orders per revolution of the bearing's shaft (outer race fixed), computed by the service when the gearbox is saved: ",
        "BPFO and BPFI the outer- and inner-race ball-pass orders, BSF the rolling-element spin, FTF the cage."),
      bearings, noBearings, addBearing,
      h("h2", {}, "Tachometer"),
      h("p", { class: "muted small" }, "With a tachometer, an upload can take the speed from its pulse column (the upload form's tachometer fields)."),
      tachForm,
      h("div", { class: "actions" }, h("label", {}, "changed by", by), save), saved,
      isAdmin ? null : GW.note("info", "Changing the gearbox needs a key with role admin; ",
        h("a", { href: `/signin.html?role=admin&next=${encodeURIComponent(location.pathname + location.search)}` }, "sign in with one"), ".")));
    if (savedNote) saved.append(savedNote);
    body.append(await twinCard(id));
    body.append(historyCard(gb.history));
    body.dataset.asset = id;  // the form shown is this asset's

    save.addEventListener("click", async () => {
      GW.clear(saved);
      const geometry = {};
      for (const input of form.querySelectorAll("input")) {
        const v = Number(input.value);
        const label = input.dataset.label;
        if (input.value.trim() === "" || !Number.isFinite(v)) { saved.append(GW.note("error", `Enter the ${label}.`)); input.focus(); return; }
        if (input.dataset.integer && !Number.isInteger(v)) { saved.append(GW.note("error", `The ${label} must be a whole number.`)); input.focus(); return; }
        if (v < Number(input.min) || v > Number(input.max)) {
          saved.append(GW.note("error", `The ${label} must be between ${input.min} and ${input.max}.`)); input.focus(); return;
        }
        geometry[input.name] = v;
      }
      const gearTrain = readTrain(stageBody, inputSel, pairTeeth());
      if (typeof gearTrain === "string") { saved.append(GW.note("error", gearTrain)); return; }
      const parts = readLayout(bearingBody, tachForm);
      if (typeof parts === "string") { saved.append(GW.note("error", parts)); return; }
      const layout = Object.assign({}, gearTrain, parts);
      save.disabled = true;
      try {
        const train = place.elements.train.value.trim(); const car = place.elements.car.value.trim();
        if (train !== (Shapes.place(asset.train) || "") || car !== (Shapes.place(asset.car) || "")) {
          if (!train && car) { saved.append(GW.note("error", "A car belongs to a train: give the train too.")); return; }
          if (train) await GW.api("/assets", { method: "POST", body: { asset: id, train, car: car || undefined } });
        }
        await GW.api(`/assets/${encodeURIComponent(id)}/gearbox`, { method: "PUT", body: { geometry, layout, by: by.value.trim() || undefined } });
        await show(id, GW.note("info", "Saved. Recordings uploaded from now on are diagnosed with this gearbox."));
      } catch (err) { GW.showError(saved, err); } finally { save.disabled = false; }
    });
  }

  /** The asset's twin: its versions (error of the gearbox file and of the twin on the healthy
   * recording), and a form that makes the next one from a healthy recording of the asset, asking
   * first (the twin becomes the model of its later diagnoses; its calibrated effects go). */
  async function twinCard(id) {
    const enc = encodeURIComponent(id);
    const card = h("section", { class: "card", id: "gb-twin" }, h("h2", {}, "Twin"),
      h("p", { class: "muted small" }, "A twin is this gearbox's model fitted to one of its own healthy recordings ",
        "(damping, transmission-error amplitude, stiffness scale, sensor gain and transfer path, noise floor). ",
        "Once made, the asset's diagnoses and calibrations use it; while it exists the gear pair, train and bearings ",
        "above are those it was fitted from, and a change above is used by the next twin."));
    let twins = [], recs = [];
    try {
      [twins, recs] = await Promise.all([GW.api(`/assets/${enc}/twins`), GW.api(`/recordings?asset=${enc}&limit=200`)]);
      twins = twins.items || []; recs = (recs.items || []).map(Shapes.recording);
    } catch (err) { card.append(GW.note("error", GW.words(err.message || String(err)))); return card; }
    const db = (v) => (v === null || v === undefined ? "–" : `${GW.fmt(v, 3)} dB`);
    card.append(twins.length
      ? h("div", { class: "table-wrap" }, h("table", { id: "gb-twins" },
        h("thead", {}, h("tr", {}, ["version", "healthy recording", "error of the gearbox file", "error of the twin", "made", ""].map((c) => h("th", {}, c)))),
        h("tbody", {}, twins.map((t) => h("tr", { "data-version": String(t.version) },
          h("td", { class: "num" }, String(t.version)),
          h("td", {}, h("a", { href: `/recording.html?id=${t.recording_id}` }, `#${t.recording_id}`)),
          h("td", { class: "num" }, db(t.error_before)), h("td", { class: "num" }, db(t.error_after)),
          h("td", {}, GW.fmtDate(t.created_at)), h("td", {}, t.current ? h("strong", {}, "in use") : ""))))))
      : h("p", { class: "muted", id: "gb-no-twin" }, "No twin yet: diagnoses use the gearbox above as drawn."));
    if (!(await GW.can("ingest"))) {
      card.append(GW.note("info", "Making a twin needs a key with role ingest; ",
        h("a", { href: `/signin.html?role=ingest&next=${encodeURIComponent(location.pathname + location.search)}` }, "sign in with one"), "."));
      return card;
    }
    if (!recs.length) { card.append(h("p", { class: "muted" }, "Upload a healthy recording of this asset to make its twin from it.")); return card; }
    const recSel = h("select", { id: "gb-twin-recording", name: "recording" },
      recs.map((r) => h("option", { value: String(r.id) }, `#${r.id} ${r.filename} (${GW.fmtDate(r.created)})`)));
    const torque = h("input", { id: "gb-twin-torque", name: "torque_nm", type: "number", min: "0", step: "any", placeholder: "fitted when empty" });
    const make = h("button", { type: "button", class: "primary", id: "gb-twin-make" }, "Make the twin from this recording");
    const ask = h("div", { id: "gb-twin-confirm" });
    const progress = GW.progressBar(); progress.hidden = true;
    const out = h("div", { id: "gb-twin-msg", "aria-live": "polite" });
    card.append(h("div", { class: "fields" }, h("label", {}, "healthy recording", recSel), h("label", {}, "torque, N m (optional)", torque)),
      h("div", { class: "actions" }, make), ask, progress, out);
    const run = async () => {
      GW.clear(ask); GW.clear(out);
      const t = torque.value.trim();
      if (t && !(Number(t) > 0)) { out.append(GW.note("error", "The torque must be a positive number of N m, or left empty to fit it.")); return; }
      make.disabled = true; progress.hidden = false; progress.set(0, "queued");
      try {
        const job = await GW.api(`/assets/${enc}/baseline`, { method: "POST",
          body: Object.assign({ recording_id: Number(recSel.value) }, t ? { torque_nm: Number(t) } : {}) });
        const done = await GW.pollJob(job.id, (p, j) => progress.set(p, `${j.status === "queued" ? "queued" : "fitting"} ${Math.round(p * 100)} %`), 1000);
        progress.set(1, "done");
        const r = done.result || {};
        await show(id, GW.note("info", `Twin made: the error on the healthy recording went from ${db(r.error_before)} to ${db(r.error_after)}. `,
          "Diagnoses from now on use it."));
      } catch (err) { progress.hidden = true; GW.showError(out, err); } finally { make.disabled = false; }
    };
    make.addEventListener("click", () => {
      GW.clear(ask).append(GW.note("warn", `The twin becomes the model of asset ${id}: its later diagnoses and calibrations use it, `,
        "its calibrated effects are dropped, and its reference library is rebuilt. Diagnoses made before keep their model. Fitting takes up to a minute. ",
        h("button", { type: "button", class: "primary", id: "gb-twin-go", onclick: run }, "Make the twin"), " ",
        h("button", { type: "button", id: "gb-twin-cancel", onclick: () => GW.clear(ask) }, "Cancel")));
    });
    return card;
  }

  function historyCard(items) {
    const rows = (items || []).map((it) => {
      const before = (it.detail || {}).before || {}; const after = (it.detail || {}).after || {};
      const same = (a, b) => JSON.stringify(a) === JSON.stringify(b);
      const keys = [...new Set([...Object.keys(before), ...Object.keys(after)])].filter((k) => !same(before[k], after[k]));
      return h("tr", {}, h("td", {}, GW.fmtDate(it.at)), h("td", {}, it.actor),
        h("td", {}, keys.length ? keys.map((k) => (k === "layout" ? "gear train, bearings or tachometer changed"
          : `${k.replace(/^(gear_pair|measurement)\./, "")}: ${before[k] ?? "reference"} → ${after[k] ?? "reference"}`)).join("; ") : "no change"));
    });
    return h("section", { class: "card", id: "gb-history" }, h("h2", {}, "History"),
      rows.length ? h("div", { class: "table-wrap" }, h("table", { id: "gb-history-table" },
        h("thead", {}, h("tr", {}, ["when", "who", "what changed"].map((c) => h("th", {}, c)))), h("tbody", {}, rows)))
        : h("p", { class: "muted" }, "No changes yet: the asset uses the reference gearbox."));
  }

  await show(pick.value);
});
