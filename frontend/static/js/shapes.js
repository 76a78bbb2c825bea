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
    return { freq, amp, meshHz: pick(s, "mesh_hz"), unit: pick(s, "unit", "units") || "m/s²" };
  }

  /** Recording payload -> {id, asset, filename, rpm, torque_nm, fs_hz, created, diagnosis, warnings}. */
  function recording(r) {
    const d = pick(r, "diagnosis") || {};
    return {
      id: pick(r, "id"), asset: pick(r, "asset", "asset_id"), filename: pick(r, "filename", "file_name", "name"),
      rpm: pick(r, "rpm"), torque_nm: pick(r, "torque_nm"), fs_hz: pick(r, "fs_hz"),
      created: pick(r, "recorded_at", "created_at", "created", "uploaded_at"),
      diagnosis: d, warnings: [].concat(pick(r, "warnings") || [], pick(d, "warnings") || []),
    };
  }

  /** Asset list payload -> [{id, train, car, gearbox, condition, wear_mm, rpm, torque_nm, fs_hz, updated}]. */
  function assets(payload) {
    const list = Array.isArray(payload) ? payload : (pick(payload, "assets", "items") || []);
    return list.map((a) => {
      const id = String(pick(a, "asset", "id", "name", "asset_id"));
      const parts = id.split("/");
      const latest = pick(a, "latest", "last_diagnosis", "diagnosis") || {};
      return {
        id,
        train: String(pick(a, "train") ?? (parts.length === 3 ? parts[0] : "unassigned")),
        car: String(pick(a, "car") ?? (parts.length === 3 ? parts[1] : "–")),
        gearbox: String(pick(a, "gearbox") ?? (parts.length === 3 ? parts[2] : id)),
        condition: pick(a, "condition") || pick(latest, "condition") || "unknown",
        wear_mm: pick(a, "wear_mm") ?? pick(latest, "wear_mm"),
        rpm: pick(a, "rpm", "last_rpm"), torque_nm: pick(a, "torque_nm", "last_torque_nm"),
        fs_hz: pick(a, "fs_hz", "last_fs_hz"),
        updated: pick(a, "last_recorded_at", "updated_at", "last_seen"),
      };
    });
  }

  /** Trend payload -> {points: [{t, wear, lo, hi, alarm, condition, features}], alarm}. */
  function trend(payload) {
    const list = Array.isArray(payload) ? payload : (pick(payload, "points", "trend", "items") || []);
    const points = list.map((p) => {
      const d = pick(p, "diagnosis") || p;
      const iv = pick(d, "wear_interval_mm") || [null, null];
      return {
        t: pick(p, "recorded_at", "time", "created_at", "t"), wear: pick(d, "wear_mm"), lo: iv[0], hi: iv[1],
        condition: pick(d, "condition") || "unknown", alarm: pick(p, "alarm", "alarm_level"),
        features: pick(d, "features") || {}, recording: pick(p, "recording_id", "id"),
      };
    });
    return { points, alarm: pick(payload, "alarm", "alarm_level", "current_alarm") };
  }

  /** Library payload -> {hash, signatures: [{wear, rpm, torque, features, spread}]}. */
  function library(payload) {
    const list = Array.isArray(payload) ? payload : (pick(payload, "signatures", "points", "items") || []);
    return {
      hash: pick(payload, "model_hash", "hash"),
      signatures: list.map((s) => ({
        wear: Number(pick(s, "wear_mm")), rpm: Number(pick(s, "rpm")), torque: Number(pick(s, "torque_nm")),
        features: pick(s, "features", "mean") || {}, spread: pick(s, "spread", "std", "features_std") || {},
      })),
    };
  }

  /** Job payload -> result object (the finished job's result). */
  function jobResult(job) { return pick(job, "result", "output") || {}; }

  return { pick, spectrum, recording, assets, trend, library, jobResult };
})();
