// GearWatch dashboard: the REST client, safe DOM building and the page frame.
// Every string that comes from the API is put into the page with textContent (through `h`),
// never as HTML, so an asset or file name can never become markup or script.
"use strict";

const GW = (() => {
  const KEY_STORE = "gearwatch.apiKey";
  const API = "/api/v1";

  // Condition classes of interfaces.md and the colours the whole dashboard uses for them.
  const CONDITION_COLOURS = {
    healthy: "#2e7d32", early_wear: "#f9a825", worn: "#ef6c00", severe: "#c62828",
    unknown: "#757575",
  };
  // Wear thresholds of the condition classes (issue 5 defaults, mm): healthy < 0.1 <= early < 0.2 ...
  const WEAR_BANDS_MM = [
    { from: 0.0, to: 0.1, condition: "healthy" },
    { from: 0.1, to: 0.2, condition: "early_wear" },
    { from: 0.2, to: 0.3, condition: "worn" },
    { from: 0.3, to: 0.4, condition: "severe" },
  ];
  // Reference gear pair (seed paper Table 1): 36-tooth pinion, 90-tooth wheel.
  const TEETH = { pinion: 36, wheel: 90 };

  /** Build an element. Children that are strings or numbers become text nodes (never HTML). */
  function h(tag, attrs, ...children) {
    const el = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v === undefined || v === null || v === false) continue;
      if (k === "class") el.className = v;
      else if (k === "text") el.textContent = String(v);
      else if (k.startsWith("on") && typeof v === "function") el.addEventListener(k.slice(2), v);
      else if (k === "style" && typeof v === "object") Object.assign(el.style, v);
      else el.setAttribute(k, String(v));
    }
    for (const c of children.flat()) {
      if (c === undefined || c === null || c === false) continue;
      el.append(c instanceof Node ? c : document.createTextNode(String(c)));
    }
    return el;
  }

  function clear(el) {
    while (el.firstChild) el.removeChild(el.firstChild);
    return el;
  }

  function fmt(x, digits = 3) {
    if (x === null || x === undefined || Number.isNaN(Number(x))) return "–";
    const v = Number(x);
    if (v !== 0 && (Math.abs(v) >= 1e5 || Math.abs(v) < 1e-3)) return v.toExponential(digits - 1);
    return v.toPrecision(digits).replace(/\.?0+$/, (m) => (m.includes(".") ? "" : m));
  }

  function getKey() { return sessionStorage.getItem(KEY_STORE) || ""; }
  function setKey(k) { sessionStorage.setItem(KEY_STORE, k); }
  function signOut() { sessionStorage.removeItem(KEY_STORE); }

  class ApiError extends Error {
    constructor(status, message) { super(message); this.status = status; }
  }

  function reasonOf(status, body) {
    if (body && typeof body === "object") {
      const d = body.detail !== undefined ? body.detail : body.message;
      if (typeof d === "string") return d;
      if (Array.isArray(d)) return d.map((e) => (e && e.msg) || JSON.stringify(e)).join("; ");
      if (d) return JSON.stringify(d);
    }
    return `HTTP ${status}`;
  }

  function toSignIn() {
    const next = location.pathname + location.search;
    location.assign("/signin.html?next=" + encodeURIComponent(next));
  }

  /** JSON request to the REST API with the stored key; 401 sends the user to the sign-in page. */
  async function api(path, { method = "GET", body, form, redirect401 = true } = {}) {
    const headers = { Accept: "application/json" };
    const key = getKey();
    if (key) headers["X-API-Key"] = key;
    let payload;
    if (form) payload = form;
    else if (body !== undefined) { headers["Content-Type"] = "application/json"; payload = JSON.stringify(body); }
    const resp = await fetch(API + path, { method, headers, body: payload, credentials: "same-origin" });
    let data = null;
    const text = await resp.text();
    try { data = text ? JSON.parse(text) : null; } catch (_) { data = text; }
    if (resp.status === 401 && redirect401) { toSignIn(); throw new ApiError(401, "sign-in needed"); }
    if (!resp.ok) throw new ApiError(resp.status, reasonOf(resp.status, data));
    return data;
  }

  /** Multipart upload with progress (XMLHttpRequest: fetch has no upload progress). */
  function upload(path, form, onProgress, headers = {}) {
    return new Promise((resolve, reject) => {
      const xhr = new XMLHttpRequest();
      xhr.open("POST", API + path);
      xhr.setRequestHeader("Accept", "application/json");
      for (const [k, v] of Object.entries(headers)) xhr.setRequestHeader(k, v);
      const key = getKey();
      if (key) xhr.setRequestHeader("X-API-Key", key);
      xhr.upload.onprogress = (e) => { if (e.lengthComputable) onProgress("upload", e.loaded / e.total); };
      xhr.upload.onload = () => onProgress("analyse", null);
      xhr.onerror = () => reject(new ApiError(0, "the service could not be reached"));
      xhr.onload = () => {
        let data = null;
        try { data = xhr.responseText ? JSON.parse(xhr.responseText) : null; } catch (_) { data = null; }
        if (xhr.status === 401) { toSignIn(); reject(new ApiError(401, "sign-in needed")); return; }
        if (xhr.status < 200 || xhr.status >= 300) { reject(new ApiError(xhr.status, reasonOf(xhr.status, data))); return; }
        resolve({ status: xhr.status, data });
      };
      xhr.send(form);
    });
  }

  /** Poll a job until it is done; onProgress(fraction 0..1, job). Resolves with the final job. */
  async function pollJob(jobId, onProgress, intervalMs = 400) {
    for (;;) {
      const job = await api(`/jobs/${encodeURIComponent(jobId)}`);
      const p = Number(job.progress || 0);
      onProgress(Math.max(0, Math.min(1, p)), job);
      const st = String(job.status || job.state || "").toLowerCase();
      if (["done", "succeeded", "success", "finished", "complete", "completed"].includes(st)) return job;
      if (["failed", "error", "cancelled", "canceled"].includes(st)) {
        throw new ApiError(500, job.error || job.message || `job ${jobId} ${st}`);
      }
      await new Promise((r) => setTimeout(r, intervalMs));
    }
  }

  const NAV = [
    ["/", "Upload"], ["/fleet.html", "Fleet"], ["/model.html", "Model explorer"],
    ["/calibration.html", "Calibration"], ["/observability.html", "Where to record"],
  ];

  /** Header with navigation and the sign-in state; returns the page's <main>. */
  function frame(title) {
    document.title = `GearWatch · ${title}`;
    const nav = h("nav", { class: "nav", "aria-label": "pages" },
      NAV.map(([href, label]) => h("a", {
        href, class: location.pathname === href || (href === "/" && location.pathname === "/index.html") ? "active" : "",
      }, label)));
    const who = getKey()
      ? h("button", { class: "link", type: "button", onclick: () => { signOut(); toSignIn(); } }, "Sign out")
      : h("a", { href: "/signin.html" }, "Sign in");
    const header = h("header", { class: "top" },
      h("a", { href: "/", class: "brand" }, "GearWatch"), nav, h("div", { class: "who" }, who));
    document.body.prepend(header);
    const main = document.querySelector("main");
    main.prepend(h("h1", {}, title));
    return main;
  }

  /** A message box (kind: info | error | warn). */
  function note(kind, ...text) { return h("div", { class: `note ${kind}`, role: kind === "error" ? "alert" : "status" }, ...text); }

  function showError(where, err) {
    clear(where).append(note("error", err && err.message ? err.message : String(err)));
  }

  /** Progress bar element with set(fraction | null for indeterminate, label). */
  function progressBar() {
    const bar = h("div", { class: "bar" });
    const label = h("span", { class: "bar-label" });
    const el = h("div", { class: "progress", role: "progressbar", "aria-valuemin": "0", "aria-valuemax": "100" }, bar, label);
    el.set = (fraction, text) => {
      if (fraction === null || fraction === undefined) {
        el.classList.add("indeterminate"); bar.style.width = "100%"; el.removeAttribute("aria-valuenow");
      } else {
        el.classList.remove("indeterminate");
        const pct = Math.round(100 * Math.max(0, Math.min(1, fraction)));
        bar.style.width = pct + "%"; el.setAttribute("aria-valuenow", String(pct));
      }
      label.textContent = text || "";
    };
    return el;
  }

  function conditionBadge(condition) {
    const c = CONDITION_COLOURS[condition] ? condition : "unknown";
    return h("span", { class: `badge cond-${c}`, "data-condition": c }, c.replace("_", " "));
  }

  function param(name) { return new URLSearchParams(location.search).get(name); }

  /** Shaft frequencies from the mesh frequency (Hz): f_mesh = z1 * f_pinion = z2 * f_wheel. */
  function shaftsFromMesh(meshHz, teeth = TEETH) {
    return { pinion: meshHz / teeth.pinion, wheel: meshHz / teeth.wheel };
  }

  return {
    h, clear, fmt, api, upload, pollJob, frame, note, showError, progressBar, conditionBadge,
    param, getKey, setKey, signOut, ApiError, CONDITION_COLOURS, WEAR_BANDS_MM, TEETH, shaftsFromMesh,
  };
})();
