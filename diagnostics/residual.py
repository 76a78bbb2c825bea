"""The residual between a recording and a model, in a feature space that separates causes.

Features (all in dB, so a ratio of amplitudes is a difference):

``mesh``      amplitude of mesh harmonics h = 1..3 (``mesh_h1``)
``sideband``  sidebands h f_m +- k f_shaft, k = 1..3, of each shaft (``sb_h1_pinion-1``)
``shaft``     shaft lines k f_p (k = 1..5), k f_w (k = 1..3) and mesh sub-harmonics (h - 1/2) f_m
``nonsync``   the strongest lines of the *recording* that are no line the gearbox documents
``envelope``  envelope-spectrum lines (shaft orders, and the recording's strongest non-synchronous
              envelope lines), relative to the RMS of the demodulated band
``band``      energy in 16 logarithmic bands from half the wheel speed to 0.45 fs
``tsa``       TSA (pinion) residual kurtosis and residual-to-TSA energy ratio (Lebold residual);
              with a multi-stage file the same two of every other shaft that carries a gear
              (``tsa_idler_residual_kurtosis``), its gears' mesh orders removed, when the
              record holds :data:`MIN_TSA_REVOLUTIONS` of its turns: a local
              defect of a gear repeats once per turn of *its* shaft, which the pinion's
              average dilutes (a 24-tooth gear on an idler at 1/3 the input speed shows in
              one input revolution of three)

With a multi-stage gearbox file (:class:`diagnostics.train.TrainLines`) the other stages'
mesh harmonics (``s2_mesh_h1``) and their sidebands of every shaft of the stage
(``sb_s2_h1_idler-1``) join the mesh and sideband groups, the other shafts' lines 1..3x the
shaft group (``shaft_output_x1``), the bearings' defect frequencies the envelope group
(``env_input-in_bpfo``); none of these, nor their harmonics, counts as non-synchronous.

A line's level is ``10 log10(A^2 + F^2)``, ``F`` the recording's local noise floor at that line,
so a line the model lacks and the recording does not show either costs nothing, and a line the
model lacks but the recording shows costs its height above the floor.

The scalar error (:data:`METRIC`): the weighted RMS of the feature differences (recording minus
model, dB) after removing the best common gain from the absolute-level groups (the sensor and
transfer gain is not known), every group carrying the same total weight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.fft as sfft

from diagnostics.envelope import default_band
from diagnostics.spectrum import Spectrum, amplitude_spectrum
from diagnostics.train import TrainLines
from diagnostics.tsa import AngleTrack, cubic_at, gear_signals, tsa

GROUPS = ("mesh", "sideband", "shaft", "nonsync", "envelope", "band", "tsa")
# the absolute-level groups share the unknown common (sensor and transfer) gain
ABSOLUTE = ("mesh", "sideband", "shaft", "nonsync", "envelope", "band")
METRIC = ("weighted RMS (dB) of recording-minus-model differences over log-amplitude features: "
          "mesh harmonics, sidebands +-1..3 of each shaft, shaft lines and mesh sub-harmonics, "
          "the recording's non-synchronous lines, envelope-spectrum lines, 16 log band energies "
          "and TSA residual statistics; line levels include the recording's local noise floor; "
          "one common gain (weighted median) removed from the absolute levels; the 7 feature "
          "groups weigh equally")
NOISE_MAX3 = 1.94  # mean of the largest of 3 Rayleigh bins over their median: a line's noise level
N_NONSYNC = 8
N_ENV_NONSYNC = 4
N_BANDS = 16
LINE_PROMINENCE = 10.0  # a non-synchronous line must stand 10x (20 dB) above the local median
MIN_TSA_REVOLUTIONS = 16  # another shaft's average needs >= 8 turns in each half compared:
# fewer leave its asynchronous content above 1/sqrt(8) (-9 dB) of itself


@dataclass(frozen=True)
class FeatureSpace:
    """Which features to measure, fixed from the recording (so model and recording share them)."""

    fs_hz: float
    pinion_hz: float
    wheel_hz: float
    teeth_pinion: int
    names: list[str]
    groups: np.ndarray  # (n,) index into GROUPS
    hz: np.ndarray  # (n,) line frequency, band centre, or NaN
    floor: np.ndarray  # (n,) amplitude floor (lines) or energy floor (bands)
    band_edges: np.ndarray
    env_band: tuple[float, float]
    n_samples: int
    known_hz: tuple[float, ...] = ()  # further documented lines (other shafts, bearings)
    families: tuple[tuple[float, tuple[float, ...]], ...] = ()  # other stages' mesh families
    # other shafts' TSA: (shaft, speed / pinion speed, teeth of the gears it carries)
    tsa_shafts: tuple[tuple[str, float, tuple[int, ...]], ...] = ()

    @property
    def mesh_hz(self) -> float:
        return self.pinion_hz * self.teeth_pinion


@dataclass
class Residual:
    """Recording minus model: the scalar error and its breakdown."""

    error: float
    gain_db: float
    diff_db: np.ndarray
    space: FeatureSpace = field(repr=False)
    measured_db: np.ndarray = field(repr=False, default=None)
    model_db: np.ndarray = field(repr=False, default=None)

    def by_group(self) -> dict[str, float]:
        d = self.centred()
        return {g: float(np.sqrt(np.mean(d[self.space.groups == i] ** 2)))
                for i, g in enumerate(GROUPS) if np.any(self.space.groups == i)}

    def centred(self) -> np.ndarray:
        d = self.diff_db.copy()
        absg = np.isin(self.space.groups, [GROUPS.index(g) for g in ABSOLUTE])
        d[absg] -= self.gain_db
        return d

    def breakdown(self, top: int | None = None) -> list[dict]:
        """Per feature: name, group, Hz, recording dB, model dB, difference (gain removed)."""
        d = self.centred()
        order = np.argsort(-np.abs(d))
        rows = [{"feature": self.space.names[i], "group": GROUPS[self.space.groups[i]],
                 "hz": None if not np.isfinite(self.space.hz[i]) else float(self.space.hz[i]),
                 "recording_db": float(self.measured_db[i]), "model_db": float(self.model_db[i]),
                 "difference_db": float(d[i])} for i in order]
        return rows if top is None else rows[:top]


def _line_amp(spec_amp: np.ndarray, df: float, hz: np.ndarray) -> np.ndarray:
    k = np.rint(hz / df).astype(np.int64)
    k = np.clip(k, 1, spec_amp.size - 2)
    return np.maximum(np.maximum(spec_amp[k - 1], spec_amp[k]), spec_amp[k + 1])


def _local_floor(a: np.ndarray, df: float, hz: np.ndarray, half_bins: int = 60) -> np.ndarray:
    """Median of ``a`` over +-``half_bins`` bins (from bin 1 up) around each line ``hz``."""
    hz = np.asarray(hz, dtype=float)
    k = np.rint(hz / df).astype(np.int64)
    out = np.zeros(hz.size)
    inner = (k - half_bins >= 1) & (k + half_bins + 1 <= a.size)
    if inner.any():  # whole windows: one vectorised median over a strided view
        win = np.lib.stride_tricks.sliding_window_view(a, 2 * half_bins + 1)
        out[inner] = np.median(win[k[inner] - half_bins], axis=1)
    for i in np.nonzero(~inner)[0]:  # windows cut by the ends of the spectrum
        seg = a[max(k[i] - half_bins, 1):k[i] + half_bins + 1]
        out[i] = np.median(seg) if seg.size else 0.0
    return out


def _synchronous(f: float, fp: float, fw: float, tol: float, fm: float | None = None,
                 known: tuple[float, ...] = (),
                 families: tuple[tuple[float, tuple[float, ...]], ...] = ()) -> bool:
    """Whether ``f`` is a line the gear pair's own periodicities make.

    Those are low shaft harmonics ``k f_p`` (k <= 10), ``k f_w`` (k <= 5), their first
    intermodulation ``f_p +- f_w``, and the mesh family with the sidebands of one shaft
    ``h f_m + k f_p``, ``h f_m + k f_w`` (|k| <= 3) or both (``h f_m +- f_p +- f_w``).
    Every combination ``a f_p + b f_w`` is *not* used: for a ratio of 2.5 that is a grid of
    0.2 pinion orders, which hid a third of all bearing-defect orders and speed-fluctuation
    rates from the non-synchronous features.

    ``known`` adds lines of a multi-stage file (other shafts' harmonics, bearing defect
    harmonics), ``families`` the mesh families of its other stages: ``(f_mesh, offsets)``, a
    line within ``tol`` of ``h f_mesh + offset`` (h >= 1) being theirs.
    """
    combos = [k * fp for k in range(1, 11)] + [k * fw for k in range(1, 6)] + [fp + fw, fp - fw]
    if any(abs(f - c) < tol for c in combos) or any(abs(f - c) < tol for c in known):
        return True
    for fmx, offs in families:
        hx = max(1, int(round(f / fmx)))
        if any(abs(f - h * fmx - o) < tol for h in (hx - 1, hx, hx + 1) if h >= 1 for o in offs):
            return True
    if fm is None or fm <= 0:
        return False
    offs = [k * fp for k in range(-3, 4)] + [k * fw for k in range(-3, 4) if k] \
        + [a * fp + b * fw for a in (-1, 1) for b in (-1, 1)]
    h0 = max(1, int(round(f / fm)))
    return any(abs(f - h * fm - o) < tol for h in (h0 - 1, h0, h0 + 1) if h >= 1 for o in offs)


def _nonsync_peaks(a: np.ndarray, df: float, fp: float, fw: float, lo: float, hi: float,
                   count: int, fm: float | None = None, known: tuple[float, ...] = (),
                   families: tuple = ()) -> list[float]:
    k0, k1 = max(int(lo / df), 4), min(int(hi / df), a.size - 5)
    if k1 <= k0:
        return []
    seg = a[k0:k1]
    loc = (seg >= np.roll(seg, 1)) & (seg >= np.roll(seg, -1)) & (seg >= np.roll(seg, 2)) \
        & (seg >= np.roll(seg, -2))
    idx = np.nonzero(loc)[0] + k0
    med = _local_floor(a, df, idx * df)
    idx = idx[a[idx] > LINE_PROMINENCE * med]
    idx = idx[np.argsort(-a[idx])]
    tol = 3 * df
    out: list[float] = []
    for k in idx:
        f = k * df
        if not _synchronous(f, fp, fw, tol, fm, known, families) \
                and all(abs(f - g) > 4 * df for g in out):
            out.append(f)
        if len(out) >= count:
            break
    return out


def _envelope(x: np.ndarray, fs: float, band: tuple[float, float]) -> tuple[np.ndarray, float]:
    n = x.size
    xf = sfft.rfft(x - x.mean())
    f = np.arange(xf.size) * (fs / n)
    xf[(f < band[0]) | (f > band[1])] = 0.0
    full = np.zeros(n, dtype=complex)
    full[:xf.size] = xf
    full[1:xf.size] *= 2.0
    env = np.abs(sfft.ifft(full))
    return amplitude_spectrum(env, fs).amplitude, float(np.sqrt(np.mean(env**2)) + 1e-30)


@dataclass
class _Lines:
    """The line features chosen so far: names, groups and frequencies (Hz), in order."""

    nyq: float  # highest frequency measured, Hz
    df: float  # spectral resolution, Hz
    merge: bool  # a multi-stage file: coinciding lines of two stages are measured once
    names: list[str] = field(default_factory=list)
    groups: list[int] = field(default_factory=list)
    hz: list[float] = field(default_factory=list)

    def add(self, name: str, group: str, f: float) -> None:
        """Add line ``name`` of ``group`` at ``f`` Hz when it lies below ``nyq``."""
        # a line of another stage that coincides with one already measured (stage-1 mesh =
        # 2 x stage-2 mesh on the PHM09 rig) is measured once, not counted twice
        if self.merge:
            same = [i for i, g in enumerate(self.hz) if abs(f - g) < 1.5 * self.df]
            if same:
                i = same[0]
                if self.names[i].startswith("sub_"):  # a documented mesh, not a sub-harmonic
                    self.names[i], self.groups[i] = name, GROUPS.index(group)
                return
        if 0 < f < self.nyq:
            self.names.append(name)
            self.groups.append(GROUPS.index(group))
            self.hz.append(f)


def _add_mesh_lines(ls: _Lines, fm: float, fp: float, fw: float) -> None:
    """Stage 0's mesh harmonics, their shaft sidebands and the half-mesh sub-harmonics."""
    for h in (1, 2, 3):
        ls.add(f"mesh_h{h}", "mesh", h * fm)
        for shaft, fs_ in (("pinion", fp), ("wheel", fw)):
            for k in (1, 2, 3):
                ls.add(f"sb_h{h}_{shaft}-{k}", "sideband", h * fm - k * fs_)
                ls.add(f"sb_h{h}_{shaft}+{k}", "sideband", h * fm + k * fs_)
        ls.add(f"sub_h{h - 0.5:g}", "shaft", (h - 0.5) * fm)


