"""Reference-signature library: the simulated feature vectors of one gearbox over a grid.

For each point of a grid of wear depth x pinion shaft speed x torque, the simulation worker
(:func:`compute_signature`, a pure function of its :class:`SignatureJob`) runs the 6-DOF model of
the seed paper (``simulator.dynamics.simulate``: Eq. (1)-(3) with the worn mesh stiffness of
Eq. (20)-(21) and the widened backlash of Eq. (22)-(24)), adds sensor noise at a stated SNR to
the simulated pinion-housing acceleration and computes the features with the very code that
diagnoses measured recordings (``diagnostics.features.compute_features``). It repeats this for
a few *realisations* - a fresh noise draw, a fresh initial-condition seed, and small random
perturbations of the parameters the reference gearbox does not know well (mesh damping,
static transmission error, bearing stiffness) - so every signature carries its spread.

The :class:`Library` gathers the signatures into arrays ``(n_wear, n_speed, n_torque, ...)``
for the matcher (:mod:`diagnostics.matching`) and serialises them (``to_dict``/``from_dict``).
It is keyed by :func:`library_key`: the gearbox's model hash (parameters and calibrated effects)
with a code version (sources of ``simulator/`` and the feature code) and the signature settings,
so a library is rebuilt exactly when something that shapes it changes.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from diagnostics.executor import Executor, ProgressCallback, SerialExecutor
from diagnostics.jsonsafe import json_safe
from simulator.params import Gearbox

# Schema of a stored signature; bump when the content of a Signature changes meaning.
SIGNATURE_SCHEMA = 1

# The scalar features of ``diagnose --json`` (docs/interfaces.md) used for matching.
# plus the amplitudes of the first three mesh harmonics (``FeatureSet.harmonics``), the features
# the worn mesh stiffness of Eq. (20)-(21) moves most directly.
MATCH_FEATURES: tuple[str, ...] = (
    "rms", "kurtosis", "peak_to_peak", "crest_factor", "sideband_index",
    "sideband_level_factor", "fm0", "fm4", "na4", "m6a", "m8a", "er",
    "mesh_h1", "mesh_h2", "mesh_h3",
)
# Features proportional to the acceleration's amplitude: they carry the transfer-path gain and
# are taken relative to an asset's healthy baseline when one is known.
AMPLITUDE_FEATURES: frozenset[str] = frozenset({"rms", "peak_to_peak", "mesh_h1", "mesh_h2",
                                                "mesh_h3"})


@dataclass(frozen=True)
class LibraryGrid:
    """The grid of operating points and wear depths of a library.

    Attributes
    ----------
    wear_mm : tuple of float, shape (n_wear,)
        Uniform wear depth h, mm (seed Section 2.6), increasing.
    shaft_hz : tuple of float, shape (n_speed,)
        Pinion shaft speed, Hz, increasing.
    torque_nm : tuple of float, shape (n_torque,)
        Torque on the pinion, N m, increasing.
    """

    wear_mm: tuple[float, ...]
    shaft_hz: tuple[float, ...]
    torque_nm: tuple[float, ...]

    def __post_init__(self) -> None:
        for name, low in (("wear_mm", 0.0), ("shaft_hz", 1e-9), ("torque_nm", 1e-9)):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) < 1 or not all(math.isfinite(x) for x in v):
                raise ValueError(f"`{name}` must be a non-empty list of finite numbers, got {v!r}")
            if min(v) < low:
                raise ValueError(f"`{name}` values must be >= {low:g}, got {min(v)!r}")
            if any(b <= a for a, b in zip(v, v[1:], strict=False)):
                raise ValueError(f"`{name}` must be strictly increasing, got {v!r}")
            object.__setattr__(self, name, v)

    @property
    def shape(self) -> tuple[int, int, int]:
        return (len(self.wear_mm), len(self.shaft_hz), len(self.torque_nm))

    @property
    def rpm(self) -> tuple[float, ...]:
        return tuple(60.0 * f for f in self.shaft_hz)

    def points(self) -> list[tuple[int, int, int]]:
        """Every ``(i_wear, i_speed, i_torque)`` index, wear varying slowest."""
        nw, ns, nt = self.shape
        return [(i, j, k) for i in range(nw) for j in range(ns) for k in range(nt)]

    def to_dict(self) -> dict[str, list[float]]:
        return {"wear_mm": list(self.wear_mm), "shaft_hz": list(self.shaft_hz),
                "torque_nm": list(self.torque_nm)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Sequence[float]]) -> LibraryGrid:
        return cls(tuple(d["wear_mm"]), tuple(d["shaft_hz"]), tuple(d["torque_nm"]))


def default_grid(gearbox: Gearbox, *, n_wear: int = 9, n_speed: int = 5,
                 n_torque: int = 3) -> LibraryGrid:
    """The default grid over the gearbox's service envelope.

    Wear evenly over ``operation.wear_depth_range_mm`` (0..0.4 mm: 0.05 mm steps for 9 levels),
    speed evenly over ``operation.shaft_speed_range_hz`` (40..80 Hz: 10 Hz steps), torque
    geometrically over ``operation.service_torque_range_nm`` (100, 548, 3000 N m): the response
    changes fastest at light load, where backlash and contact loss dominate.
    """
    for name, n in (("n_wear", n_wear), ("n_speed", n_speed), ("n_torque", n_torque)):
        if not isinstance(n, int) or n < 2:
            raise ValueError(f"`{name}` must be an integer >= 2, got {n!r}")
    op = gearbox.operation
    wear = np.linspace(*op.wear_depth_range_mm, n_wear)
    speed = np.linspace(*op.shaft_speed_range_hz, n_speed)
    torque = np.geomspace(*op.service_torque_range_nm, n_torque)
    return LibraryGrid(tuple(np.round(wear, 6)), tuple(np.round(speed, 6)),
                       tuple(np.round(torque, 3)))


@dataclass(frozen=True)
class SignatureSettings:
    """How one signature is simulated.

    Attributes
    ----------
    seconds : float
        Least simulated duration kept after the transient, s; it is lengthened to
        ``wheel_revolutions`` of the wheel (the feature code's TSA needs them).
    wheel_revolutions : float
        Wheel revolutions each realisation covers at least.
    fs_hz : float or None
        Sampling rate, Hz; ``None``: the gearbox's ``measurement.sampling_rate_hz``.
    snr_db : float
        Sensor noise added to the simulated acceleration: white Gaussian noise of RMS
        ``rms(signal) / 10**(snr_db/20)``.
    realisations : int
        Realisations per grid point (noise draw, initial-condition seed, parameter perturbation);
        their spread is the signature's spread. Two by default: the matcher pools the spread
        over the wear levels of a node (``diagnostics.matching._trend_and_spread``: 2 x 9
        samples about a cubic trend), so a third realisation buys little precision for a
        third more build time.
    perturbation : float
        Relative half-range of the uniform parameter perturbations of realisations 1..n-1
        (realisation 0 is the nominal gearbox).
    seed : int
        Base seed; each grid point and realisation derives its own from it.
    """

    seconds: float = 0.25
    wheel_revolutions: float = 22.0
    fs_hz: float | None = None
    snr_db: float = 20.0
    realisations: int = 2
    perturbation: float = 0.05
    seed: int = 20240501

    def __post_init__(self) -> None:
        if not (math.isfinite(self.seconds) and 0.01 <= self.seconds <= 60):
            raise ValueError(f"`seconds` must lie in [0.01, 60], got {self.seconds!r}")
        if self.fs_hz is not None and not (math.isfinite(self.fs_hz) and self.fs_hz > 0):
            raise ValueError(f"`fs_hz` must be positive, got {self.fs_hz!r}")
        if not math.isfinite(self.snr_db):
            raise ValueError(f"`snr_db` must be finite, got {self.snr_db!r}")
        if not isinstance(self.realisations, int) or not 2 <= self.realisations <= 64:
            raise ValueError(f"`realisations` must be an integer in [2, 64], got "
                             f"{self.realisations!r}")
        if not 0 <= self.perturbation < 0.5:
            raise ValueError(f"`perturbation` must lie in [0, 0.5), got {self.perturbation!r}")


# Parameters perturbed between realisations: the values the gearbox file marks "not in the paper"
# whose uncertainty shapes the response (damping, static TE, bearing stiffness).
PERTURBED_PARAMETERS: tuple[str, ...] = (
    "supports.mesh_damping_ratio",
    "supports.bearing_damping_ratio",
    "supports.bearing_stiffness_transverse_n_m",
    "mesh.static_te_mesh_harmonic_1_um",
    "mesh.static_te_mesh_harmonic_2_um",
)


@dataclass(frozen=True)
class SignatureJob:
    """One grid point to simulate: everything the worker needs, picklable."""

    gearbox: Gearbox
    wear_mm: float
    rpm: float
    torque_nm: float
    settings: SignatureSettings
    index: tuple[int, int, int] = (0, 0, 0)


@dataclass
class Signature:
    """The simulated signature of one grid point.

    Attributes
    ----------
    wear_mm, rpm, torque_nm : float
        The grid point.
    samples : dict of str to list of float
        Each matching feature over the realisations, shape (realisations,).
    features : dict
        The full ``FeatureSet.to_dict()`` of realisation 0 (sidebands, spectrum summary: plots).
    motion : str
        Motion class of realisation 0 (period-1, period-2, ...).
    elapsed_s : float
        Wall time the worker spent.
    """

    wear_mm: float
    rpm: float
    torque_nm: float
    samples: dict[str, list[float]]
    features: dict[str, Any] = field(default_factory=dict)
    motion: str = "unknown"
    elapsed_s: float = 0.0
    index: tuple[int, int, int] = (0, 0, 0)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["index"] = list(self.index)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Signature:
        kw = dict(d)
        kw["index"] = tuple(kw.get("index", (0, 0, 0)))
        return cls(**kw)


def _realisation_seed(job: SignatureJob, r: int) -> int:
    payload = f"{job.settings.seed}|{job.wear_mm:.6f}|{job.rpm:.4f}|{job.torque_nm:.4f}|{r}"
    return int.from_bytes(hashlib.sha256(payload.encode()).digest()[:4], "little")


def perturbed_gearbox(gearbox: Gearbox, rng: np.random.Generator, rel: float) -> Gearbox:
    """The gearbox with each of :data:`PERTURBED_PARAMETERS` scaled by ``1 + U(-rel, rel)``."""
    changes: dict[str, float] = {}
    for key in PERTURBED_PARAMETERS:
        sec, name = key.split(".")
        changes[key] = float(getattr(getattr(gearbox, sec), name)) * (1 + rng.uniform(-rel, rel))
    return gearbox.replace(**changes)


def add_sensor_noise(signal: np.ndarray, snr_db: float, rng: np.random.Generator) -> np.ndarray:
    """Add white Gaussian noise of RMS ``rms(signal) / 10**(snr_db / 20)``.

    Parameters
    ----------
    signal : ndarray, shape (n,)
        Acceleration, m/s^2.
    snr_db : float
        Signal-to-noise ratio of RMS values, dB.
    """
    x = np.asarray(signal, dtype=float)
    centred = x - x.mean()
    sigma = math.sqrt(float(np.mean(centred**2))) / 10 ** (snr_db / 20)
    return x + rng.normal(0.0, sigma, size=x.shape)


def scalar_features(features: Any) -> dict[str, float]:
    """The matching features (:data:`MATCH_FEATURES`) of a ``FeatureSet`` or its ``to_dict()``.

    Accepts the flat dict or one nested under ``"features"`` (the ``diagnose --json`` layout);
    a missing or non-finite feature is left out.
    """
    if not isinstance(features, Mapping):  # a FeatureSet
        block = getattr(features, "features_block", None)
        harmonics = list(getattr(features, "harmonics", None) or [])
        features = {**block(), "harmonics": harmonics} if block is not None else {}
    src = dict(features.get("features", features))
    for h in features.get("harmonics") or src.get("harmonics") or []:
        if isinstance(h, Mapping) and h.get("harmonic") in (1, 2, 3):
            src.setdefault(f"mesh_h{h['harmonic']}", h.get("amplitude"))
    out: dict[str, float] = {}
    for name in MATCH_FEATURES:
        v = src.get(name)
        if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
            out[name] = float(v)
    return out


def compute_signature(job: SignatureJob) -> Signature:
    """Simulate one grid point ``settings.realisations`` times and compute its features.

    The pure job function of the library: the same result for the same job on any executor.
    It calls ``simulator.dynamics.simulate`` (the seed's model, Eq. (1)-(24)), or for a
    calibrated gearbox (non-empty ``effects``) ``simulator.effects.simulate`` (the same model
    with the calibrated effects), and ``diagnostics.features.compute_features`` (the
    diagnostic features) and nothing else physical.
    """
    # imported here: the job runs in worker processes (spawn, Dask) that import this module
    # for its data classes before any simulation; the numerics load with the first job
    from diagnostics.features import compute_features
    from simulator import dynamics, excitation
    from simulator.effects import simulate as simulate_effects

    t0 = time.perf_counter()
    gb = job.gearbox
    st = job.settings
    fs = st.fs_hz or gb.measurement.sampling_rate_hz
    wheel_hz = job.rpm / 60.0 * gb.gear_pair.teeth_pinion / gb.gear_pair.teeth_wheel
    seconds = max(st.seconds, st.wheel_revolutions / wheel_hz)
    samples: dict[str, list[float]] = {}
    first: dict[str, Any] = {}
    motion = "unknown"
    for r in range(st.realisations):
        seed = _realisation_seed(job, r)
        rng = np.random.default_rng(seed)
        gb_r = gb if r == 0 or st.perturbation == 0 else perturbed_gearbox(gb, rng, st.perturbation)
        if gb_r.effects:  # a calibrated model: the simulator's effects take part
            res = simulate_effects(gb_r, rpm=job.rpm, torque_nm=job.torque_nm,
                                   wear_mm=job.wear_mm, seconds=seconds, fs_hz=fs, seed=seed)
        else:
            # simulator.dynamics.simulate, with the motion classified (Lyapunov exponent, 0-1
            # test) only for realisation 0, the one whose class the signature keeps
            m = excitation.build(gb_r, wear_mm=job.wear_mm, rpm=job.rpm, torque_nm=job.torque_nm)
            res = dynamics.run(m, seconds=seconds, fs_hz=fs, seed=seed, classify=r == 0)
        x = add_sensor_noise(np.asarray(res.accel_m_s2, dtype=float), st.snr_db, rng)
        fset = compute_features(x, fs, pinion_hz=float(res.pinion_hz),
                                teeth_pinion=gb.gear_pair.teeth_pinion,
                                teeth_wheel=gb.gear_pair.teeth_wheel, refine_speed=False)
        if r == 0:
            # the full set (spectra, sidebands: plots) of realisation 0; one JSON pass over a
            # shallow dict (FeatureSet.to_dict's deep copy costs more than the features)
            first = json_safe({f.name: getattr(fset, f.name) for f in fields(fset)})
            values = scalar_features(first)
            motion = str(getattr(res, "motion", "unknown"))
        else:
            values = scalar_features(fset)
        for name in MATCH_FEATURES:
            samples.setdefault(name, []).append(values.get(name, float("nan")))
    return Signature(wear_mm=job.wear_mm, rpm=job.rpm, torque_nm=job.torque_nm, samples=samples,
                     features=first, motion=motion, elapsed_s=time.perf_counter() - t0,
                     index=job.index)


# -- code version and key -----------------------------------------------------------------

_REPO = Path(__file__).resolve().parent.parent


@lru_cache(maxsize=1)
def code_version() -> str:
    """Hash of the code that shapes a signature: ``simulator/*.py``, the feature code and this
    module, with :data:`SIGNATURE_SCHEMA`."""
    h = hashlib.sha256(f"schema={SIGNATURE_SCHEMA}".encode())
    files = sorted((_REPO / "simulator").rglob("*.py"))
    files += sorted((_REPO / "simulator" / "data").glob("*.toml"))
    files += [p for p in (_REPO / "diagnostics").glob("*.py")
              if p.name not in ("matching.py", "executor.py", "diagnose.py", "__init__.py",
                                "prognosis.py", "refine.py", "observability.py")
              and not p.name.startswith(("residual", "attribution", "calibrat"))]
    for p in sorted(set(files)):
        h.update(p.relative_to(_REPO).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:12]


def library_key(gearbox: Gearbox, settings: SignatureSettings | None = None) -> str:
    """The key a library is stored under: model hash of the gearbox (parameters and calibrated
    effects) with the code version and the signature settings."""
    st = settings or SignatureSettings()
    return gearbox.model_hash(code_version=f"{code_version()}|{sorted(asdict(st).items())}")


# -- the library ---------------------------------------------------------------------------


@dataclass
class Library:
    """Signatures over a full grid, as arrays.

    Attributes
    ----------
    key : str
        :func:`library_key` of the gearbox and settings it was built from.
    grid : LibraryGrid
    feature_names : tuple of str, shape (n_feat,)
    samples : ndarray, shape (n_wear, n_speed, n_torque, realisations, n_feat)
        Raw feature values of every realisation (NaN where a feature was undefined).
    motion : ndarray of str, shape (n_wear, n_speed, n_torque)
    features : list of dict
        ``FeatureSet.to_dict()`` of realisation 0 per point, in :meth:`LibraryGrid.points` order.
    meta : dict
        Gearbox dict, settings, code version, build time, executor.
    """

    key: str
    grid: LibraryGrid
    feature_names: tuple[str, ...]
    samples: np.ndarray
    motion: np.ndarray
    features: list[dict[str, Any]] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_signatures(cls, key: str, grid: LibraryGrid, signatures: Sequence[Signature],
                        meta: Mapping[str, Any] | None = None) -> Library:
        """Assemble signatures (any order) into arrays; every grid point must be present."""
        nw, ns, nt = grid.shape
        by_point = {_point_key(s.wear_mm, s.rpm, s.torque_nm): s for s in signatures}
        names = MATCH_FEATURES
        n_real = max((len(v) for s in signatures for v in s.samples.values()), default=0)
        samples = np.full((nw, ns, nt, n_real, len(names)), np.nan)
        motion = np.full((nw, ns, nt), "unknown", dtype=object)
        feats: list[dict[str, Any]] = []
        missing = []
        for i, j, k in grid.points():
            s = by_point.get(_point_key(grid.wear_mm[i], grid.rpm[j], grid.torque_nm[k]))
            if s is None:
                missing.append((grid.wear_mm[i], grid.shaft_hz[j], grid.torque_nm[k]))
                feats.append({})
                continue
            for f, name in enumerate(names):
                vals = s.samples.get(name, [])
                samples[i, j, k, : len(vals), f] = [np.nan if v is None else v for v in vals]
            motion[i, j, k] = s.motion
            feats.append(s.features)
        if missing:
            raise ValueError(f"`signatures` lack {len(missing)} grid point(s), e.g. "
                             f"wear {missing[0][0]} mm, {missing[0][1]} Hz, {missing[0][2]} N m")
        return cls(key=key, grid=grid, feature_names=names, samples=samples,
                   motion=motion.astype(str), features=feats, meta=dict(meta or {}))

    def signature(self, i: int, j: int, k: int) -> Signature:
        """The signature at grid index ``(i_wear, i_speed, i_torque)``."""
        g = self.grid
        flat = (i * g.shape[1] + j) * g.shape[2] + k
        return Signature(
            wear_mm=g.wear_mm[i], rpm=g.rpm[j], torque_nm=g.torque_nm[k],
            samples={n: [None if not np.isfinite(v) else float(v)
                         for v in self.samples[i, j, k, :, f]]
                     for f, n in enumerate(self.feature_names)},
            features=self.features[flat] if self.features else {},
            motion=str(self.motion[i, j, k]), index=(i, j, k))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (the inverse of :meth:`from_dict`)."""
        return {"key": self.key, "grid": self.grid.to_dict(),
                "feature_names": list(self.feature_names),
                "samples": json_safe(self.samples), "motion": self.motion.tolist(),
                "features": self.features, "meta": json_safe(self.meta)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Library:
        samples = np.array(d["samples"], dtype=float)  # None (JSON null) -> NaN
        return cls(key=d["key"], grid=LibraryGrid.from_dict(d["grid"]),
                   feature_names=tuple(d["feature_names"]), samples=samples,
                   motion=np.array(d["motion"], dtype=str), features=list(d["features"]),
                   meta=dict(d.get("meta", {})))

    def summary(self) -> dict[str, Any]:
        """What ``GET /api/v1/library`` shows: key, grid, counts, build facts."""
        nw, ns, nt = self.grid.shape
        return {"key": self.key, "grid": self.grid.to_dict(), "points": nw * ns * nt,
                "realisations": int(self.samples.shape[3]),
                "feature_names": list(self.feature_names),
                **{k: v for k, v in self.meta.items() if k != "gearbox"}}


def _point_key(wear_mm: float, rpm: float, torque_nm: float) -> tuple[float, float, float]:
    return (round(float(wear_mm), 6), round(float(rpm), 3), round(float(torque_nm), 3))


def signature_jobs(gearbox: Gearbox, grid: LibraryGrid,
                   settings: SignatureSettings | None = None) -> list[SignatureJob]:
    """One :class:`SignatureJob` per grid point, in :meth:`LibraryGrid.points` order."""
    st = settings or SignatureSettings()
    return [SignatureJob(gearbox=gearbox, wear_mm=grid.wear_mm[i], rpm=grid.rpm[j],
                         torque_nm=grid.torque_nm[k], settings=st, index=(i, j, k))
            for i, j, k in grid.points()]


def build_library(gearbox: Gearbox, grid: LibraryGrid | None = None, *,
                  settings: SignatureSettings | None = None,
                  executor: Executor | None = None,
                  progress: ProgressCallback | None = None,
                  existing: Sequence[Signature] = ()) -> Library:
    """Simulate every grid point not already in ``existing`` and assemble the library.

    Parameters
    ----------
    gearbox : Gearbox
        The asset's model (reference gearbox or a calibrated one with ``effects``).
    grid : LibraryGrid, optional
        Default :func:`default_grid`.
    settings : SignatureSettings, optional
    executor : Executor, optional
        Where the jobs run; default :class:`~diagnostics.executor.SerialExecutor`.
    progress : callable, optional
        ``progress(fraction, message)`` after each finished point.
    existing : sequence of Signature
        Signatures already computed under the same key; their points are not simulated again.
    """
    if not isinstance(gearbox, Gearbox):
        raise ValueError(f"`gearbox` must be a simulator.params.Gearbox, got {type(gearbox)}")
    grid = grid or default_grid(gearbox)
    st = settings or SignatureSettings()
    have = {_point_key(s.wear_mm, s.rpm, s.torque_nm): s for s in existing}
    jobs = [j for j in signature_jobs(gearbox, grid, st)
            if _point_key(j.wear_mm, j.rpm, j.torque_nm) not in have]
    ex = executor or SerialExecutor()
    t0 = time.perf_counter()
    new = ex.map(compute_signature, jobs, progress=progress) if jobs else []
    if progress is not None and not jobs:
        progress(1.0, "library up to date")
    meta = {"gearbox": gearbox.to_dict(), "settings": asdict(st), "code_version": code_version(),
            "build_s": round(time.perf_counter() - t0, 3), "simulated_points": len(jobs),
            "executor": getattr(ex, "name", type(ex).__name__), "built_at": time.time()}
    return Library.from_signatures(library_key(gearbox, st), grid, [*have.values(), *new], meta)
