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
  // Wear thresholds of the condition classes (the matcher's defaults, mm): healthy < 0.1 <= early < 0.2 ...
  const WEAR_BANDS_MM = [
    { from: 0.0, to: 0.1, condition: "healthy" },
    { from: 0.1, to: 0.2, condition: "early_wear" },
    { from: 0.2, to: 0.3, condition: "worn" },
    { from: 0.3, to: 0.4, condition: "severe" },
  ];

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

  // The key lives in this tab's sessionStorage only (gone when the tab closes; never in
  // localStorage or a cookie, so no other site and no later visitor of the machine sees it).
  // A new tab of the same dashboard asks the open ones for it over a BroadcastChannel, which
  // only pages of this origin can join; signing out in one tab signs out every tab.
  const channel = typeof BroadcastChannel === "function" ? new BroadcastChannel("gearwatch.key") : null;
  function getKey() { return sessionStorage.getItem(KEY_STORE) || ""; }
  function setKey(k) { sessionStorage.setItem(KEY_STORE, k); }
  function forgetKey() { sessionStorage.removeItem(KEY_STORE); }  // this tab only
  function signOut() {
    sessionStorage.removeItem(KEY_STORE);
    if (channel) channel.postMessage({ type: "signed-out" });
  }
  let handoff = null;
  if (channel) {
    channel.onmessage = (ev) => {
      const m = ev.data || {};
      if (m.type === "need-key" && getKey()) channel.postMessage({ type: "key", key: getKey() });
      else if (m.type === "signed-out") { sessionStorage.removeItem(KEY_STORE); }
    };
  }
  /** Resolve once a key is here: this tab's, or one handed over by another open tab (waits
   * at most `ms`). */
  function keyReady(ms = 250) {
    if (getKey() || !channel) return Promise.resolve(getKey());
    if (!handoff) {
      handoff = new Promise((resolve) => {
        const done = () => { channel.removeEventListener("message", on); resolve(getKey()); };
        const on = (ev) => { if (ev.data && ev.data.type === "key" && ev.data.key) { setKey(ev.data.key); done(); } };
        channel.addEventListener("message", on);
        channel.postMessage({ type: "need-key" });
        setTimeout(done, ms);
      });
    }
    return handoff;
  }

  // What the service (shared with the command line) says in flags, in the browser's words.
  const FLAG_WORDS = [
    [/pass --fs \(fs_hz\)/g, "enter the sampling rate (Hz) in the form"],
    [/pass --rpm \(pinion r\/min\)/g, "enter the pinion speed (r/min) in the form"],
    [/pass --channel( NAME)?/g, "choose the channel in the form"],
    [/pass --units( [a-z/0-9]+)?/g, "choose the units in the form"],
    [/pass --torque-nm( T)?/g, "enter the torque (N m) in the form"],
    [/the sidecar FILE\.json/g, "a sidecar NAME.json dropped with the file"],
    [/\(create one with `gearwatch apikey create --role (\w+)`\)/g, "(ask an administrator for a key with role $1)"],
    [/`gearwatch [^`]*`/g, "an administrator's command"],
    [/(^|\s)--([a-z][a-z-]*)/g, "$1the $2 field"],
  ];
  function words(msg) {
    let out = String(msg);
    for (const [re, rep] of FLAG_WORDS) out = out.replace(re, rep);
    return out;
  }

  /** "2026-12-18 09:30" in the browser's time zone (an ISO time from the API). */
  function fmtDate(iso, withTime = true) {
    if (!iso) return "–";
    const d = new Date(iso);
    if (Number.isNaN(d.getTime())) return String(iso);
    const p = (n) => String(n).padStart(2, "0");
    const day = `${d.getFullYear()}-${p(d.getMonth() + 1)}-${p(d.getDate())}`;
    return withTime ? `${day} ${p(d.getHours())}:${p(d.getMinutes())}` : day;
  }
  /** "5 min ago", "3 h ago", "12 days ago". */
  function age(iso, now = Date.now()) {
    if (!iso) return "never";
    const s = Math.max(0, (now - new Date(iso).getTime()) / 1000);
    if (s < 90) return "just now";
    if (s < 5400) return `${Math.round(s / 60)} min ago`;
    if (s < 129600) return `${Math.round(s / 3600)} h ago`;
    return `${Math.round(s / 86400)} days ago`;
  }

  class ApiError extends Error {
    constructor(status, message) { super(message); this.status = status; }
  }

  function reasonOf(status, body) {
    let out = "";
    if (body && typeof body === "object") {
      const d = body.detail !== undefined ? body.detail : body.message;
      if (typeof d === "string") out = d;
      else if (Array.isArray(d)) {
        out = d.map((e) => (e && e.msg ? `${(e.loc || []).slice(-1)[0] || "input"}: ${e.msg}` : JSON.stringify(e))).join("; ");
      } else if (d) out = JSON.stringify(d);
    }
    if (!out) {
      out = status === 0 ? "the service could not be reached: check the connection and try again"
        : status >= 500 ? `the service failed (HTTP ${status}); try again, and tell an administrator if it persists`
          : `the request was refused (HTTP ${status})`;
    }
    if (status === 403) out += ". Sign in with a key that has that role (an administrator can give you one).";
    return words(out);
  }

  let pageRole = "read";
  function toSignIn(role = pageRole) {
    const next = location.pathname + location.search;
    location.assign("/signin.html?next=" + encodeURIComponent(next) + "&role=" + encodeURIComponent(role));
  }

  /** JSON request to the REST API with the stored key; 401 sends the user to the sign-in page. */
  async function api(path, { method = "GET", body, form, redirect401 = true } = {}) {
    const headers = { Accept: "application/json" };
    const key = await keyReady();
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

  /** Like `api` for a file (PDF, CSV): fetched with the key, then saved or opened. */
  async function download(path, filename) {
    const key = await keyReady();
    const resp = await fetch(API + path, { headers: key ? { "X-API-Key": key } : {} });
    if (resp.status === 401) { toSignIn(); throw new ApiError(401, "sign-in needed"); }
    if (!resp.ok) {
      let data = null;
      try { data = await resp.json(); } catch (_) { data = null; }
      throw new ApiError(resp.status, reasonOf(resp.status, data));
    }
    const url = URL.createObjectURL(await resp.blob());
    const a = h("a", { href: url, download: filename });
    document.body.append(a); a.click(); a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  }

  let who = null;
  /** The signed-in key's role ({role, key_prefix, auth}); null when not signed in. */
  function whoami() {
    if (!who) who = api("/whoami", { redirect401: false }).catch(() => null);
    return who;
  }
  const ROLE_RANK = { read: 0, ingest: 1, admin: 2 };
  async function can(role) {
    const w = await whoami();
    return !!w && ROLE_RANK[w.role] >= ROLE_RANK[role];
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

  const ROLE_WORDS = { read: "read (view)", ingest: "ingest (upload and acknowledge)", admin: "admin (change settings)" };

  /** Fill the page's header (rendered by the server with the navigation, app/api/routes/pages.py)
   * with the sign-in state; returns the page's <main> with its heading.
   * `role`: the role the page needs (named on the sign-in page it sends you to). */
  function frame(title, { role = "read" } = {}) {
    pageRole = role;
    document.title = `GearWatch · ${title}`;
    const whoBox = document.getElementById("who");
    const showWho = (w) => {
      clear(whoBox).append(getKey()
        ? h("span", {}, w && w.role ? h("span", { class: "muted-inv", "data-role": w.role }, `key role ${w.role} · `) : "",
          h("button", { class: "link", type: "button", onclick: () => { signOut(); toSignIn(); } }, "Sign out"))
        : h("a", { href: `/signin.html?role=${encodeURIComponent(role)}` }, "Sign in"));
    };
    showWho(null);
    if (!location.pathname.startsWith("/signin")) keyReady().then((k) => (k ? whoami() : null)).then(showWho);
    const main = document.querySelector("main");
    main.prepend(h("h1", {}, title));
    return main;
  }

  /** A message box (kind: info | error | warn). */
  function note(kind, ...text) { return h("div", { class: `note ${kind}`, role: kind === "error" ? "alert" : "status" }, ...text); }

  function showError(where, err) {
    clear(where).append(note("error", words(err && err.message ? err.message : String(err))));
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

  return {
    h, clear, fmt, fmtDate, age, words, api, download, upload, pollJob, frame, note, showError, progressBar,
    conditionBadge, param, getKey, setKey, forgetKey, signOut, keyReady, whoami, can, ROLE_WORDS, ApiError,
    CONDITION_COLOURS, WEAR_BANDS_MM,
  };
})();
