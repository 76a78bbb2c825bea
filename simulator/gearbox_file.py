"""The layout of a parallel-axis gearbox: stages, shafts, bearings, sensor, tachometer.

A gearbox file (TOML, like ``simulator/data/reference_gearbox.toml``) may describe any number of
gear stages on parallel shafts. The single-stage sections (``[gear_pair]``, ``[supports]``, ...)
keep their meaning and give the defaults every stage inherits (material, tooth proportions);
the layout adds::

    [input]                          # where the speed is declared (or measured by the tach)
    shaft = "input"
    speed_range_hz = [5.0, 60.0]

    [[stages]]                       # one gear pair each, in power-flow order
    name = "stage1"
    pinion_shaft = "input"           # shaft carrying the stage's first gear
    wheel_shaft = "idler"
    teeth_pinion = 32
    teeth_wheel = 96
    normal_module_mm = 2.0           # optional (default [gear_pair]'s, with a warning)
    face_width_mm = 20.0             # optional, likewise
    helix_angle_deg = 0.0            # optional, likewise
    normal_pressure_angle_deg = 20.0 # optional, likewise

    [[bearings]]                     # rolling-element bearings, geometry -> defect orders
    name = "input-drive-end"
    shaft = "input"
    rolling_elements = 8
    element_diameter_mm = 7.9375
    pitch_diameter_mm = 33.503
    contact_angle_deg = 0.0

    [sensor]                         # where the accelerometer sits and which way it points
    location = "input-shaft retaining plate"
    shaft = "input"                  # shaft whose bearing carries the sensor
    direction_deg = 0.0              # from the line of action of that shaft's first stage

    [tachometer]                     # optional
    shaft = "input"
    pulses_per_rev = 10
    channel = "tach_V"

Shaft speeds follow from the tooth counts: ``f_wheel_shaft = f_pinion_shaft z_pinion /
z_wheel`` for every stage, propagated from the input shaft; a file whose stages do not connect
every shaft to the input, or that reach a shaft at two different speeds, is refused.

Bearing defect orders (per revolution of the bearing's shaft, outer race fixed; Harris,
*Rolling Bearing Analysis*; Randall & Antoni 2011, Eq. 1-4), ``r = d / D cos(alpha)``::

    FTF  = (1 - r) / 2            BPFO = n (1 - r) / 2
    BPFI = n (1 + r) / 2          BSF  = D / (2 d) (1 - r^2)

Units are SI unless the key says otherwise (``_mm``, ``_deg``, ``_hz``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

# keys a stage may leave out; each then takes [gear_pair]'s value and the file gains a warning
STAGE_OPTIONAL = ("normal_module_mm", "face_width_mm", "helix_angle_deg",
                  "normal_pressure_angle_deg")
STAGE_KEYS = ("name", "pinion_shaft", "wheel_shaft", "teeth_pinion", "teeth_wheel",
              *STAGE_OPTIONAL)
BEARING_KEYS = ("name", "shaft", "rolling_elements", "element_diameter_mm", "pitch_diameter_mm",
                "contact_angle_deg")
SENSOR_KEYS = ("location", "shaft", "direction_deg", "channel")
TACH_KEYS = ("shaft", "pulses_per_rev", "channel")
INPUT_KEYS = ("shaft", "speed_range_hz")
LAYOUT_SECTIONS = ("input", "stages", "bearings", "sensor", "tachometer", "effect_stages")
RATIO_RTOL = 1e-9  # two paths to a shaft must agree on its speed to this relative tolerance


class GearboxFileError(ValueError):
    """A gearbox file that is inconsistent; the message names the key and the fix."""


def _need(cond: bool, msg: str) -> None:
    if not cond:
        raise GearboxFileError(msg)


def _teeth(v: Any, where: str) -> int:
    _need(isinstance(v, int) and not isinstance(v, bool) and 8 <= v <= 1000,
          f"`{where}` must be a whole number of teeth between 8 and 1000, got {v!r}")
    return int(v)


def _num(v: Any, where: str, lo: float | None = None, hi: float | None = None,
         lo_open: bool = True) -> float:
    ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
    if ok and lo is not None:
        ok = v > lo if lo_open else v >= lo
    if ok and hi is not None:
        ok = v < hi
    rng = "" if lo is None else f" in {'(' if lo_open else '['}{lo:g}, " \
        f"{'inf' if hi is None else f'{hi:g}'})"
    _need(ok, f"`{where}` must be a finite number{rng}, got {v!r}")
    return float(v)


def _name(v: Any, where: str) -> str:
    _need(isinstance(v, str) and v.strip() != "", f"`{where}` must be a non-empty name, got {v!r}")
    return v


def _keys(d: Any, allowed: tuple[str, ...], where: str) -> Mapping[str, Any]:
    _need(isinstance(d, Mapping), f"`{where}` must be a table")
    unknown = sorted(set(d) - set(allowed))
    _need(not unknown, f"`{where}` has unknown key(s) {unknown}; expected some of "
                       f"{list(allowed)}")
    return d


@dataclass(frozen=True)
class Stage:
    """One gear pair of the train; ``None`` geometry = inherited from ``[gear_pair]``."""

    name: str
    pinion_shaft: str
    wheel_shaft: str
    teeth_pinion: int
    teeth_wheel: int
    normal_module_mm: float | None = None
    face_width_mm: float | None = None
    helix_angle_deg: float | None = None
    normal_pressure_angle_deg: float | None = None


@dataclass(frozen=True)
class Bearing:
    """A rolling-element bearing on one shaft; defect orders per shaft revolution."""

    name: str
    shaft: str
    rolling_elements: int
    element_diameter_mm: float
    pitch_diameter_mm: float
    contact_angle_deg: float = 0.0

    @property
    def _r(self) -> float:
        return self.element_diameter_mm / self.pitch_diameter_mm \
            * math.cos(math.radians(self.contact_angle_deg))

    @property
    def ftf(self) -> float:
        """Cage (fundamental train) order, per shaft revolution."""
        return 0.5 * (1.0 - self._r)

    @property
    def bpfo(self) -> float:
        """Ball-pass order of the outer race, per shaft revolution."""
        return 0.5 * self.rolling_elements * (1.0 - self._r)

    @property
    def bpfi(self) -> float:
        """Ball-pass order of the inner race, per shaft revolution."""
        return 0.5 * self.rolling_elements * (1.0 + self._r)

    @property
    def bsf(self) -> float:
        """Ball (roller) spin order, per shaft revolution."""
        return self.pitch_diameter_mm / (2.0 * self.element_diameter_mm) * (1.0 - self._r ** 2)

    def defect_orders(self) -> dict[str, float]:
        return {"bpfo": self.bpfo, "bpfi": self.bpfi, "bsf": self.bsf, "ftf": self.ftf}


@dataclass(frozen=True)
class Sensor:
    location: str = "pinion bearing housing"
    shaft: str | None = None
    direction_deg: float = 0.0  # from the line of action of the shaft's first stage
    channel: str | None = None


@dataclass(frozen=True)
class Tachometer:
    shaft: str
    pulses_per_rev: int
    channel: str | None = None


@dataclass(frozen=True)
class Layout:
    """Stages, shafts, bearings, sensor and tachometer of a gearbox (see the module doc).

    ``ratios`` maps every shaft to its speed per input-shaft revolution.
    ``effect_stages`` maps a calibrated effect to the index of the stage it was fitted on.
    ``warnings`` lists the defaults the file relied on.
    """

    input_shaft: str
    speed_range_hz: tuple[float, float]
    stages: tuple[Stage, ...]
    bearings: tuple[Bearing, ...] = ()
    sensor: Sensor = field(default_factory=Sensor)
    tachometer: Tachometer | None = None
    ratios: Mapping[str, float] = field(default_factory=dict)
    effect_stages: Mapping[str, int] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()

    def shaft_hz(self, input_hz: float) -> dict[str, float]:
        """Speed of every shaft, Hz, at input speed ``input_hz``."""
        return {s: r * input_hz for s, r in self.ratios.items()}

    def mesh_hz(self, input_hz: float) -> list[float]:
        """Mesh frequency of every stage, Hz."""
        return [self.ratios[s.pinion_shaft] * input_hz * s.teeth_pinion for s in self.stages]

    def bearing_hz(self, input_hz: float) -> dict[str, float]:
        """Every bearing's defect frequencies, Hz: ``{"<bearing>_bpfo": ..., ...}``."""
        out = {}
        for b in self.bearings:
            f = self.ratios[b.shaft] * input_hz
            for k, o in b.defect_orders().items():
                out[f"{b.name}_{k}"] = o * f
        return out

    def stage_of_gear(self, shaft: str, teeth: int) -> int | None:
        for i, s in enumerate(self.stages):
            if (s.pinion_shaft, s.teeth_pinion) == (shaft, teeth) or \
                    (s.wheel_shaft, s.teeth_wheel) == (shaft, teeth):
                return i
        return None

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "input": {"shaft": self.input_shaft, "speed_range_hz": list(self.speed_range_hz)},
            "stages": [{k: getattr(s, k) for k in STAGE_KEYS if getattr(s, k) is not None}
                       for s in self.stages],
        }
        if self.bearings:
            d["bearings"] = [{k: getattr(b, k) for k in BEARING_KEYS} for b in self.bearings]
        d["sensor"] = {k: getattr(self.sensor, k) for k in SENSOR_KEYS
                       if getattr(self.sensor, k) is not None}
        if self.tachometer is not None:
            d["tachometer"] = {k: getattr(self.tachometer, k) for k in TACH_KEYS
                               if getattr(self.tachometer, k) is not None}
        if self.effect_stages:
            d["effect_stages"] = dict(self.effect_stages)
        return d


