// Normalise REST responses into the shapes the pages draw. interfaces.md fixes the diagnosis keys;
// for the other payloads the field names are read from the service's response models, with the
// few spellings accepted here kept in this one file.
"use strict";

const Shapes = (() => {
  function pick(obj, ...names) {
    for (const n of names) if (obj && obj[n] !== undefined && obj[n] !== null) return obj[n];
    return undefined;
  }

  /** Spectrum payload -> {freq: number[], amp: number[], meshHz, unit}. */
  function spectrum(s) {
    const freq = pick(s, "freq_hz", "frequency_hz", "frequencies_hz", "f_hz", "freq") || [];
    const amp = pick(s, "amplitude", "amplitude_m_s2", "amplitudes", "amp") || [];
    if (freq.length !== amp.length) throw new Error("spectrum: frequency and amplitude lengths differ");
    // mesh harmonics and shaft sidebands as the server located them on the asset's gearbox
    return { freq, amp, meshHz: pick(s, "mesh_hz"), unit: pick(s, "unit", "units") || "m/s²",
      harmonics: pick(s, "harmonics") || [], sidebands: pick(s, "sidebands") || [] };
  }

  /** Recording payload -> {id, asset, filename, rpm, torque_nm, fs_hz, created, diagnosis, warnings}. */
  function recording(r) {
    const d = pick(r, "diagnosis") || {};
    return {
      id: pick(r, "id"), asset: pick(r, "asset", "asset_id"), filename: pick(r, "filename", "file_name", "name"),
      rpm: pick(r, "rpm"), torque_nm: pick(r, "torque_nm"), fs_hz: pick(r, "fs_hz"),
      created: pick(r, "recorded_at", "created_at", "created", "uploaded_at"),
      // the recording's and its diagnosis's warnings overlap (the reader's are in both): each once
      diagnosis: d, warnings: [...new Set([].concat(pick(r, "warnings") || [], pick(d, "warnings") || []))],
    };
  }

  /** A place name, or null where none is given (the service stores a car-less train's car as "-"). */
  function place(v) { return v === undefined || v === null || v === "" || v === "-" ? null : String(v); }

  /** Asset list payload (AssetList) -> [{id, train, car, condition, wear_mm, n, updated, kmToLimit, geometry}];
   * train and car are null where not given; kmToLimit from the prognosis when the service has it. */
  function assets(payload) {
    const list = Array.isArray(payload) ? payload : (pick(payload, "items", "assets") || []);
    return list.map((a) => ({
      id: String(pick(a, "asset", "id")),
      train: place(pick(a, "train")), car: place(pick(a, "car")),
      condition: pick(a, "last_condition", "condition") || "unknown",
      wear_mm: pick(a, "last_wear_mm", "wear_mm"),
      n: pick(a, "n_recordings"),
      updated: pick(a, "last_recorded_at"),
      kmToLimit: kmToLimit(pick(a, "km_to_limit")),
      geometry: pick(a, "geometry") || {},
      baseline: pick(a, "baseline_recording_id"),
    }));
  }

  /** `km_to_limit` as a number, or the median of [lo, median, hi]; null when absent. */
  function kmToLimit(v) {
    if (v === undefined || v === null) return null;
    if (Array.isArray(v)) return v.length >= 2 && Number.isFinite(Number(v[1])) ? Number(v[1]) : null;
    if (typeof v === "object") return kmToLimit(pick(v, "median", "km"));
    return Number.isFinite(Number(v)) ? Number(v) : null;
  }

  /** Trend payload (TrendPublic) -> {points: [{t, wear, lo, hi, alarm, condition, features}], alarm, thresholds}. */
  function trend(payload) {
    const list = Array.isArray(payload) ? payload : (pick(payload, "points") || []);
    const points = list.map((p) => {
      const iv = pick(p, "wear_interval_mm") || [null, null];
      return {
        t: pick(p, "recorded_at"), wear: pick(p, "wear_mm"), lo: iv[0], hi: iv[1],
        condition: pick(p, "condition") || "unknown", alarm: pick(p, "alarm"), motion: pick(p, "motion"),
        features: pick(p, "features") || {}, recording: pick(p, "recording_id"),
      };
    });
    return { points, alarm: pick(payload, "alarm"), thresholds: pick(payload, "thresholds_mm") || {} };
  }

  /** Library payload -> {hash, signatures: [{wear, rpm, torque, features, spread}]}. */
  function library(payload) {
    const list = Array.isArray(payload) ? payload : (pick(payload, "items") || []);
    return {
      hash: (pick(payload, "model_hashes") || [])[0],
      signatures: list.map((s) => ({
        wear: Number(pick(s, "wear_mm")), rpm: Number(pick(s, "rpm")), torque: Number(pick(s, "torque_nm")),
        features: pick(s, "features", "mean") || {}, spread: pick(s, "spread", "std", "features_std") || {},
      })),
    };
  }

  /** Job payload -> result object (the finished job's result). */
  function jobResult(job) { return pick(job, "result", "output") || {}; }

  return { pick, place, spectrum, recording, assets, kmToLimit, trend, library, jobResult };
})();
