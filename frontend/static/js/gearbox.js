// Gearbox of an asset: its place (train, car) and geometry (teeth, module, helix, ...), read from
// and saved to the service (checked there), with the history of its changes (who, when, what).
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

  async function show(id) {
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
    const form = h("form", { class: "fields", id: "gearbox-form", novalidate: true },
      gb.fields.map((f) => h("label", {}, `${f.label}${f.unit ? `, ${f.unit}` : ""}`,
        h("input", { type: "number", name: f.key, id: `gb-${f.key.replace(/\W/g, "-")}`, value: String(gb.values[f.key]),
          min: String(f.min), max: String(f.max), step: f.integer ? "1" : "any", required: true, disabled: !isAdmin,
          "data-label": f.label, "data-integer": f.integer ? "1" : "" }))));
    const by = h("input", { name: "by", id: "gb-by", placeholder: "your name (for the history)", maxlength: "60", disabled: !isAdmin });
    const save = h("button", { type: "button", class: "primary", id: "gb-save", disabled: !isAdmin }, "Save the gearbox");
    const saved = h("div", { "aria-live": "polite", id: "gb-saved" });
    body.append(h("section", { class: "card" },
      h("h2", {}, "Place in the fleet"), place,
      h("h2", {}, "Gear pair"),
      h("p", { class: "muted small" }, "Values not set here are those of the reference gearbox (the seed paper's 36/90 helical pair). ",
        "The mesh frequency of a recording is its pinion speed times the pinion's teeth."),
      form, h("div", { class: "actions" }, h("label", {}, "changed by", by), save), saved,
      isAdmin ? null : GW.note("info", "Changing the gearbox needs a key with role admin; ",
        h("a", { href: `/signin.html?role=admin&next=${encodeURIComponent(location.pathname + location.search)}` }, "sign in with one"), ".")));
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
      save.disabled = true;
      try {
        const train = place.elements.train.value.trim(); const car = place.elements.car.value.trim();
        if (train !== (Shapes.place(asset.train) || "") || car !== (Shapes.place(asset.car) || "")) {
          if (!train && car) { saved.append(GW.note("error", "A car belongs to a train: give the train too.")); return; }
          if (train) await GW.api("/assets", { method: "POST", body: { asset: id, train, car: car || undefined } });
        }
        const out = await GW.api(`/assets/${encodeURIComponent(id)}/gearbox`, { method: "PUT", body: { geometry, by: by.value.trim() || undefined } });
        saved.append(GW.note("info", "Saved. Recordings uploaded from now on are diagnosed with this gearbox."));
        body.querySelector("#gb-history").replaceWith(historyCard(out.history));
      } catch (err) { GW.showError(saved, err); } finally { save.disabled = false; }
    });
  }

  function historyCard(items) {
    const rows = (items || []).map((it) => {
      const before = (it.detail || {}).before || {}; const after = (it.detail || {}).after || {};
      const keys = [...new Set([...Object.keys(before), ...Object.keys(after)])].filter((k) => before[k] !== after[k]);
      return h("tr", {}, h("td", {}, GW.fmtDate(it.at)), h("td", {}, it.actor),
        h("td", {}, keys.length ? keys.map((k) => `${k.replace("gear_pair.", "")}: ${before[k] ?? "reference"} → ${after[k] ?? "reference"}`).join("; ") : "no change"));
    });
    return h("section", { class: "card", id: "gb-history" }, h("h2", {}, "History"),
      rows.length ? h("div", { class: "table-wrap" }, h("table", { id: "gb-history-table" },
        h("thead", {}, h("tr", {}, ["when", "who", "what changed"].map((c) => h("th", {}, c)))), h("tbody", {}, rows)))
        : h("p", { class: "muted" }, "No changes yet: the asset uses the reference gearbox."));
  }

  await show(pick.value);
});
