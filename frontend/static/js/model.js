// Model explorer: mesh stiffness over a mesh period for chosen wear depths (seed Fig. 2, 5), the
// backlash functions (Fig. 3, 4), bifurcation over shaft frequency and over wear (Fig. 6), phase
// plane and Poincaré section at a chosen point (Fig. 7, 8). Long runs are jobs with a progress bar.
"use strict";

document.addEventListener("DOMContentLoaded", () => {
  const { h } = GW;
  const main = GW.frame("Model explorer");
  const PALETTE = ["#1565c0", "#2e7d32", "#f9a825", "#ef6c00", "#c62828", "#6a1b9a"];
  const num = (name, label, value, attrs = {}) => h("label", {}, label,
    h("input", Object.assign({ name, id: `m-${name}`, type: "number", step: "any", value: String(value) }, attrs)));

  // --- static model: stiffness and backlash -------------------------------------------------
  const wearList = h("input", { name: "wears", id: "m-wears", value: "0, 0.1, 0.2, 0.3, 0.4" });
  const staticForm = h("form", { class: "fields" }, h("label", {}, "wear depths, mm (comma separated)", wearList),
    h("div", { class: "actions" }, h("button", { class: "primary", type: "submit" }, "Draw")));
  const kPlot = h("div", { class: "plot", id: "stiffness" });
  const bPlot = h("div", { class: "plot", id: "backlash" });
  const staticMsg = h("div");
  main.append(h("section", { class: "card" }, h("h2", {}, "Mesh stiffness and backlash"), staticForm, staticMsg,
    h("div", { class: "grid" }, kPlot, bPlot)));

  async function drawStatic() {
    GW.clear(staticMsg);
    const wears = wearList.value.split(",").map((s) => s.trim()).filter(Boolean).map(Number);
    if (!wears.length || wears.some((w) => !Number.isFinite(w) || w < 0)) {
      staticMsg.append(GW.note("error", "wear depths must be non-negative numbers in mm, e.g. 0, 0.2, 0.4")); return;
    }
    const q = wears.map((w) => `wear_mm=${encodeURIComponent(w)}`).join("&");
    const kP = GW.api(`/model/stiffness?points=256&${q}`), bP = GW.api(`/model/backlash?points=401&${q}`);
    bP.catch(() => {});  // awaited below (both requests are out at once)
    try {
      const k = await kP;
      await Plots.lines(kPlot, k.curves.map((c, i) => ({ x: c.angle_deg, y: c.stiffness_n_m.map((v) => v / 1e9),
        name: `h = ${GW.fmt(c.wear_mm, 2)} mm (mean ${GW.fmt(c.mean_n_m / 1e9, 3)} GN/m)`, color: PALETTE[i % PALETTE.length] })),
      { title: "mesh stiffness over one mesh period", xlabel: "pinion angle within the mesh period, deg",
        ylabel: "stiffness, GN/m", showlegend: true });
    } catch (err) { GW.showError(kPlot, err); }
    try {
      const b = await bP;
      await Plots.lines(bPlot, b.curves.map((c, i) => ({ x: c.displacement_m.map((v) => v * 1e6),
        y: c.function_m.map((v) => v * 1e6), name: `h = ${GW.fmt(c.wear_mm, 2)} mm (b = ${GW.fmt(c.half_backlash_m * 1e6, 3)} µm)`,
        color: PALETTE[i % PALETTE.length] })),
      { title: "backlash function f(x)", xlabel: "relative mesh displacement x, µm", ylabel: "f(x), µm", showlegend: true });
    } catch (err) { GW.showError(bPlot, err); }
  }
  staticForm.addEventListener("submit", (e) => { e.preventDefault(); drawStatic(); });

  // --- dynamic runs as jobs -----------------------------------------------------------------
  const bifForm = h("form", { class: "fields", id: "bif-form" },
    h("label", {}, "sweep over", h("select", { name: "over", id: "m-over" },
      h("option", { value: "shaft_hz" }, "pinion shaft frequency, Hz"), h("option", { value: "wear_mm" }, "wear depth, mm"))),
    num("start", "from", 40), num("stop", "to", 80), num("points", "points", 41, { step: "1", min: "2", max: "400" }),
    num("wear_mm", "wear (sweep over speed), mm", 0, { min: "0" }), num("shaft_hz", "shaft frequency (sweep over wear), Hz", 43, { min: "0" }),
    num("torque_nm", "torque, N m", 100, { min: "0" }),
    h("div", { class: "actions" }, h("button", { class: "primary", type: "submit" }, "Run bifurcation")));
  bifForm.elements.over.addEventListener("change", () => {
    const wear = bifForm.elements.over.value === "wear_mm";
    bifForm.elements.start.value = wear ? "0" : "40"; bifForm.elements.stop.value = wear ? "0.4" : "80";
  });
  const bifProgress = GW.progressBar(); bifProgress.hidden = true;
  const bifMsg = h("div"); const bifPlot = h("div", { class: "plot tall", id: "bifurcation" });
  main.append(h("section", { class: "card" }, h("h2", {}, "Bifurcation diagram"), bifForm, bifProgress, bifMsg, bifPlot));

  const ptForm = h("form", { class: "fields", id: "pt-form" }, num("shaft_hz", "pinion shaft frequency, Hz", 45, { min: "0" }),
    num("wear_mm", "wear, mm", 0, { min: "0" }), num("torque_nm", "torque, N m", 100, { min: "0" }),
    h("div", { class: "actions" }, h("button", { class: "primary", type: "submit" }, "Simulate")));
  const ptProgress = GW.progressBar(); ptProgress.hidden = true;
  const ptMsg = h("div"); const ptPlot = h("div", { class: "plot tall", id: "phase" });
  main.append(h("section", { class: "card" }, h("h2", {}, "Phase plane and Poincaré section"), ptForm, ptProgress, ptMsg, ptPlot));

  const values = (form, names) => Object.fromEntries(names.map((n) => [n, Number(form.elements[n].value)]));

  // POST /api/v1/simulations/bifurcations | /responses queue a job; its result is drawn
  async function runJob(path, body, bar, msg) {
    GW.clear(msg); bar.hidden = false; bar.set(0, "queued");
    const created = await GW.api(path, { method: "POST", body });
    const jobId = Shapes.pick(created, "job_id", "id");
    const job = await GW.pollJob(jobId, (p, j) => bar.set(p, `${j.status || "running"} ${Math.round(p * 100)} %`));
    bar.set(1, "done");
    return Shapes.jobResult(job);
  }

  bifForm.addEventListener("submit", async (e) => {
    e.preventDefault();
    const over = bifForm.elements.over.value;
    const v = values(bifForm, ["start", "stop", "points", "wear_mm", "shaft_hz", "torque_nm"]);
    const body = { over, start: v.start, stop: v.stop, points: Math.round(v.points), torque_nm: v.torque_nm };
    if (over === "shaft_hz") body.wear_mm = v.wear_mm; else body.rpm = v.shaft_hz * 60;
    try {
      const r = await runJob("/simulations/bifurcations", body, bifProgress, bifMsg);
      const pts = r.points || [];
      if (!pts.length) { bifMsg.append(GW.note("warn", "The sweep returned no points.")); return; }
      const xs = []; const ys = [];
      for (const p of pts) for (const y of (p.poincare_m || p.poincare || [])) { xs.push(p.value); ys.push(Array.isArray(y) ? y[0] : y); }
      const classes = [...new Set(pts.map((p) => p.motion))].join(", ");
      bifMsg.append(GW.note("info", `${pts.length} points, ${r.periods || "?"} mesh periods each; motion classes: `, h("strong", { id: "bif-classes" }, classes)));
      await Plots.lines(bifPlot, [{ x: xs, y: ys.map((y) => y * 1e6), mode: "markers", size: 2, color: "#102a43" }],
        { title: "bifurcation: Poincaré samples of the relative mesh displacement",
          xlabel: over === "shaft_hz" ? "pinion shaft frequency, Hz" : "wear depth, mm", ylabel: "x at each mesh period, µm" });
    } catch (err) { bifProgress.hidden = true; GW.showError(bifMsg, err); }
  });

  ptForm.addEventListener("submit", async (e) => {
    e.preventDefault();
    const v = values(ptForm, ["shaft_hz", "wear_mm", "torque_nm"]);
    try {
      const r = await runJob("/simulations/responses", { rpm: v.shaft_hz * 60, wear_mm: v.wear_mm, torque_nm: v.torque_nm }, ptProgress, ptMsg);
      const ph = r.phase || {}; const pc = r.poincare || {};
      if (!ph.x) ptMsg.append(GW.note("warn", "The response came back without the trajectory."));
      ptMsg.append(GW.note("info", "motion class: ", h("strong", { id: "pt-motion" }, r.motion || "–")));
      await Plots.lines(ptPlot, [
        { x: (ph.x || []).map((x) => x * 1e6), y: ph.v || [], name: "trajectory", color: "#90a4ae", width: 0.7 },
        { x: (pc.x || []).map((x) => x * 1e6), y: pc.v || [], mode: "markers", name: "Poincaré", color: "#c62828", size: 5 },
      ], { title: "phase plane of the relative mesh displacement", xlabel: "x, µm", ylabel: "dx/dt, m/s", showlegend: true });
    } catch (err) { ptProgress.hidden = true; GW.showError(ptMsg, err); }
  });

  drawStatic();
});