def _add_train_lines(ls: _Lines, lines: TrainLines, fp: float) -> None:
    """The other stages' mesh harmonics and sidebands, and the other shafts' harmonics."""
    for i, s in enumerate(lines.stages[1:], start=2):
        fmx = s.mesh_order * fp
        for h in (1, 2, 3):
            ls.add(f"s{i}_mesh_h{h}", "mesh", h * fmx)
            for shaft in (s.pinion_shaft, s.wheel_shaft):
                for k in (1, 2, 3):
                    fsx = lines.shafts[shaft] * fp
                    ls.add(f"sb_s{i}_h{h}_{shaft}-{k}", "sideband", h * fmx - k * fsx)
                    ls.add(f"sb_s{i}_h{h}_{shaft}+{k}", "sideband", h * fmx + k * fsx)
    for shaft, fsx in lines.other_shafts_hz(fp).items():
        for k in (1, 2, 3):
            ls.add(f"shaft_{shaft}_x{k}", "shaft", k * fsx)


def _envelope_lines(ea: np.ndarray, df: float, fp: float, fw: float, fm: float, nyq: float,
                    lines: TrainLines | None, known: tuple[float, ...], families: tuple
                    ) -> tuple[list[str], list[float]]:
    """Names and frequencies (Hz) of the envelope features: shaft orders, a train's bearing
    lines and the envelope spectrum ``ea``'s strongest non-synchronous lines."""
    env_hz = [k * fp for k in (1, 2, 3)] + [fw]
    env_names = ["env_pinion_x1", "env_pinion_x2", "env_pinion_x3", "env_wheel_x1"]
    if known or families:
        for nm, o in lines.bearings.items():
            if 0 < o * fp < min(20 * fp, nyq):
                env_hz.append(o * fp)
                env_names.append(f"env_{nm}")
    for f in _nonsync_peaks(ea, df, fp, fw, 0.5 * fw, min(20 * fp, nyq), N_ENV_NONSYNC,
                            fm, known, families):
        env_hz.append(f)
        env_names.append(f"env_{f:.1f}Hz")
    return env_names, env_hz


