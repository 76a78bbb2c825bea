// Batch inbox: every scan of the inbox folder (`GEARWATCH_INBOX_DIR`, or `gearwatch batch DIR`),
// with the files it accepted (linked to their recording) and those it rejected, with the reason.
"use strict";

document.addEventListener("DOMContentLoaded", async () => {
  const { h } = GW;
  const main = GW.frame("Batch inbox");
  main.append(h("section", { class: "card", id: "batch-help" },
    h("p", {}, "Recordings copied into the service's inbox folder are diagnosed on the next scan (every few minutes). ",
      "Put the operating point beside each file in a sidecar ", h("code", {}, "NAME.json"), " or ", h("code", {}, "NAME.csv.json"), ":"),
    h("pre", { class: "code" }, '{"asset": "T12-C3-GB1", "rpm": 2000, "torque_nm": 450,\n "fs_hz": 25600, "units": "m/s2", "channel": "chan1",\n "recorded_at": "2026-12-18T09:30:00+01:00"}'),
    h("p", { class: "muted small" }, "Every key is optional; a file already diagnosed is skipped, a changed sidecar makes it new. ",
      "Scripts can also upload through the API: see ", h("a", { href: "/docs" }, "the API documentation"), ".")));
  const box = h("div", { id: "runs" });
  main.append(box);

  let runs;
  try { runs = (await GW.api("/batch/runs?limit=20")).items || []; } catch (err) { GW.showError(box, err); return; }
  if (!runs.length) {
    box.append(GW.note("info", "No batch run yet: the inbox has not been scanned (is GEARWATCH_INBOX_DIR set on the service?)."));
    return;
  }
  const STATUS_WORDS = { processed: "accepted", rejected: "rejected", skipped: "already done", pending: "waiting (still being copied?)" };
  for (const r of runs) {
    const files = r.files || [];
    const shown = files.filter((f) => f.status !== "skipped");
    box.append(h("section", { class: "card run", "data-run": r.run_id },
      h("h2", {}, `Run ${r.run_id} · ${GW.fmtDate(r.started_at)}`, h("span", { class: "muted small" }, ` (${GW.age(r.started_at)})`)),
      h("p", { class: "muted" }, `folder ${r.directory} · seen ${r.seen} · `,
        h("strong", { class: "ok-text" }, `${r.processed} accepted`), " · ",
        h("strong", { class: r.rejected ? "bad-text" : "" }, `${r.rejected} rejected`),
        ` · ${r.skipped} already done`, r.pending ? ` · ${r.pending} waiting` : "",
        r.finished_at ? "" : " · still running"),
      shown.length ? h("div", { class: "table-wrap" }, h("table", { class: "run-files" },
        h("thead", {}, h("tr", {}, ["file", "result", "reason or recording"].map((c) => h("th", {}, c)))),
        h("tbody", {}, shown.map((f) => h("tr", { class: `st-${f.status}` }, h("td", {}, f.file),
          h("td", {}, STATUS_WORDS[f.status] || f.status),
          h("td", {}, f.status === "rejected" ? GW.words(f.reason || "no reason given")
            : f.recording_id ? h("a", { href: `/recording.html?id=${encodeURIComponent(f.recording_id)}` }, `recording ${f.recording_id}`) : ""))))))
        : h("p", { class: "muted small" }, "Nothing new in this run.")));
  }
});
