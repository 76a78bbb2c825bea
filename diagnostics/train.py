"""Every line a gear train's layout documents: shaft rates, stage meshes, bearing defects.

The features of :mod:`diagnostics.features` and the residual of :mod:`diagnostics.residual`
are written around one pair (the *reference pair*: stage 0 of the gearbox file, its pinion shaft
turning at ``pinion_hz``). :class:`TrainLines` adds what the rest of the train makes, as
multiples of that pinion speed, so a recording's lines at another stage's mesh, an idler's
sidebands or a bearing's defect frequency are known lines and not "non-synchronous".

Examples
--------
>>> from simulator.params import load_gearbox
>>> t = train_lines(load_gearbox("examples/gearboxes/phm09-spur.toml"))
>>> [round(s.mesh_order, 3) for s in t.stages]
[32.0, 16.0]
"""

from __future__ import annotations

from dataclasses import dataclass

from diagnostics.sidebands import find_sidebands, mesh_harmonics
from diagnostics.spectrum import Spectrum


@dataclass(frozen=True)
class StageLines:
    """One stage: its mesh as an order of the reference pinion, and its two shafts."""

    name: str
    pinion_shaft: str
    wheel_shaft: str
    teeth_pinion: int
    teeth_wheel: int
    mesh_order: float


@dataclass(frozen=True)
class TrainLines:
    """The train's lines as orders of the reference pinion shaft (stage 0's pinion).

    Attributes
    ----------
    reference_shaft : str   shaft of stage 0's pinion (``pinion_hz`` of the features)
    input_ratio : float   reference-shaft speed per input-shaft speed
    shafts : dict   shaft name -> order (speed / reference speed)
    stages : tuple of StageLines
    bearings : dict   ``"<bearing>_<bpfo|bpfi|bsf|ftf>"`` -> order
    """

    reference_shaft: str
    input_ratio: float
    shafts: dict[str, float]
    stages: tuple[StageLines, ...]
    bearings: dict[str, float]

    @property
    def multi(self) -> bool:
        """Whether the train documents more than the reference pair."""
        return len(self.stages) > 1 or bool(self.bearings)

    def shaft_hz(self, pinion_hz: float) -> dict[str, float]:
        return {k: o * pinion_hz for k, o in self.shafts.items()}

    def other_shafts_hz(self, pinion_hz: float) -> dict[str, float]:
        """Shafts other than the reference pair's two, Hz."""
        s0 = self.stages[0]
        return {k: o * pinion_hz for k, o in self.shafts.items()
                if k not in (s0.pinion_shaft, s0.wheel_shaft)}

    def known_lines_hz(self, pinion_hz: float) -> list[float]:
        """Lines beyond the reference pair's: shaft harmonics 1..10 of every other shaft,
        bearing defect harmonics 1..3 (Hz)."""
        out = [k * f for f in self.other_shafts_hz(pinion_hz).values() for k in range(1, 11)]
        out += [k * o * pinion_hz for o in self.bearings.values() for k in (1, 2, 3)]
        return out

    def families_hz(self, pinion_hz: float) -> list[tuple[float, list[float]]]:
        """(mesh Hz, sideband offsets Hz) of every stage after the first: sidebands +-1..3 of
        every shaft of the train."""
        offs = [0.0] + [k * f for f in self.shaft_hz(pinion_hz).values()
                        for k in (-3, -2, -1, 1, 2, 3)]
        return [(s.mesh_order * pinion_hz, offs) for s in self.stages[1:]]


def train_lines(gb) -> TrainLines:
    """The :class:`TrainLines` of gearbox ``gb`` (a single-stage file: just its pair)."""
    train = gb.train()
    s0 = train.stages[0]
    ref = train.ratios[s0.pinion_shaft]
    shafts = {k: r / ref for k, r in train.ratios.items()}
    stages = tuple(StageLines(name=s.name, pinion_shaft=s.pinion_shaft, wheel_shaft=s.wheel_shaft,
                              teeth_pinion=s.teeth_pinion, teeth_wheel=s.teeth_wheel,
                              mesh_order=shafts[s.pinion_shaft] * s.teeth_pinion)
                   for s in train.stages)
    bearings = {f"{b.name}_{k}": o * shafts[b.shaft] for b in train.bearings
                for k, o in b.defect_orders().items()}
    return TrainLines(reference_shaft=s0.pinion_shaft, input_ratio=ref, shafts=shafts,
                      stages=stages, bearings=bearings)


def stage_report(spec: Spectrum, lines: TrainLines, pinion_hz: float) -> list[dict]:
    """Per stage: mesh harmonics 1-3x and the sidebands of the stage's two shafts, measured in
    the amplitude spectrum ``spec`` (the reference stage included, for a uniform report).

    Returns
    -------
    list of dict   ``{"stage", "mesh_hz", "teeth_pinion", "teeth_wheel", "harmonics",
        "sidebands"}`` with the items of :func:`diagnostics.sidebands.mesh_harmonics` and
        :func:`diagnostics.sidebands.find_sidebands`
    """
    out = []
    for s in lines.stages:
        fm = s.mesh_order * pinion_hz
        fps = lines.shafts[s.pinion_shaft] * pinion_hz
        shafts = {s.pinion_shaft: fps, s.wheel_shaft: lines.shafts[s.wheel_shaft] * pinion_hz}
        harm = mesh_harmonics(spec, fm, min(shafts.values()))
        centers = {h["harmonic"]: h["hz"] for h in harm if h["is_peak"]}
        out.append({"stage": s.name, "mesh_hz": fm, "teeth_pinion": s.teeth_pinion,
                    "teeth_wheel": s.teeth_wheel, "harmonics": harm,
                    "sidebands": find_sidebands(spec, fm, shafts, centers)})
    return out


def tach_ratio(gb, shaft: str | None = None) -> float:
    """Reference-pinion revolutions per revolution of the tachometer's shaft (``shaft``, else
    the gearbox file's ``[tachometer] shaft``, else the input shaft)."""
    train = gb.train()
    s = shaft or (train.tachometer.shaft if train.tachometer else train.input_shaft)
    if s not in train.ratios:
        raise ValueError(f"tachometer shaft `{s}` is no shaft of the gearbox; name one of "
                         f"{sorted(train.ratios)}")
    return train.ratios[train.stages[0].pinion_shaft] / train.ratios[s]


def channels_of(gb, channel: str | None, tach_channel: str | None,
                tach_ppr: int | None) -> tuple[str | None, str | None, int | None]:
    """(accelerometer channel, tach channel, pulses/rev): the flags, else the gearbox file's
    ``[sensor] channel`` and ``[tachometer]``; a tach channel without pulses/rev is refused."""
    train = gb.train()
    ch = channel or train.sensor.channel
    tc, ppr = tach_channel, tach_ppr
    if tc is None and ppr is None and train.tachometer is not None \
            and train.tachometer.channel is not None:
        tc, ppr = train.tachometer.channel, train.tachometer.pulses_per_rev
    if tc is not None and ppr is None:
        ppr = train.tachometer.pulses_per_rev if train.tachometer else None
        if ppr is None:
            raise ValueError("--tach-channel needs --tach-ppr N (pulses per revolution), or a "
                             "[tachometer] pulses_per_rev in the gearbox file")
    if ppr is not None and tc is None:
        raise ValueError("--tach-ppr needs --tach-channel NAME (the pulse channel)")
    return ch, tc, ppr