def _add_bands(ls: _Lines, floor: list[float], spec: Spectrum, fw: float, nyq: float
               ) -> np.ndarray:
    """The ``N_BANDS`` log-spaced band energies with their noise floors; the band edges, Hz."""
    edges = np.geomspace(max(0.5 * fw, 2 * spec.df), nyq, N_BANDS + 1)
    a2 = spec.amplitude**2
    for i in range(N_BANDS):
        sel = (spec.hz >= edges[i]) & (spec.hz < edges[i + 1])
        ls.names.append(f"band_{edges[i]:.0f}-{edges[i + 1]:.0f}Hz")
        ls.groups.append(GROUPS.index("band"))
        ls.hz.append(math.sqrt(edges[i] * edges[i + 1]))
        floor.append(float(np.median(a2[sel])) / math.log(2.0) * int(sel.sum()) + 1e-30
                     if sel.any() else 1e-30)  # chi^2_2 median = ln 2 x mean
    return edges


def design(x: np.ndarray, fs_hz: float, *, pinion_hz: float, teeth_pinion: int,
           teeth_wheel: int, lines: TrainLines | None = None) -> FeatureSpace:
    """Choose the features from the recording ``x`` (shape (n,), m/s^2) at a known speed.

    ``lines`` (optional): the whole train of a multi-stage gearbox file, see the module doc;
    ``pinion_hz`` is then the speed of its stage 0's pinion shaft."""
    x = np.asarray(x, dtype=float)
    n = x.size
    fp, fw = pinion_hz, pinion_hz * teeth_pinion / teeth_wheel
    fm = fp * teeth_pinion
    known: tuple[float, ...] = ()
    families: tuple = ()
    if lines is not None and lines.multi:
        known = tuple(lines.known_lines_hz(fp))
        families = tuple((f, tuple(o)) for f, o in lines.families_hz(fp))
    nyq = 0.45 * fs_hz
    spec = amplitude_spectrum(x, fs_hz)
    ls = _Lines(nyq=nyq, df=spec.df, merge=bool(known or families))
    _add_mesh_lines(ls, fm, fp, fw)
    if known or families:
        _add_train_lines(ls, lines, fp)
    for k in range(1, 6):
        ls.add(f"pinion_x{k}", "shaft", k * fp)
    for k in range(1, 4):
        ls.add(f"wheel_x{k}", "shaft", k * fw)
    for f in _nonsync_peaks(spec.amplitude, spec.df, fp, fw, 0.5 * fw, nyq, N_NONSYNC, fm,
                            known, families):
        ls.add(f"nonsync_{f:.1f}Hz", "nonsync", f)
    names, groups, hz = ls.names, ls.groups, ls.hz
    line_hz = np.array(hz)
    floor = list(NOISE_MAX3 * _local_floor(spec.amplitude, spec.df, line_hz))
    band = default_band(fs_hz, fm)
    ea, _ = _envelope(x, fs_hz, band)
    env_names, env_hz = _envelope_lines(ea, spec.df, fp, fw, fm, nyq, lines, known, families)
    env_hz_a = np.array(env_hz)
    erms = 1.0  # absolute envelope levels (they share the common gain)
    env_floor = NOISE_MAX3 * _local_floor(ea, spec.df, env_hz_a)
    for nm, f, fl in zip(env_names, env_hz_a, env_floor, strict=True):
        names.append(nm)
        groups.append(GROUPS.index("envelope"))
        hz.append(f)
        floor.append(fl / erms)
    edges = _add_bands(ls, floor, spec, fw, nyq)
    noise_var = _tsa(x, fs_hz, fp, teeth_pinion)[2]
    for nm in ("tsa_residual_kurtosis", "tsa_residual_energy"):
        names.append(nm)
        groups.append(GROUPS.index("tsa"))
        hz.append(float("nan"))
        floor.append(noise_var)
    tsa_shafts = tuple(t for t in (_tsa_shafts(lines) if (known or families) else ())
                       if n / fs_hz * fp * t[1] >= MIN_TSA_REVOLUTIONS)
    for shaft, order, teeth in tsa_shafts:
        nv = _tsa(x, fs_hz, fp * order, teeth)[2]
        for what in ("residual_kurtosis", "residual_energy"):
            names.append(f"tsa_{shaft}_{what}")
            groups.append(GROUPS.index("tsa"))
            hz.append(float("nan"))
            floor.append(nv)
    return FeatureSpace(fs_hz=float(fs_hz), pinion_hz=float(fp), wheel_hz=float(fw),
                        teeth_pinion=int(teeth_pinion), names=names,
                        groups=np.array(groups), hz=np.array(hz), floor=np.array(floor),
                        band_edges=edges, env_band=band, n_samples=n, known_hz=known,
                        families=families, tsa_shafts=tsa_shafts)


