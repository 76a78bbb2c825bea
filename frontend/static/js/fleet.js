// Fleet: every asset in one table, most severe first (alarm, warning, ok, unknown), colour-coded,
// with its last recording's age, wear and interval, a wear sparkline and the km left to the wear
// limit (from the prognosis, when the service has one); grouped by train and car where given.
// Choosing an asset shows its wear trend with the alarm thresholds, the acknowledgement of its
// alarm, its own thresholds (admin) and its audit trail. The trends are inline SVG (static/js/svgplot.js):
// this page loads no plotting library.
"use strict";

document.addEventListener("DOMContentLoaded", async () => {
  const { h } = GW;
  const main = GW.frame("Fleet");
  const SEVERITY_WORDS = { alarm: "alarm", warning: "warning", ok: "ok", unknown: "unknown" };
  const box = h("section", { class: "card", id: "fleet-box" });
  const detail = h("section", { id: "detail" });
  main.append(box, detail);

  let fleet, assets;
  try {
    [fleet, assets] = await Promise.all([GW.api("/fleet"), GW.api("/assets").then(Shapes.assets)]);
  } catch (err) { GW.showError(box, err); return; }
  const items = fleet.items || [];
  if (!items.length) {
    box.append(GW.note("info", "No assets yet: ", h("a", { href: "/gearbox.html" }, "register one"), " or ",
      h("a", { href: "/" }, "upload a recording"), " with an asset id."));
    return;
  }
  const km = new Map(assets.map((a) => [a.id, a.kmToLimit]));
  const canAck = await GW.can("ingest");
  const isAdmin = await GW.can("admin");
  const placed = items.some((it) => Shapes.place(it.train));
  const groupBox = h("input", { type: "checkbox", id: "group", disabled: !placed });
  const legend = h("div", { class: "legend small" }, ["alarm", "warning", "ok", "unknown"].map((s) =>
    h("span", {}, h("span", { class: `dot sev-${s}` }), ` ${SEVERITY_WORDS[s]}`)));
  box.append(h("div", { class: "toolbar" }, h("h2", {}, `${items.length} ${items.length === 1 ? "asset" : "assets"}`), legend,
    placed ? h("label", { class: "inline" }, groupBox, " group by train and car") : null));
  const wrap = h("div", { class: "table-wrap" });
  box.append(wrap);

  /** Inline SVG sparkline of wear (mm) on 0..max(0.4, data), with the warning threshold dotted. */
  function sparkline(values, th) {
    const NS = "http://www.w3.org/2000/svg";
    const W = 110, H = 28;
    const svg = document.createElementNS(NS, "svg");
    svg.setAttribute("viewBox", `0 0 ${W} ${H}`); svg.setAttribute("width", String(W)); svg.setAttribute("height", String(H));
    svg.setAttribute("class", "spark"); svg.setAttribute("role", "img");
    const v = values.map((x) => (x === null || x === undefined ? null : Number(x)));
    const top = Math.max(0.4, ...v.filter((x) => x !== null));
    const y = (x) => (H - 2 - (x / top) * (H - 4)).toFixed(1);
    const warn = document.createElementNS(NS, "line");
    for (const [k, val] of [["x1", 0], ["x2", W], ["y1", y(th.warning_rise_mm)], ["y2", y(th.warning_rise_mm)]]) warn.setAttribute(k, String(val));
    warn.setAttribute("class", "spark-th");
    svg.append(warn);
    const pts = v.map((x, i) => (x === null ? null : `${(v.length === 1 ? W / 2 : (i / (v.length - 1)) * (W - 4) + 2).toFixed(1)},${y(x)}`)).filter(Boolean);
    if (pts.length > 1) {
      const pl = document.createElementNS(NS, "polyline");
      pl.setAttribute("points", pts.join(" ")); pl.setAttribute("class", "spark-line");
      svg.append(pl);
    }
    if (pts.length) {
      const [cx, cy] = pts[pts.length - 1].split(",");
      const c = document.createElementNS(NS, "circle");
      c.setAttribute("cx", cx); c.setAttribute("cy", cy); c.setAttribute("r", "2.2"); c.setAttribute("class", "spark-dot");
      svg.append(c);
    }
    const title = document.createElementNS(NS, "title");
    title.textContent = pts.length ? `last ${pts.length} wear estimates` : "no wear estimate yet";
    svg.append(title);
    return svg;
  }

  const rows = new Map();
  function row(it) {
    const iv = it.wear_interval_mm || [];
    const k = km.get(it.asset);
    const place = [Shapes.place(it.train) ? `train ${it.train}` : null, Shapes.place(it.car) ? `car ${it.car}` : null].filter(Boolean).join(" · ");
    const ack = it.acknowledged;
    const tr = h("tr", { class: `sev-row sev-row-${it.severity}`, "data-asset": it.asset, "data-severity": it.severity, tabindex: "0" },
      h("td", {}, h("span", { class: `sev sev-${it.severity}` }, SEVERITY_WORDS[it.severity])),
      h("td", {}, h("a", { href: `/fleet.html?asset=${encodeURIComponent(it.asset)}`, class: "asset-name" }, it.asset),
        place ? h("div", { class: "muted small" }, place) : null),
      h("td", { "data-label": "last recording", title: it.last_recorded_at ? GW.fmtDate(it.last_recorded_at) : "" },
        it.last_recorded_at ? GW.age(it.last_recorded_at) : "no recording"),
      h("td", { class: "num", "data-label": "wear" }, it.wear_mm === null || it.wear_mm === undefined ? "—" : `${GW.fmt(it.wear_mm, 2)} mm`,
        iv.length === 2 && iv[0] !== null ? h("div", { class: "muted small" }, `${GW.fmt(iv[0], 2)} – ${GW.fmt(iv[1], 2)}`) : null),
      h("td", {}, sparkline(it.spark_wear_mm || [], it.thresholds_mm)),
      h("td", { class: "num", "data-testid": "km-to-limit", "data-label": "km to limit" }, k === null || k === undefined ? "—" : `${Math.round(k).toLocaleString("en")} km`),
      h("td", { class: "small" }, it.alarm === "normal" ? "" : ack
        ? h("span", { class: "acked" }, `acknowledged by ${ack.actor}, ${GW.fmtDate(ack.at)}`)
        : h("span", { class: "unacked" }, "not acknowledged")));
    tr.addEventListener("click", (e) => { if (!(e.target instanceof HTMLAnchorElement)) { e.preventDefault(); show(it); } });
    tr.addEventListener("keydown", (e) => { if (e.key === "Enter") show(it); });
    tr.querySelector("a.asset-name").addEventListener("click", (e) => { e.preventDefault(); show(it); });
    rows.set(it.asset, tr);
    return tr;
  }

  function render() {
    GW.clear(wrap); rows.clear();
    const head = h("thead", {}, h("tr", {}, ["status", "asset", "last recording", "wear", "trend", "km to limit", "alarm"].map((c) => h("th", {}, c))));
    const body = h("tbody", {});
    if (groupBox.checked) {
      // groups in the order of their most severe asset (items come most severe first)
      const groups = new Map();
      for (const it of items) {
        const t = Shapes.place(it.train); const c = Shapes.place(it.car);
        const key = t ? `train ${t}${c ? ` · car ${c}` : ""}` : "assets not placed in a train";
        if (!groups.has(key)) groups.set(key, []);
        groups.get(key).push(it);
      }
      for (const [key, list] of groups) {
        body.append(h("tr", { class: "group" }, h("th", { colspan: "7" }, key)));
        for (const it of list) body.append(row(it));
      }
    } else {
      for (const it of items) body.append(row(it));
    }
    wrap.append(h("table", { id: "fleet-table", class: "fleet" }, head, body));
  }
  groupBox.addEventListener("change", render);
  render();

  async function show(it) {
    for (const [id, tr] of rows) tr.classList.toggle("selected", id === it.asset);
    history.replaceState(null, "", `/fleet.html?asset=${encodeURIComponent(it.asset)}`);
    GW.clear(detail);
    const wearPlot = h("div", { class: "plot tall", id: "trend-wear" });
    const featPlot = h("div", { class: "plot", id: "trend-features" });
    const list = h("div", { class: "table-wrap" });
    const ackBox = h("div", { id: "ack-box" });
    const thBox = h("div", { id: "th-box" });
    const auditBox = h("div", { id: "audit-box" });
    const csv = h("button", { type: "button", id: "trend-csv" }, "Download the trend as CSV");
    csv.addEventListener("click", () => GW.download(`/assets/${encodeURIComponent(it.asset)}/trend.csv`, `gearwatch-trend-${it.asset}.csv`)
      .catch((err) => csv.after(GW.note("error", err.message))));
    detail.append(h("h2", {}, "Gearbox ", h("span", { "data-testid": "asset-title" }, it.asset)),
      h("p", {}, "status ", h("span", { class: `sev sev-${it.severity}` }, SEVERITY_WORDS[it.severity]),
        " · last condition ", GW.conditionBadge(it.condition), " · ",
        h("span", { id: "alarm-level" }, it.alarm === "normal" ? "no alarm" : `alarm level: ${it.alarm}`), " · ",
        h("a", { href: `/?asset=${encodeURIComponent(it.asset)}` }, "upload a recording for it"), " · ",
        h("a", { href: `/gearbox.html?asset=${encodeURIComponent(it.asset)}` }, "its gearbox"), " · ", csv),
      ackBox, wearPlot, featPlot, list, h("div", { class: "grid" }, thBox, auditBox));
    ackCard(it, ackBox);
    thresholdsCard(it, thBox);
    auditCard(it.asset, auditBox);
    let tr;
    try { tr = Shapes.trend(await GW.api(`/assets/${encodeURIComponent(it.asset)}/trend`)); } catch (err) { GW.showError(wearPlot, err); return; }
    const pts = tr.points.filter((p) => p.t);
    if (!pts.length) { GW.clear(wearPlot).append(GW.note("info", "No recordings for this gearbox yet.")); featPlot.remove(); return; }
    SvgPlot.trend(wearPlot, pts, tr.thresholds);
    if (!pts.some((p) => p.wear !== null && p.wear !== undefined)) {
      wearPlot.before(GW.note("info", "No wear estimate yet for this gearbox: its recordings say unknown (open one to see why)."));
    }
    const feats = [["rms", "RMS, m/s²", "#37474f"], ["kurtosis", "kurtosis", "#6a1b9a"], ["peak_to_peak", "peak-to-peak, m/s²", "#ef6c00"]];
    SvgPlot.timeLines(featPlot, pts.map((p) => p.t), feats.map(([k, label, color]) => ({ name: label, color,
      y: pts.map((p) => p.features[k]) })), { title: "features over time" });
    list.append(h("table", { id: "trend-table" },
      h("thead", {}, h("tr", {}, ["recorded", "wear, mm", "condition", "alarm", ""].map((c) => h("th", {}, c)))),
      h("tbody", {}, [...pts].reverse().map((p) => h("tr", {}, h("td", {}, GW.fmtDate(p.t)), h("td", { class: "num" }, GW.fmt(p.wear, 2)),
        h("td", {}, GW.conditionBadge(p.condition)), h("td", {}, p.alarm ?? "–"),
        h("td", {}, p.recording !== undefined ? h("a", { href: `/recording.html?id=${encodeURIComponent(p.recording)}` }, "open") : ""))))));
  }

  function ackCard(it, el) {
    if (it.alarm === "normal") return;
    const ack = it.acknowledged;
    if (ack) {
      el.append(GW.note("info", `The ${it.alarm} was acknowledged by ${ack.actor} on ${GW.fmtDate(ack.at)}`, ack.note ? `: ${ack.note}` : "."));
      return;
    }
    if (!canAck) { el.append(GW.note("warn", `This ${it.alarm} is not acknowledged. Acknowledging needs a key with role ingest.`)); return; }
    const by = h("input", { name: "by", id: "ack-by", placeholder: "your name", maxlength: "60", required: true });
    const note = h("input", { name: "note", id: "ack-note", placeholder: "what is done about it (optional)", maxlength: "500" });
    const btn = h("button", { type: "submit", class: "primary", id: "ack-send" }, `Acknowledge the ${it.alarm}`);
    const form = h("form", { class: "note warn ack", id: "ack-form" }, h("strong", {}, `This ${it.alarm} is not acknowledged. `),
      h("div", { class: "fields" }, h("label", {}, "acknowledged by", by), h("label", {}, "note", note)), h("div", { class: "actions" }, btn));
    form.addEventListener("submit", async (e) => {
      e.preventDefault();
      if (!by.value.trim()) { by.focus(); return; }
      btn.disabled = true;
      try {
        it.acknowledged = await GW.api(`/assets/${encodeURIComponent(it.asset)}/acknowledge`,
          { method: "POST", body: { by: by.value.trim(), note: note.value.trim() || undefined } });
        GW.clear(el); ackCard(it, el);
        const old = rows.get(it.asset);
        if (old) { const fresh = row(it); fresh.classList.add("selected"); old.replaceWith(fresh); }
        auditCard(it.asset, document.getElementById("audit-box"));
      } catch (err) { btn.disabled = false; form.append(GW.note("error", err.message)); }
    });
    el.append(form);
  }

  function thresholdsCard(it, el) {
    const th = it.thresholds_mm;
    const LABELS = [["warning_rise_mm", "warning from"], ["warning_fall_mm", "warning clears below"],
      ["alarm_rise_mm", "alarm from"], ["alarm_fall_mm", "alarm clears below"]];
    const form = h("form", { class: "fields", id: "th-form" }, LABELS.map(([k, label]) => h("label", {}, `${label}, mm`,
      h("input", { type: "number", name: k, step: "0.01", min: "0.01", max: "9.99", value: String(th[k]), disabled: !isAdmin, required: true }))));
    const out = h("div", { "aria-live": "polite" });
    const save = h("button", { type: "button", class: "primary", id: "th-save", disabled: !isAdmin }, "Save thresholds");
    save.addEventListener("click", () => form.requestSubmit());
    const reset = h("button", { type: "button", disabled: !isAdmin || !it.own_thresholds }, "Back to the defaults");
    el.append(h("section", { class: "card" }, h("h2", {}, "Alarm thresholds of this asset"),
      h("p", { class: "muted small" }, it.own_thresholds ? "This asset has its own thresholds. " : "The fleet's default thresholds. ",
        "A level rises at its threshold and clears only below the lower one (hysteresis), so a gearbox at a boundary does not flicker."),
      form, h("div", { class: "actions" }, save, reset), out, isAdmin ? null : h("p", { class: "muted small" }, "Changing them needs a key with role admin.")));
    form.addEventListener("submit", async (e) => {
      e.preventDefault(); GW.clear(out);
      const body = {};
      for (const [k, label] of LABELS) {
        const v = Number(form.elements[k].value);
        if (!Number.isFinite(v) || v <= 0) { out.append(GW.note("error", `Enter "${label}" in mm.`)); return; }
        body[k] = v;
      }
      try {
        const upd = await GW.api(`/assets/${encodeURIComponent(it.asset)}/thresholds`, { method: "PUT", body });
        location.assign(`/fleet.html?asset=${encodeURIComponent(upd.asset)}`);
      } catch (err) { GW.showError(out, err); }
    });
    reset.addEventListener("click", async () => {
      try {
        await GW.api(`/assets/${encodeURIComponent(it.asset)}/thresholds`, { method: "DELETE" });
        location.assign(`/fleet.html?asset=${encodeURIComponent(it.asset)}`);
      } catch (err) { GW.showError(out, err); }
    });
  }

  async function auditCard(asset, el) {
    if (!el) return;
    GW.clear(el);
    let trail;
    try { trail = (await GW.api(`/assets/${encodeURIComponent(asset)}/audit`)).items || []; } catch (err) { GW.showError(el, err); return; }
    const what = (t) => (t.action === "acknowledge" ? `acknowledged the ${t.level}${t.note ? `: ${t.note}` : ""}`
      : t.action === "thresholds" ? (t.detail && t.detail.after ? "set its own thresholds" : "went back to the default thresholds")
        : t.action === "gearbox" ? "changed the gearbox" : t.action);
    el.append(h("section", { class: "card" }, h("h2", {}, "Audit trail"),
      trail.length ? h("div", { class: "table-wrap" }, h("table", { id: "audit-table" },
        h("thead", {}, h("tr", {}, ["when", "who", "what"].map((c) => h("th", {}, c)))),
        h("tbody", {}, trail.map((t) => h("tr", {}, h("td", {}, GW.fmtDate(t.at)), h("td", {}, t.actor), h("td", {}, what(t)))))))
        : h("p", { class: "muted" }, "Nothing yet.")));
  }

  const pre = GW.param("asset");
  show(items.find((it) => it.asset === pre) || items[0]);
});
