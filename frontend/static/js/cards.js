// The diagnosis card: wear with its interval, condition colour, motion class, key features, warnings.
"use strict";

const Cards = (() => {
  const { h } = GW;
  const KEY_FEATURES = [
    ["rms", "RMS", "m/s²"], ["kurtosis", "kurtosis", ""], ["peak_to_peak", "peak-to-peak", "m/s²"],
    ["crest_factor", "crest factor", ""], ["sideband_index", "sideband index", ""],
    ["sideband_level_factor", "sideband level factor", ""], ["fm0", "FM0", ""], ["fm4", "FM4", ""],
    ["na4", "NA4", ""], ["m6a", "M6A", ""], ["m8a", "M8A", ""], ["er", "ER", ""],
  ];

  /** @param d diagnosis object (keys of `diagnose --json`); @param warnings the warnings to list (`Shapes.recording(...).warnings`). */
  function diagnosis(d, warnings = []) {
    const cond = d.condition || "unknown";
    const iv = d.wear_interval_mm || [];
    const wear = d.wear_mm === null || d.wear_mm === undefined
      ? h("span", { class: "big" }, "not estimated")
      : h("span", { class: "big", "data-testid": "wear" }, `${GW.fmt(d.wear_mm, 2)} mm`);
    const interval = iv.length === 2 && iv[0] !== null
      ? h("span", { class: "muted" }, ` interval ${GW.fmt(iv[0], 2)} – ${GW.fmt(iv[1], 2)} mm`) : null;
    const f = d.features || {};
    const rows = KEY_FEATURES.filter(([k]) => f[k] !== undefined && f[k] !== null)
      .map(([k, label, unit]) => h("tr", {}, h("th", { scope: "row" }, label), h("td", {}, GW.fmt(f[k], 4), unit ? ` ${unit}` : "")));
    const warn = [].concat(warnings || []).map((w) => (typeof w === "string" ? w : (w.message || JSON.stringify(w))));
    return h("section", { class: `card diag cond-border-${GW.CONDITION_COLOURS[cond] ? cond : "unknown"}`, "data-testid": "diagnosis" },
      h("div", { class: "diag-head" },
        h("div", {}, h("div", { class: "label" }, "uniform wear depth"), wear, interval),
        h("div", {}, h("div", { class: "label" }, "condition"), GW.conditionBadge(cond)),
        h("div", {}, h("div", { class: "label" }, "motion"), h("span", { class: "motion", "data-testid": "motion" }, d.motion || "–")),
        h("div", {}, h("div", { class: "label" }, "mesh frequency"), h("span", {}, d.mesh_hz ? `${GW.fmt(d.mesh_hz, 5)} Hz` : "–"))),
      rows.length ? h("table", { class: "features" }, h("tbody", {}, rows)) : null,
      warn.length ? h("ul", { class: "warnings", "data-testid": "warnings" }, warn.map((w) => h("li", {}, w))) : null,
      d.model_version ? h("p", { class: "muted small" }, "model ", d.model_version) : null);
  }

  return { diagnosis, KEY_FEATURES };
})();