def _tsa_shafts(lines: TrainLines) -> tuple[tuple[str, float, tuple[int, ...]], ...]:
    """Every shaft but the reference pinion's that carries a gear: (name, speed / pinion
    speed, teeth of its gears), in the layout's stage order."""
    teeth: dict[str, list[int]] = {}
    for s in lines.stages:
        teeth.setdefault(s.pinion_shaft, []).append(s.teeth_pinion)
        teeth.setdefault(s.wheel_shaft, []).append(s.teeth_wheel)
    return tuple((k, float(lines.shafts[k]), tuple(v)) for k, v in teeth.items()
                 if k != lines.reference_shaft)


def with_predicted_lines(space: FeatureSpace, recording: np.ndarray,
                         models: list[np.ndarray]) -> FeatureSpace:
    """``space`` plus the non-synchronous lines the *models* predict and it lacks.

    :func:`design` takes its non-synchronous spectrum and envelope lines from the recording
    alone, so a model is not charged for a line it predicts where the recording shows only its
    noise floor (an inner-race defect's sidebands ``k f_d +- f_p`` against an outer-race
    recording). Comparing explanations in this space charges it: every model's strongest
    non-synchronous lines (:data:`N_NONSYNC` in the spectrum, :data:`N_ENV_NONSYNC` in the
    envelope, chosen as :func:`design` chooses them) join the space, with the *recording's*
    local noise floor as their floor, so a predicted line the recording lacks costs its height
    above that floor.

    Parameters
    ----------
    space : FeatureSpace   designed on ``recording``
    recording : ndarray, shape (space.n_samples,)   the recording, m/s^2
    models : list of ndarray, shape (space.n_samples,)   model signals, m/s^2

    Returns
    -------
    FeatureSpace   the same features first (same order), the added lines after them
    """
    x = np.asarray(recording, dtype=float)
    fs, fp, fw, fm = space.fs_hz, space.pinion_hz, space.wheel_hz, space.mesh_hz
    nyq = 0.45 * fs
    spec = amplitude_spectrum(x, fs)
    env, _ = _envelope(x, fs, space.env_band)
    df = spec.df
    names, groups, hz = list(space.names), list(space.groups), list(space.hz)
    floor = list(space.floor)
    for grp, lo, hi, count, prefix in (
            ("nonsync", 0.5 * fw, nyq, N_NONSYNC, "nonsync"),
            ("envelope", 0.5 * fw, min(20 * fp, nyq), N_ENV_NONSYNC, "env")):
        g = GROUPS.index(grp)
        ref = spec.amplitude if grp == "nonsync" else env
        for m in models:
            m = np.asarray(m, dtype=float)
            a = amplitude_spectrum(m, fs).amplitude if grp == "nonsync" else \
                _envelope(m, fs, space.env_band)[0]
            for f in _nonsync_peaks(a, df, fp, fw, lo, hi, count, fm, space.known_hz,
                                    space.families):
                taken = [h for h, gi in zip(hz, groups, strict=True) if gi == g]
                if all(abs(f - h) > 4 * df for h in taken):
                    names.append(f"{prefix}_{f:.1f}Hz")
                    groups.append(g)
                    hz.append(f)
                    floor.append(float(NOISE_MAX3 * _local_floor(ref, df, np.array([f]))[0]))
    return replace(space, names=names, groups=np.array(groups), hz=np.array(hz),
                   floor=np.array(floor))