def _ratios(stages: tuple[Stage, ...], input_shaft: str) -> dict[str, float]:
    shafts = {s.pinion_shaft for s in stages} | {s.wheel_shaft for s in stages}
    _need(input_shaft in shafts, f"`input.shaft` = {input_shaft!r} carries no gear of any "
                                 f"stage; name one of {sorted(shafts)}")
    ratios = {input_shaft: 1.0}
    changed = True
    while changed:
        changed = False
        for s in stages:
            for a, b, za, zb in ((s.pinion_shaft, s.wheel_shaft, s.teeth_pinion, s.teeth_wheel),
                                 (s.wheel_shaft, s.pinion_shaft, s.teeth_wheel, s.teeth_pinion)):
                if a not in ratios:
                    continue
                r = ratios[a] * za / zb
                if b not in ratios:
                    ratios[b] = r
                    changed = True
                elif abs(ratios[b] - r) > RATIO_RTOL * r:
                    raise GearboxFileError(
                        f"stage `{s.name}` turns shaft `{b}` at {r:.6g} x input, but another "
                        f"stage turns it at {ratios[b]:.6g} x input: check the tooth counts "
                        f"and which shaft carries which gear")
    loose = sorted(shafts - set(ratios))
    _need(not loose, f"shaft(s) {loose} are not connected to the input shaft "
                     f"`{input_shaft}` through any stage")
    return ratios


