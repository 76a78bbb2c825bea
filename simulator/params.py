"""Frozen, validated parameter objects of a gearbox, loaded from TOML.

The reference gearbox is the high-speed-train helical pair of the seed paper (Table 1),
completed with the values the paper leaves out (``simulator/data/reference_gearbox.toml``, the
project's reference gearbox file, test-pinned to the shared one). Every simulation, test and
benchmark uses
it unless a caller overrides a value with :meth:`Gearbox.replace`.

Units are SI unless the field name says otherwise (``_mm``, ``_um``, ``_deg``, ``_hz``, ``_nm``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from functools import lru_cache
from pathlib import Path
from typing import Any

from simulator.gearbox_file import LAYOUT_SECTIONS, Layout, Stage, parse_layout

REFERENCE_GEARBOX_PATH = Path(__file__).with_name("data") / "reference_gearbox.toml"

# Phase of the 2x-mesh static transmission-error harmonic relative to the 1x one; the gearbox
# file states it only in a comment ("phase 0.7 rad after the first").
DEFAULT_TE_HARMONIC_2_PHASE_RAD = 0.7


def _check(cond: bool, name: str, msg: str) -> None:
    if not cond:
        raise ValueError(f"`{name}` {msg}")


def _positive(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        _check(isinstance(v, int | float) and math.isfinite(v) and v > 0, n,
               f"must be a positive finite number, got {v!r}")


def _nonneg(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        _check(isinstance(v, int | float) and math.isfinite(v) and v >= 0, n,
               f"must be a non-negative finite number, got {v!r}")


def _range(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        _check(len(v) == 2 and all(math.isfinite(x) for x in v) and v[0] <= v[1], n,
               f"must be [low, high] with low <= high, got {v!r}")


@dataclass(frozen=True)
class GearPair:
    """Geometry and material of the gear pair (seed paper, Table 1)."""

    normal_module_mm: float = 7.0
    teeth_pinion: int = 36
    teeth_wheel: int = 90
    normal_pressure_angle_deg: float = 20.0
    helix_angle_deg: float = 26.0
    face_width_mm: float = 70.0
    youngs_modulus_pa: float = 2.1e11
    poisson_ratio: float = 0.3
    addendum_coefficient: float = 1.0
    dedendum_coefficient: float = 1.25
    root_fillet_radius_coefficient: float = 0.38

    def __post_init__(self) -> None:
        _positive(self, "normal_module_mm", "face_width_mm", "youngs_modulus_pa",
                  "addendum_coefficient", "dedendum_coefficient")
        _nonneg(self, "root_fillet_radius_coefficient")
        for n in ("teeth_pinion", "teeth_wheel"):
            v = getattr(self, n)
            _check(isinstance(v, int) and not isinstance(v, bool) and 8 <= v <= 1000, n,
                   f"must be a whole number of teeth between 8 and 1000, got {v!r}")
        _check(0 < self.normal_pressure_angle_deg < 45, "normal_pressure_angle_deg",
               f"must lie in (0, 45) degrees, got {self.normal_pressure_angle_deg!r}")
        _check(0 <= self.helix_angle_deg < 45, "helix_angle_deg",
               f"must lie in [0, 45) degrees, got {self.helix_angle_deg!r}")
        _check(0 <= self.poisson_ratio < 0.5, "poisson_ratio",
               f"must lie in [0, 0.5), got {self.poisson_ratio!r}")


@dataclass(frozen=True)
class Bodies:
    """Mass properties of the gear bodies (not in the paper)."""

    density_kg_m3: float = 7850.0
    pinion_bore_mm: float = 0.0
    wheel_mass_factor: float = 0.7
    wheel_inertia_factor: float = 0.63

    def __post_init__(self) -> None:
        _positive(self, "density_kg_m3", "wheel_mass_factor", "wheel_inertia_factor")
        _nonneg(self, "pinion_bore_mm")


@dataclass(frozen=True)
class Supports:
    """Bearing supports and damping ratios (not in the paper)."""

    bearing_stiffness_transverse_n_m: float = 6.0e8
    bearing_stiffness_axial_n_m: float = 3.0e8
    bearing_damping_ratio: float = 0.04
    mesh_damping_ratio: float = 0.06
    # off the line of action in the transverse plane; None: bearing_stiffness_transverse_n_m
    bearing_stiffness_off_loa_n_m: float | None = None

    def __post_init__(self) -> None:
        _positive(self, "bearing_stiffness_transverse_n_m", "bearing_stiffness_axial_n_m")
        if self.bearing_stiffness_off_loa_n_m is not None:
            _positive(self, "bearing_stiffness_off_loa_n_m")
        _nonneg(self, "bearing_damping_ratio", "mesh_damping_ratio")


# Mesh damping across the backlash gap: "paper" keeps c_m * v_n at every deflection (Eq. 3);
# "in_contact" applies it only while the teeth touch (see simulator.kernel).
MESH_DAMPING_FORMS = ("paper", "in_contact")


@dataclass(frozen=True)
class Mesh:
    """Backlash and static transmission error of the mesh (not in the paper)."""

    half_backlash_um: float = 40.0
    static_te_mesh_harmonic_1_um: float = 4.0
    static_te_mesh_harmonic_2_um: float = 1.2
    static_te_harmonic_2_phase_rad: float = DEFAULT_TE_HARMONIC_2_PHASE_RAD
    wear_adds_to_half_backlash: bool = True
    # a third mesh harmonic of the static TE (not in the seed's file: 0, the paper's model);
    # a twin fits it per stage on its healthy recording ([twin] stage_te_h3_um)
    static_te_mesh_harmonic_3_um: float = 0.0
    static_te_harmonic_3_phase_rad: float = 0.0
    damping: str = "paper"  # form of the mesh damping force, one of MESH_DAMPING_FORMS

    def __post_init__(self) -> None:
        _nonneg(self, "half_backlash_um", "static_te_mesh_harmonic_1_um",
                "static_te_mesh_harmonic_2_um", "static_te_mesh_harmonic_3_um")
        _check(self.damping in MESH_DAMPING_FORMS, "mesh.damping",
               f"must be one of {MESH_DAMPING_FORMS}, got {self.damping!r}")
        for n in ("static_te_harmonic_2_phase_rad", "static_te_harmonic_3_phase_rad"):
            _check(math.isfinite(getattr(self, n)), n, "must be finite")


WEAR_SHAPES = ("uniform", "archard")


@dataclass(frozen=True)
class Wear:
    """How a wear depth h (mm) is distributed over the flank (not in the paper's Table 1).

    ``shape = "archard"`` (the product default, also for a gearbox file without ``[wear]``
    such as the seed's reference gearbox): Archard sliding wear from the mesh's load sharing
    (Eq. 15), Hertz pressure and sliding, zero at the pitch point; h is the maximum depth on
    the pinion flank. ``shape = "uniform"``: the seed's uniform wear (Section 2.6, Eq.
    20-24), the paper-reproduction mode. See :mod:`simulator.wear`.
    """

    shape: str = "archard"

    def __post_init__(self) -> None:
        _check(self.shape in WEAR_SHAPES, "wear.shape",
               f"must be one of {WEAR_SHAPES}, got {self.shape!r}")


@dataclass(frozen=True)
class Operation:
    """Service envelope of the gearbox."""

    shaft_speed_range_hz: tuple[float, float] = (40.0, 80.0)
    test_bench_speed_rpm: float = 4380.0
    test_bench_torque_nm: float = 100.0
    service_torque_range_nm: tuple[float, float] = (100.0, 3000.0)
    wear_depth_range_mm: tuple[float, float] = (0.0, 0.4)

    def __post_init__(self) -> None:
        _positive(self, "test_bench_speed_rpm")
        _nonneg(self, "test_bench_torque_nm")
        _range(self, "shaft_speed_range_hz", "service_torque_range_nm", "wear_depth_range_mm")


@dataclass(frozen=True)
class Measurement:
    """What the accelerometer on the pinion bearing housing reads."""

    sampling_rate_hz: float = 25600.0
    housing_modal_mass_kg: float = 40.0
    channel: str = "pinion bearing housing, transverse (line-of-action) direction, m/s^2"
    sensor_direction_deg: float = 0.0  # from the line of action, in the transverse plane

    def __post_init__(self) -> None:
        _positive(self, "sampling_rate_hz", "housing_modal_mass_kg")
        v = self.sensor_direction_deg
        _check(isinstance(v, int | float) and math.isfinite(v), "sensor_direction_deg",
               f"must be a finite angle in degrees, got {v!r}")


@dataclass(frozen=True)
class Twin:
    """The nominal sensor side of an asset's twin, fitted on its healthy recording (``gearwatch
    baseline``); the defaults leave the paper's model unchanged.

    ``stage_gains``: transfer gain of each stage's housing acceleration to the sensor (empty =
    all 1); ``sensor_gain``: common gain of the sensor chain; a housing mode ``transfer_*``
    between housing and sensor (gain 0 = none); ``noise_rms_m_s2``: the sensor's noise floor.

    The as-built state of each stage (empty = none; one value per stage otherwise), fitted on
    the healthy recording so that a fault changes lines the twin already has:
    ``stage_te_h2_scale`` (the stage's 2x-mesh static TE over ``[mesh]``'s) and
    ``stage_te_h3_um`` / ``stage_te_h3_phase_rad`` (its 3x-mesh harmonic; the 1x harmonic of
    each stage is carried by its gain), kernel side; ``stage_{pinion,wheel}_load_depth`` and
    ``..._load_phase_rad``: each gear's once-per-turn load modulation of its stage's response
    (the as-built runout's ``a(t)``, Randall 1982; :func:`simulator.train.as_built_modulation`).
    """

    stage_gains: tuple[float, ...] = ()
    sensor_gain: float = 1.0
    transfer_freq_hz: float = 3000.0
    transfer_damping_ratio: float = 0.05
    transfer_gain: float = 0.0
    noise_rms_m_s2: float = 0.0
    fitted_from: str = ""
    stage_te_h2_scale: tuple[float, ...] = ()
    stage_te_h3_um: tuple[float, ...] = ()
    stage_te_h3_phase_rad: tuple[float, ...] = ()
    stage_pinion_load_depth: tuple[float, ...] = ()
    stage_pinion_load_phase_rad: tuple[float, ...] = ()
    stage_wheel_load_depth: tuple[float, ...] = ()
    stage_wheel_load_phase_rad: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        _positive(self, "sensor_gain", "transfer_freq_hz", "transfer_damping_ratio")
        _nonneg(self, "transfer_gain", "noise_rms_m_s2")
        _check(all(isinstance(g, int | float) and math.isfinite(g) and g >= 0
                   for g in self.stage_gains), "twin.stage_gains",
               f"must be non-negative finite numbers, got {self.stage_gains!r}")
        for n in AS_BUILT_FIELDS:
            v = getattr(self, n)
            _check(all(isinstance(g, int | float) and math.isfinite(g) for g in v)
                   and (n.endswith("phase_rad") or all(g >= 0 for g in v)), f"twin.{n}",
                   f"must be finite numbers (non-negative but phases), got {v!r}")
        for n in ("stage_pinion_load_depth", "stage_wheel_load_depth"):
            _check(all(g < 1 for g in getattr(self, n)), f"twin.{n}", "must lie below 1")

    def as_built(self, name: str, stage: int, default: float = 0.0) -> float:
        """The as-built value ``name`` (one of :data:`AS_BUILT_FIELDS`) of stage ``stage``."""
        v = getattr(self, name)
        return float(v[stage]) if stage < len(v) else default


AS_BUILT_FIELDS = ("stage_te_h2_scale", "stage_te_h3_um", "stage_te_h3_phase_rad",
                   "stage_pinion_load_depth", "stage_pinion_load_phase_rad",
                   "stage_wheel_load_depth", "stage_wheel_load_phase_rad")
# fields added after gearbox files and model hashes existed: left out of ``to_dict`` at their
# defaults, so every model without them keeps its hash (and file)
_LATE_DEFAULTS = {("mesh", "static_te_mesh_harmonic_3_um"): 0.0,
                  ("mesh", "static_te_harmonic_3_phase_rad"): 0.0,
                  **{("twin", n): () for n in AS_BUILT_FIELDS}}

_SECTIONS: dict[str, type] = {
    "gear_pair": GearPair,
    "bodies": Bodies,
    "supports": Supports,
    "mesh": Mesh,
    "wear": Wear,
    "operation": Operation,
    "measurement": Measurement,
    "twin": Twin,
}


@dataclass(frozen=True)
class Gearbox:
    """A complete gearbox: the TOML sections (``[wear]`` optional) plus calibrated effects.

    ``effects`` maps a model-effect name (see the closed-loop calibration) to its parameters;
    it is empty for the paper's model.
    """

    gear_pair: GearPair = field(default_factory=GearPair)
    bodies: Bodies = field(default_factory=Bodies)
    supports: Supports = field(default_factory=Supports)
    mesh: Mesh = field(default_factory=Mesh)
    wear: Wear = field(default_factory=Wear)
    operation: Operation = field(default_factory=Operation)
    measurement: Measurement = field(default_factory=Measurement)
    effects: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    name: str = "reference"
    layout: Layout | None = None  # several stages, bearings, sensor, tachometer (gearbox_file)
    twin: Twin = field(default_factory=Twin)

    def train(self) -> Layout:
        """The gear train: the file's layout, or for a single-stage file its one pair (shafts
        ``pinion`` and ``wheel``, input ``pinion``, no bearings)."""
        if self.layout is not None:
            return self.layout
        gp = self.gear_pair
        st = Stage(name="stage1", pinion_shaft="pinion", wheel_shaft="wheel",
                   teeth_pinion=gp.teeth_pinion, teeth_wheel=gp.teeth_wheel)
        return Layout(input_shaft="pinion", speed_range_hz=self.operation.shaft_speed_range_hz,
                      stages=(st,), ratios={"pinion": 1.0,
                                            "wheel": gp.teeth_pinion / gp.teeth_wheel})

    def stage_gearbox(self, index: int) -> Gearbox:
        """The single-pair gearbox of stage ``index`` (its teeth and geometry; the other
        sections shared), without layout or effects: what the pair simulator runs."""
        train = self.train()
        if not 0 <= index < len(train.stages):
            raise ValueError(f"`index` must lie in 0..{len(train.stages) - 1}, got {index!r}")
        st = train.stages[index]
        geo = {k: getattr(st, k) for k in ("normal_module_mm", "face_width_mm",
                                           "helix_angle_deg", "normal_pressure_angle_deg")
               if getattr(st, k) is not None}
        gp = dataclasses.replace(self.gear_pair, teeth_pinion=st.teeth_pinion,
                                 teeth_wheel=st.teeth_wheel, **geo)
        return dataclasses.replace(self, gear_pair=gp, layout=None, effects={},
                                   name=f"{self.name}:{st.name}")

    def replace(self, **changes: Any) -> Gearbox:
        """Return a copy with values changed, by section (``gear_pair=GearPair(...)``) or by
        dotted key (``replace(**{"mesh.half_backlash_um": 60.0})``)."""
        sections: dict[str, Any] = {}
        top: dict[str, Any] = {}
        for key, value in changes.items():
            if "." in key:
                sec, fname = key.split(".", 1)
                if sec not in _SECTIONS:
                    raise ValueError(f"`{key}`: unknown section `{sec}`")
                if fname not in {f.name for f in fields(_SECTIONS[sec])}:
                    raise ValueError(f"`{key}`: section `{sec}` has no field `{fname}`")
                sections.setdefault(sec, {})[fname] = value
            else:
                top[key] = value
        for sec, vals in sections.items():
            top[sec] = dataclasses.replace(top.get(sec, getattr(self, sec)), **vals)
        return dataclasses.replace(self, **top)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (JSON-ready), the inverse of :func:`gearbox_from_dict`."""
        d: dict[str, Any] = {}
        for sec in _SECTIONS:
            if sec == "twin" and self.twin == Twin():  # a model with no twin: hash unchanged
                continue
            d[sec] = {k: (list(v) if isinstance(v, tuple) else v)
                      for k, v in dataclasses.asdict(getattr(self, sec)).items()
                      if (sec, k) not in _LATE_DEFAULTS or v != _LATE_DEFAULTS[sec, k]}
        d["effects"] = {k: dict(v) for k, v in self.effects.items()}
        d["name"] = self.name
        if self.layout is not None:  # absent for a single-stage file: its hash is unchanged
            d |= self.layout.to_dict()
        return d

    def model_hash(self, code_version: str = "") -> str:
        """Stable hash of every parameter and effect (and a code version), for caches.

        Memoised on the (frozen) instance: every diagnosis asks for it; the key includes the
        effects' repr, the one field a caller could mutate in place."""
        memo = self.__dict__.setdefault("_model_hash_memo", {})  # not a field: eq/repr ignore it
        key = (code_version, repr(sorted(self.effects.items())))
        hit = memo.get(key)
        if hit is None:
            d = self.to_dict()
            d.pop("name")
            payload = json.dumps([d, code_version], sort_keys=True, default=str)
            hit = memo[key] = hashlib.sha256(payload.encode()).hexdigest()[:16]
        return hit