def features(x: np.ndarray, space: FeatureSpace) -> np.ndarray:
    """Feature values (dB) of signal ``x`` in ``space``; shape (len(space.names),)."""
    x = np.asarray(x, dtype=float)
    fs = space.fs_hz
    spec = amplitude_spectrum(x, fs)
    out = np.empty(len(space.names))
    g = space.groups
    # spectral lines (floor rescaled when x is shorter than the design record)
    sel = np.isin(g, [GROUPS.index(n) for n in ("mesh", "sideband", "shaft", "nonsync")])
    a = _line_amp(spec.amplitude, spec.df, space.hz[sel])
    fl = space.floor[sel] * math.sqrt(space.n_samples / x.size)
    out[sel] = 10 * np.log10(a**2 + fl**2 + 1e-300)
    sel = g == GROUPS.index("envelope")
    ea, _ = _envelope(x, fs, space.env_band)
    a = _line_amp(ea, spec.df, space.hz[sel])
    fl = space.floor[sel] * math.sqrt(space.n_samples / x.size)
    out[sel] = 10 * np.log10(a**2 + fl**2 + 1e-300)
    sel = np.nonzero(g == GROUPS.index("band"))[0]
    a2 = spec.amplitude**2
    idx = np.searchsorted(space.band_edges, spec.hz, side="right") - 1
    valid = (spec.hz >= space.band_edges[0]) & (spec.hz < space.band_edges[-1])
    energy = np.bincount(np.clip(idx[valid], 0, N_BANDS - 1), weights=a2[valid],
                         minlength=N_BANDS)
    out[sel] = 10 * np.log10(energy + space.floor[sel])
    sel = np.nonzero(g == GROUPS.index("tsa"))[0]
    shafts = [(space.pinion_hz, space.teeth_pinion)] + [
        (space.pinion_hz * order, teeth) for _s, order, teeth in space.tsa_shafts]
    for j, (f_shaft, teeth) in enumerate(shafts):
        k_sel, e_sel = sel[2 * j], sel[2 * j + 1]
        rc, tot, _ = _tsa(x, fs, f_shaft, teeth)
        s2 = space.floor[k_sel] * space.n_samples / x.size  # recording's noise left in it
        m2 = float(np.mean(rc**2))
        m4 = float(np.mean(rc**4))
        kurt = (m4 + 6 * m2 * s2 + 3 * s2 * s2) / (m2 + s2) ** 2  # residual + Gaussian floor
        out[k_sel] = 10 * math.log10(max(kurt, 1e-6))
        out[e_sel] = 10 * math.log10((m2 + s2) / (tot + s2))
    return out