def parse_layout(data: Mapping[str, Any], *, default_speed_range_hz: tuple[float, float]
                 ) -> Layout | None:
    """The layout sections of a parsed gearbox file, validated; None when there are none.

    Raises
    ------
    GearboxFileError
        An inconsistent file, with the key at fault and how to fix it.
    """
    if not any(k in data for k in LAYOUT_SECTIONS):
        return None
    _need("stages" in data, "a gearbox file with [input], [[bearings]], [sensor] or "
                            "[tachometer] needs its gear stages as [[stages]] tables")
    raw_stages = data["stages"]
    _need(isinstance(raw_stages, list) and len(raw_stages) >= 1,
          "`stages` must be a list of [[stages]] tables, at least one")
    warnings: list[str] = []
    stages: list[Stage] = []
    for i, st in enumerate(raw_stages):
        where = f"stages[{i}]"
        st = _keys(st, STAGE_KEYS, where)
        for k in ("pinion_shaft", "wheel_shaft", "teeth_pinion", "teeth_wheel"):
            _need(k in st, f"`{where}` lacks `{k}`")
        name = _name(st.get("name", f"stage{i + 1}"), f"{where}.name")
        ps, ws = _name(st["pinion_shaft"], f"{where}.pinion_shaft"), \
            _name(st["wheel_shaft"], f"{where}.wheel_shaft")
        _need(ps != ws, f"`{where}`: pinion and wheel are both on shaft `{ps}`; a stage meshes "
                        f"two gears on two different parallel shafts")
        geo = {}
        for k in STAGE_OPTIONAL:
            if k not in st:
                warnings.append(f"stage `{name}`: `{k}` not given, [gear_pair]'s value assumed")
                continue
            if k == "helix_angle_deg":
                geo[k] = _num(st[k], f"{where}.{k}", 0.0, 45.0, lo_open=False)
            elif k == "normal_pressure_angle_deg":
                geo[k] = _num(st[k], f"{where}.{k}", 0.0, 45.0)
            else:
                geo[k] = _num(st[k], f"{where}.{k}", 0.0)
        stages.append(Stage(name=name, pinion_shaft=ps, wheel_shaft=ws,
                            teeth_pinion=_teeth(st["teeth_pinion"], f"{where}.teeth_pinion"),
                            teeth_wheel=_teeth(st["teeth_wheel"], f"{where}.teeth_wheel"),
                            **geo))
    names = [s.name for s in stages]
    dup = sorted({n for n in names if names.count(n) > 1})
    _need(not dup, f"stage name(s) {dup} used twice; give every stage its own name")
    inp = _keys(data.get("input", {}), INPUT_KEYS, "input")
    input_shaft = _name(inp.get("shaft", stages[0].pinion_shaft), "input.shaft")
    rng = inp.get("speed_range_hz", list(default_speed_range_hz))
    _need(isinstance(rng, list | tuple) and len(rng) == 2
          and all(isinstance(v, int | float) and math.isfinite(v) for v in rng)
          and 0 < rng[0] <= rng[1],
          f"`input.speed_range_hz` must be [low, high] with 0 < low <= high, got {rng!r}")
    stages_t = tuple(stages)
    ratios = _ratios(stages_t, input_shaft)
    bearings: list[Bearing] = []
    for i, b in enumerate(data.get("bearings", [])):
        where = f"bearings[{i}]"
        b = _keys(b, BEARING_KEYS, where)
        for k in ("shaft", "rolling_elements", "element_diameter_mm", "pitch_diameter_mm"):
            _need(k in b, f"`{where}` lacks `{k}`")
        name = _name(b.get("name", f"bearing{i + 1}"), f"{where}.name")
        _need(b["shaft"] in ratios, f"`{where}.shaft` = {b['shaft']!r} is no shaft of the "
                                    f"stages; name one of {sorted(ratios)}")
        n = b["rolling_elements"]
        _need(isinstance(n, int) and not isinstance(n, bool) and 3 <= n <= 200,
              f"`{where}.rolling_elements` must be a whole number between 3 and 200, got {n!r}")
        d = _num(b["element_diameter_mm"], f"{where}.element_diameter_mm", 0.0)
        pd = _num(b["pitch_diameter_mm"], f"{where}.pitch_diameter_mm", 0.0)
        _need(d < pd, f"`{where}`: element diameter {d:g} mm must be smaller than the pitch "
                      f"diameter {pd:g} mm (pitch diameter = diameter of the element centres)")
        ca = _num(b.get("contact_angle_deg", 0.0), f"{where}.contact_angle_deg", 0.0, 90.0,
                  lo_open=False)
        bearings.append(Bearing(name=name, shaft=b["shaft"], rolling_elements=n,
                                element_diameter_mm=d, pitch_diameter_mm=pd,
                                contact_angle_deg=ca))
    bn = [b.name for b in bearings]
    dup = sorted({n for n in bn if bn.count(n) > 1})
    _need(not dup, f"bearing name(s) {dup} used twice; give every bearing its own name")
    se = _keys(data.get("sensor", {}), SENSOR_KEYS, "sensor")
    if "sensor" not in data:
        warnings.append("no [sensor]: the accelerometer is taken on the input shaft's bearing, "
                        "along the line of action")
    s_shaft = se.get("shaft", input_shaft)
    _need(s_shaft in ratios, f"`sensor.shaft` = {s_shaft!r} is no shaft of the stages; name "
                             f"one of {sorted(ratios)}")
    sensor = Sensor(location=str(se.get("location", f"bearing housing of shaft {s_shaft}")),
                    shaft=s_shaft,
                    direction_deg=_num(se.get("direction_deg", 0.0), "sensor.direction_deg",
                                       -180.0, 180.0, lo_open=False),
                    channel=None if se.get("channel") is None else str(se["channel"]))
    tach = None
    if "tachometer" in data:
        ta = _keys(data["tachometer"], TACH_KEYS, "tachometer")
        _need("pulses_per_rev" in ta, "`tachometer` lacks `pulses_per_rev`")
        ppr = ta["pulses_per_rev"]
        _need(isinstance(ppr, int) and not isinstance(ppr, bool) and 1 <= ppr <= 10000,
              f"`tachometer.pulses_per_rev` must be a whole number between 1 and 10000, "
              f"got {ppr!r}")
        t_shaft = ta.get("shaft", input_shaft)
        _need(t_shaft in ratios, f"`tachometer.shaft` = {t_shaft!r} is no shaft of the "
                                 f"stages; name one of {sorted(ratios)}")
        tach = Tachometer(shaft=t_shaft, pulses_per_rev=ppr,
                          channel=None if ta.get("channel") is None else str(ta["channel"]))
    es = data.get("effect_stages", {})
    _need(isinstance(es, Mapping) and all(isinstance(v, int) and 0 <= v < len(stages)
                                          for v in es.values()),
          f"`effect_stages` must map effect names to stage indices 0..{len(stages) - 1}")
    return Layout(input_shaft=input_shaft, speed_range_hz=(float(rng[0]), float(rng[1])),
                  stages=stages_t, bearings=tuple(bearings), sensor=sensor, tachometer=tach,
                  ratios=ratios, effect_stages=dict(es), warnings=tuple(warnings))