def gearbox_from_dict(data: Mapping[str, Any], name: str = "custom") -> Gearbox:
    """Build a :class:`Gearbox` from a nested mapping (a parsed TOML file).

    Unknown sections or keys raise ``ValueError`` naming them, so a typo in a gearbox file is
    never silently ignored. The layout sections (``[input]``, ``[[stages]]``, ``[[bearings]]``,
    ``[sensor]``, ``[tachometer]``) are read by :func:`simulator.gearbox_file.parse_layout`;
    ``[gear_pair]`` then holds the defaults of every stage and takes the first stage's teeth.
    """
    kwargs: dict[str, Any] = {}
    for sec, values in data.items():
        if sec in ("effects", "name") or sec in LAYOUT_SECTIONS:
            continue
        if sec not in _SECTIONS:
            raise ValueError(f"unknown gearbox section `{sec}`; expected one of "
                             f"{sorted(_SECTIONS)}")
        cls = _SECTIONS[sec]
        known = {f.name for f in fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f"section `{sec}` has unknown key(s) {sorted(unknown)}")
        vals = {k: (tuple(v) if isinstance(v, list) else v) for k, v in values.items()}
        kwargs[sec] = cls(**vals)
    effects = {k: dict(v) for k, v in dict(data.get("effects", {})).items()}
    op = kwargs.get("operation", Operation())
    layout = parse_layout(data, default_speed_range_hz=op.shaft_speed_range_hz)
    if layout is not None:
        s0 = layout.stages[0]
        gp = kwargs.get("gear_pair", GearPair())
        kwargs["gear_pair"] = dataclasses.replace(gp, teeth_pinion=s0.teeth_pinion,
                                                  teeth_wheel=s0.teeth_wheel)
        if layout.sensor is not None and "sensor_direction_deg" not in data.get(
                "measurement", {}):  # the layout's sensor direction is the model's
            ms = kwargs.get("measurement", Measurement())
            kwargs["measurement"] = dataclasses.replace(
                ms, sensor_direction_deg=float(layout.sensor.direction_deg))
    return Gearbox(**kwargs, effects=effects, name=str(data.get("name", name)), layout=layout)