def _tsa(x: np.ndarray, fs: float, fp: float, teeth: int | tuple[int, ...]
         ) -> tuple[np.ndarray, float, float]:
    """TSA (constant speed) over revolutions of a shaft at ``fp`` Hz: its residual (mean
    removed; the mesh orders of every gear of ``teeth`` and shaft orders 1-3 removed), TSA
    energy, and the noise variance left in the average (variance about the average over
    revolutions / revolutions)."""
    t = np.arange(x.size) / fs
    track = AngleTrack(t_s=t, rev=fp * t, pinion_hz=fp, tracked=False)
    avg = tsa(x, fs, track)
    if isinstance(teeth, int):
        res = gear_signals(avg, teeth)["residual"]
    else:
        res = _residual_of(avg.signal, teeth)
    npr = avg.signal.size
    theta = np.arange(avg.revolutions * npr) / npr
    y = cubic_at(x, theta / fp * fs).reshape(avg.revolutions, npr)
    noise = float(np.mean((y - avg.signal) ** 2)) / max(avg.revolutions, 1)
    tot = float(np.mean((avg.signal - avg.signal.mean()) ** 2))
    return res - res.mean(), tot, noise


def _residual_of(y: np.ndarray, teeth: tuple[int, ...]) -> np.ndarray:
    """The Lebold residual of a shaft's average ``y`` carrying gears of ``teeth``: ``y``
    without its mean, the mesh orders of each gear and shaft orders 1-3
    (:func:`diagnostics.tsa.gear_signals` for several gears on one shaft)."""
    spec = sfft.rfft(y)
    orders = np.arange(spec.size)
    drop = (orders <= 3) | np.any([(orders % z == 0) for z in teeth], axis=0)
    return sfft.irfft(np.where(drop, 0, spec), n=y.size)


