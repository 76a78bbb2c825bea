// Recording: waveform, spectrum with mesh harmonics and shaft sidebands, zooms around 1x and 2x
// mesh (seed paper Fig. 14), spectrogram, envelope spectrum, TSA, phase plane and Poincaré section.
"use strict";

document.addEventListener("DOMContentLoaded", async () => {
  const { h } = GW;
  const main = GW.frame("Recording");
  const id = GW.param("id");
  if (!id) {
    main.append(GW.note("info", "Open a recording from the ", h("a", { href: "/fleet.html" }, "fleet"),
      " or ", h("a", { href: "/" }, "upload one"), "."));
    return;
  }
  const head = h("div", { id: "head" });
  const plot = (pid, cls = "plot") => h("div", { class: cls, id: pid });
  const P = {
    spectrum: plot("spectrum", "plot tall"), zoom1: plot("zoom1"), zoom2: plot("zoom2"), wave: plot("waveform"),
    sgram: plot("spectrogram"), env: plot("envelope"), tsa: plot("tsa"), phase: plot("phase"),
  };
  main.append(head,
    h("h2", {}, "Amplitude spectrum"), P.spectrum,
    h("div", { class: "grid" }, P.zoom1, P.zoom2),
    h("h2", {}, "Time signal and its transforms"),
    h("div", { class: "grid" }, P.wave, P.sgram, P.env, P.tsa, P.phase));

  // every request goes out at once (the service computes the spectrum and the transforms
  // while the browser draws what came first); each is awaited where it is drawn
  const rid = encodeURIComponent(id);
  const pending = (p) => { p.catch(() => {}); return p; };  // awaited below, maybe not at all
  const recP = GW.api(`/recordings/${rid}`);
  const specP = pending(GW.api(`/recordings/${rid}/spectrum`));
  const anP = pending(GW.api(`/recordings/${rid}/analysis`));
  let rec;
  try {
    rec = Shapes.recording(await recP);
  } catch (err) { GW.showError(head, err); return; }
  const d = rec.diagnosis;
  // the card waits for the asset's normal ranges (more requests): the plots do not wait for it
  (async () => {
    const normal = await Cards.normalRange(rec.asset);
    head.append(
      h("p", { class: "muted" }, "file ", h("strong", { "data-testid": "filename" }, rec.filename ?? "–"),
        " · asset ", h("strong", { "data-testid": "asset" }, rec.asset ?? "–"),
        rec.rpm ? ` · ${GW.fmt(rec.rpm, 5)} r/min` : "", rec.torque_nm ? ` · ${GW.fmt(rec.torque_nm, 4)} N m` : "",
        rec.created ? ` · recorded ${GW.fmtDate(rec.created)}` : ""),
      Cards.diagnosis(d, rec.warnings, normal),
      h("div", { class: "actions" },
        h("button", { type: "button", id: "report-pdf", onclick: (e) => GW.download(`/recordings/${encodeURIComponent(id)}/report.pdf`,
          `gearwatch-recording-${id}.pdf`).catch((err) => e.target.after(GW.note("error", err.message))) }, "Download the PDF report"),
        h("a", { href: `/context.html?id=${encodeURIComponent(id)}` }, "Diagnosis in context"),
        h("a", { href: `/calibration.html?id=${encodeURIComponent(id)}` }, "Calibrate on this recording")));
  })().catch((err) => GW.showError(head, err));

  const mesh = d.mesh_hz;
  const sidebands = (d.features || {}).sidebands || [];
  // two chains, each drawing as soon as its data is in (plotly's newPlot ends asynchronously:
  // the plots of one chain are started together, not one after another's promise)
  const spectra = (async () => {
    try {
      const spec = Shapes.spectrum(await specP);
      const m = spec.meshHz || mesh;
      const top = m ? Math.min(spec.freq[spec.freq.length - 1], 3.4 * m) : null;
      const drawn = [Plots.spectrum(P.spectrum, spec, m, { xmax: top, sidebands, unit: spec.unit })];
      if (m) {
        // wide enough for the sideband families the server located around 1x mesh (+ a margin)
        const offs = spec.sidebands.filter((x) => x.harmonic === 1)
          .map((x) => Math.abs(Number(x.predicted_hz ?? x.hz) - m)).filter(Number.isFinite);
        const fw = offs.length ? 1.3 * Math.max(...offs) : 0.1 * m;
        drawn.push(Plots.spectrum(P.zoom1, spec, m, { xmin: m - fw, xmax: m + fw, title: "zoom around 1× mesh", sidebands,
          labelSidebands: true, unit: spec.unit, legend: false }));
        drawn.push(Plots.spectrum(P.zoom2, spec, m, { xmin: 2 * m - fw, xmax: 2 * m + fw, title: "zoom around 2× mesh",
          sidebands, labelSidebands: true, unit: spec.unit, legend: false }));
      }
      await Promise.all(drawn);
    } catch (err) { GW.showError(P.spectrum, err); }
  })();

  const transforms = (async () => {
    let an;
    try {
      an = await anP;
    } catch (err) {
      for (const k of ["wave", "sgram", "env", "tsa", "phase"]) GW.showError(P[k], err);
      return;
    }
    const w = an.waveform;
    const s = an.spectrogram;
    const e = an.envelope;
    const t = an.tsa;
    const ph = an.phase;
    await Promise.all([
      Plots.lines(P.wave, [{ x: w.time_s, y: w.accel, color: "#37474f", width: 0.8 }],
        { title: `time waveform (first ${GW.fmt(w.time_s[w.time_s.length - 1], 2)} s)`, xlabel: "time, s", ylabel: "acceleration, m/s²" }),
      Plots.heatmap(P.sgram, { x: s.time_s, y: s.freq_hz, z: s.level_db, title: "spectrogram",
        xlabel: "time, s", ylabel: "frequency, Hz", zlabel: "dB" }),
      Plots.lines(P.env, [{ x: e.freq_hz, y: e.amplitude, color: "#6a1b9a" }],
        { title: `envelope spectrum (band ${GW.fmt(e.band_hz[0], 4)}–${GW.fmt(e.band_hz[1], 4)} Hz)`,
          xlabel: "frequency, Hz", ylabel: "envelope amplitude, m/s²",
          shapes: [1, 2, 3].flatMap((k) => ["pinion", "wheel"].map((sh) => ({ type: "line", xref: "x", yref: "paper",
            x0: k * an.shaft_hz[sh], x1: k * an.shaft_hz[sh], y0: 0, y1: 1,
            line: { dash: "dot", width: 1, color: sh === "pinion" ? "#1565c0" : "#2e7d32" } }))) }),
      Plots.lines(P.tsa, [
        { x: t.pinion.angle_deg, y: t.pinion.signal, name: "over pinion revolutions", color: "#1565c0" },
        { x: t.wheel.angle_deg, y: t.wheel.signal, name: "over wheel revolutions", color: "#2e7d32" },
      ], { title: "time-synchronous average", xlabel: "shaft angle, deg", ylabel: "m/s²", showlegend: true }),
      Plots.lines(P.phase, [
        { x: ph.velocity, y: ph.accel, name: "phase plane", color: "#90a4ae", width: 0.6 },
        { x: ph.poincare_velocity, y: ph.poincare_accel, name: "Poincaré (once per mesh)", mode: "markers",
          color: "#c62828", size: 4 },
      ], { title: `phase plane and Poincaré section (motion: ${an.motion || d.motion || "–"})`,
        xlabel: "velocity, m/s", ylabel: "acceleration, m/s²", showlegend: true }),
    ]);
  })();

  await Promise.all([spectra, transforms]);
  main.dataset.plots = "drawn";  // every plot of the page is drawn (the page-load bench waits for it)
});