def load_gearbox(path: str | Path | None = None) -> Gearbox:
    """Load a gearbox TOML file; without a path, the reference gearbox."""
    p = Path(path) if path is not None else REFERENCE_GEARBOX_PATH
    with p.open("rb") as fh:
        data = tomllib.load(fh)
    return gearbox_from_dict(data, name="reference" if path is None else p.stem)


@lru_cache(maxsize=1)
def reference_gearbox() -> Gearbox:
    """The reference gearbox (cached; it is immutable)."""
    return load_gearbox()


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f"cannot write the non-finite value {v!r} to a gearbox file")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to a gearbox file")


def gearbox_toml(gb: Gearbox, header: str = "") -> str:
    """The gearbox file (TOML) of ``gb``: :func:`load_gearbox` reads it back equal."""
    d = gb.to_dict()
    lines = [f"# {ln}" for ln in header.splitlines()]
    lines.append(f"name = {_toml_value(d.pop('name'))}")
    effects = d.pop("effects")
    for sec, vals in d.items():
        if isinstance(vals, list):  # arrays of tables: stages, bearings
            for item in vals:
                lines.append(f"\n[[{sec}]]")
                lines += [f"{k} = {_toml_value(v)}" for k, v in item.items() if v is not None]
            continue
        lines.append(f"\n[{sec}]")  # an unset optional key (None) is left out: its default
        lines += [f"{k} = {_toml_value(v)}" for k, v in vals.items() if v is not None]
    for name, params in effects.items():
        lines.append(f"\n[effects.{name}]")
        lines += [f"{k} = {_toml_value(float(v))}" for k, v in params.items()]
    return "\n".join(lines) + "\n"