def weights(space: FeatureSpace) -> np.ndarray:
    """Every present group carries total weight 1."""
    w = np.zeros(len(space.names))
    for i in range(len(GROUPS)):
        sel = space.groups == i
        if sel.any():
            w[sel] = 1.0 / sel.sum()
    return w


def _weighted_median(v: np.ndarray, w: np.ndarray) -> float:
    """Weighted median: the common gain, robust to the few lines an effect moves."""
    o = np.argsort(v)
    c = np.cumsum(w[o])
    return float(v[o][np.searchsorted(c, 0.5 * c[-1])])


def compare(measured_db: np.ndarray, model_db: np.ndarray, space: FeatureSpace) -> Residual:
    """Residual of the model's features against the recording's (see :data:`METRIC`)."""
    d = np.asarray(measured_db) - np.asarray(model_db)
    w = weights(space)
    absg = np.isin(space.groups, [GROUPS.index(g) for g in ABSOLUTE])
    gain = _weighted_median(d[absg], w[absg]) if absg.any() else 0.0
    dc = d.copy()
    dc[absg] -= gain
    err = float(np.sqrt(np.sum(w * dc**2) / np.sum(w)))
    return Residual(error=err, gain_db=gain, diff_db=d, space=space, measured_db=measured_db,
                    model_db=model_db)


def residual(recording: np.ndarray, model: np.ndarray, fs_hz: float, *, pinion_hz: float,
             teeth_pinion: int, teeth_wheel: int, lines: TrainLines | None = None) -> Residual:
    """One-call residual: features designed on ``recording``, model compared in them."""
    space = design(recording, fs_hz, pinion_hz=pinion_hz, teeth_pinion=teeth_pinion,
                   teeth_wheel=teeth_wheel, lines=lines)
    return compare(features(recording, space), features(model, space), space)
