// The diagnosis card: the wear estimate and its interval drawn on the condition scale, the
// condition in plain words (and, when it is `unknown`, why), the diagnosis' own advice, its
// warnings, and each feature beside its normal range from the asset's healthy baseline.
"use strict";

const Cards = (() => {
  const { h } = GW;
  const KEY_FEATURES = [
    ["rms", "RMS", "m/s²"], ["kurtosis", "kurtosis", ""], ["peak_to_peak", "peak-to-peak", "m/s²"],
    ["crest_factor", "crest factor", ""], ["sideband_index", "sideband index", ""],
    ["sideband_level_factor", "sideband level factor", ""], ["fm0", "FM0", ""], ["fm4", "FM4", ""],
    ["na4", "NA4", ""], ["m6a", "M6A", ""], ["m8a", "M8A", ""], ["er", "ER", ""],
  ];
  const WORDS = {
    healthy: "Healthy: no wear to speak of.", early_wear: "Early wear: keep recording, nothing to do yet.",
    worn: "Worn: plan an inspection.", severe: "Severe wear: inspect the gearbox soon.",
  };
  const SCALE_MAX_MM = GW.WEAR_BANDS_MM[GW.WEAR_BANDS_MM.length - 1].to;
  const pct = (mm) => `${(100 * Math.max(0, Math.min(SCALE_MAX_MM, mm))) / SCALE_MAX_MM}%`;

  /** The condition scale 0..0.4 mm with its coloured classes, the interval and the estimate. */
  function scale(d) {
    const iv = d.wear_interval_mm || [];
    const bar = h("div", { class: "scale-bar" },
      GW.WEAR_BANDS_MM.map((b) => h("div", { class: `scale-band cond-${b.condition}`,
        style: { left: pct(b.from), width: `calc(${pct(b.to)} - ${pct(b.from)})` }, title: b.condition.replace("_", " ") })));
    if (iv.length === 2 && iv[0] !== null && iv[1] !== null) {
      bar.append(h("div", { class: "scale-interval", "data-testid": "scale-interval",
        style: { left: pct(iv[0]), width: `calc(${pct(iv[1])} - ${pct(iv[0])})` },
        title: `interval ${GW.fmt(iv[0], 2)} – ${GW.fmt(iv[1], 2)} mm` }));
    }
    if (d.wear_mm !== null && d.wear_mm !== undefined) {
      bar.append(h("div", { class: "scale-mark", "data-testid": "scale-mark", style: { left: pct(d.wear_mm) },
        title: `estimate ${GW.fmt(d.wear_mm, 2)} mm` }));
    }
    const ticks = h("div", { class: "scale-ticks" },
      [0, 0.1, 0.2, 0.3, 0.4].map((v) => h("span", { style: { left: pct(v) } }, v === 0 ? "0 mm" : GW.fmt(v, 1))));
    const names = h("div", { class: "scale-names" },
      GW.WEAR_BANDS_MM.map((b) => h("span", { style: { left: `calc((${pct(b.from)} + ${pct(b.to)}) / 2)` } },
        b.condition.replace("_", " "))));
    return h("div", { class: "scale", "aria-label": "wear on the condition scale" }, names, bar, ticks);
  }

  /** Text the diagnosis carries about its own uncertainty or what to do (any helper may add it). */
  function advice(d) {
    const out = [];
    for (const key of ["advice", "uncertainty", "observability"]) {
      const v = d[key];
      if (typeof v === "string" && v) out.push(v);
      else if (v && typeof v === "object") {
        for (const k of ["words", "advice", "text", "message", "dominant", "where_to_record"]) {
          if (typeof v[k] === "string" && v[k]) out.push(v[k]);
        }
      }
    }
    return [...new Set(out)];
  }

  /** Why the condition is `unknown`, in plain words, from the diagnosis' own fields. */
  function whyUnknown(d) {
    const out = [];
    const iv = d.wear_interval_mm || [];
    if (d.wear_mm === null || d.wear_mm === undefined) {
      out.push("No wear could be estimated: there is no reference library for this gearbox's model yet. " +
        "An administrator builds it; until then every recording of it says unknown.");
      return out;
    }
    if (iv.length === 2) {
      const classes = GW.WEAR_BANDS_MM.filter((b) => b.to > iv[0] && b.from < iv[1]).map((b) => b.condition.replace("_", " "));
      out.push(`The ${Math.round(100 * (d.interval_level || 0.95))} % interval, ${GW.fmt(iv[0], 2)} to ${GW.fmt(iv[1], 2)} mm, ` +
        `spans ${classes.length} condition classes (${classes.join(", ")}): this recording does not tell them apart.`);
    }
    if (d.extrapolated) {
      out.push("The operating point lies outside the reference library, so the wear comes from extrapolation: " +
        "record within the library's speed and torque range.");
    } else {
      out.push("At this operating point the features change little with wear, which dominates the uncertainty: " +
        "a recording at higher torque or at another speed narrows the interval.");
    }
    if (d.torque_nm === null || d.torque_nm === undefined) {
      out.push("The torque was not given: it is averaged over, which widens the interval. Enter it when you upload.");
    }
    if (d.model && d.model.used === "uncalibrated") out.push("The asset's calibrated model was not used (its library is still being built).");
    return out;
  }

  /** Feature rows, each beside the normal range from the asset's baseline when one is known.
   * @param normal {feature: {lo, hi, base, n}} */
  function features(f, normal) {
    const rows = KEY_FEATURES.filter(([k]) => f[k] !== undefined && f[k] !== null);
    if (!rows.length) return null;
    const hasNormal = normal && Object.keys(normal).length;
    return h("table", { class: "features", "data-testid": "features" },
      h("thead", {}, h("tr", {}, h("th", {}, "feature"), h("th", { class: "num" }, "this recording"),
        hasNormal ? h("th", { class: "num" }, "normal range (healthy baseline)") : null)),
      h("tbody", {}, rows.map(([k, label, unit]) => {
        const n = normal && normal[k];
        const v = Number(f[k]);
        const out = n && (v < n.lo || v > n.hi);
        return h("tr", { class: out ? "outside" : "" }, h("th", { scope: "row" }, label),
          h("td", { class: "num" }, GW.fmt(v, 4), unit ? ` ${unit}` : "", out ? " ▲" : ""),
          hasNormal ? h("td", { class: "num", "data-feature": k }, n
            ? (n.n > 1 ? `${GW.fmt(n.lo, 3)} – ${GW.fmt(n.hi, 3)} (${n.n} healthy recordings)` : `${GW.fmt(n.base, 3)} (the baseline)`)
            : "–") : null);
      })));
  }

  /** @param d diagnosis object (keys of `diagnose --json`); @param warnings the warnings to list
   * (`Shapes.recording(...).warnings`); @param normal per-feature normal range (see `features`). */
  function diagnosis(d, warnings = [], normal = null) {
    const cond = GW.CONDITION_COLOURS[d.condition] ? d.condition : "unknown";
    const iv = d.wear_interval_mm || [];
    const wear = d.wear_mm === null || d.wear_mm === undefined
      ? h("span", { class: "big" }, "not estimated")
      : h("span", { class: "big", "data-testid": "wear" }, `${GW.fmt(d.wear_mm, 2)} mm`);
    const interval = iv.length === 2 && iv[0] !== null
      ? h("span", { class: "muted", "data-testid": "interval" }, ` ${Math.round(100 * (d.interval_level || 0.95))} % interval ${GW.fmt(iv[0], 2)} – ${GW.fmt(iv[1], 2)} mm`) : null;
    const said = cond === "unknown"
      ? h("div", { class: "note warn", "data-testid": "why-unknown" }, h("strong", {}, "Condition unknown. "),
        whyUnknown(d).map((t) => h("span", {}, t, " ")))
      : h("p", { class: "plain", "data-testid": "condition-words" }, WORDS[cond]);
    const tips = advice(d);
    const warn = [].concat(warnings || []).map((w) => (typeof w === "string" ? w : (w.message || JSON.stringify(w))));
    return h("section", { class: `card diag cond-border-${cond}`, "data-testid": "diagnosis" },
      h("div", { class: "diag-head" },
        h("div", {}, h("div", { class: "label" }, "uniform wear depth"), wear, interval),
        h("div", {}, h("div", { class: "label" }, "condition"), GW.conditionBadge(cond)),
        h("div", {}, h("div", { class: "label" }, "motion"), h("span", { class: "motion", "data-testid": "motion" }, d.motion || "–")),
        h("div", {}, h("div", { class: "label" }, "mesh frequency"), h("span", { "data-testid": "mesh-hz" }, d.mesh_hz ? `${GW.fmt(d.mesh_hz, 5)} Hz` : "–")),
        d.rpm ? h("div", {}, h("div", { class: "label" }, "pinion speed"), h("span", { "data-testid": "speed" },
          `${GW.fmt(d.rpm, 5)} r/min`, d.speed_source === "tachometer" ? " (from the tachometer)" : "")) : null),
      scale(d), said,
      tips.length ? h("ul", { class: "advice", "data-testid": "advice" }, tips.map((t) => h("li", {}, t))) : null,
      warn.length ? h("div", {}, h("div", { class: "label" }, "warnings"),
        h("ul", { class: "warnings", "data-testid": "warnings" }, warn.map((w) => h("li", {}, GW.words(w))))) : null,
      features(d.features || {}, normal),
      d.model_version ? h("p", { class: "muted small" }, "model ", d.model_version) : null);
  }

  /** The normal range of each feature from the asset's healthy baseline recording and its
   * recordings diagnosed healthy (trend points); null without a baseline. */
  async function normalRange(assetId) {
    if (!assetId) return null;
    let a;
    try { a = await GW.api(`/assets/${encodeURIComponent(assetId)}`); } catch (_) { return null; }
    if (!a.baseline_recording_id) return null;
    const [base, tr] = await Promise.all([
      GW.api(`/recordings/${encodeURIComponent(a.baseline_recording_id)}`).catch(() => null),
      GW.api(`/assets/${encodeURIComponent(assetId)}/trend`).catch(() => null)]);
    if (!base || !base.diagnosis) return null;
    const bf = base.diagnosis.features || {};
    const healthy = ((tr && tr.points) || []).filter((p) => p.condition === "healthy" && p.recording_id !== base.id);
    const out = {};
    for (const [k] of KEY_FEATURES) {
      const b = Number(bf[k]);
      if (!Number.isFinite(b)) continue;
      const vals = [b, ...healthy.map((p) => Number((p.features || {})[k])).filter(Number.isFinite)];
      out[k] = { lo: Math.min(...vals), hi: Math.max(...vals), base: b, n: vals.length };
    }
    return out;
  }

  return { diagnosis, normalRange, whyUnknown, KEY_FEATURES };
})();
