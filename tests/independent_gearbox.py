"""An independent generator of gearbox recordings, sharing no code with ``simulator/``.

GearWatch's closed loop is judged on recordings that its own simulator did not make. This module
is a second, independently written model of the same helical pair (36/90 teeth, normal module
7 mm, helix 26 deg, 20 deg pressure angle): other equations, other numbers, other numerics.

Model (a linear, transmission-error-excited gear pair, the classic textbook form):

- Mesh stiffness from the length of the contact lines: each tooth pair's line of contact
  sweeps the transverse path of contact and the face width diagonally (helical overlap); the
  stiffness is ``c_gamma * L(t) / L_mean`` per unit face width, with the ISO 6336-1 single-pair
  stiffness ``c' = 14 N/(mm um)`` and ``c_gamma = c' (0.75 eps_alpha + 0.25)``.
- Loaded transmission error: ``e(t) = W / k(t) + e_geo(t) + e_wear(t) + e_runout(t)`` with the
  geometric TE as two mesh harmonics of random phase and amplitude.
- Dynamics: the equivalent-mass mesh ``m_e d'' = W - F`` with the one-sided mesh force
  ``F = max(k(t) (d - e_u) + c (d' - e_u'), 0)`` while the flanks touch (``d > e_u``, the
  unloaded separation: geometric TE, worn gap, runout), integrated in time: near the mesh
  resonance at light load the teeth lose contact, as a real pair's do. The pinion on its
  bearing (``m_1``, ``k_b``, ``zeta_b``) passes the dynamic part of ``F`` to the housing, whose
  acceleration is the bearing force over the housing mass (a time-invariant filter applied by
  FFT). Everything periodic is built against the pinion angle, so a speed fluctuation warps
  all of it consistently.
- Off the line of action: Coulomb friction ``mu F`` of the contacts, reversing at the pitch
  point, through a bearing of the same stiffness in the perpendicular direction. A sensor at
  angle ``sensor_deg`` from the line of action reads ``cos`` of the one and ``sin`` of the other.
- Sensor noise (white) and structure noise (broadband, through a housing mode) on every case.

Families (``FAMILIES``): ``clean``, ``runout``, ``wear`` (its own Archard wear of both flanks,
run in: depth per pass ``k w |v1 - v2| / v_i`` with the exact load sharing of the worn helical
contact lines recomputed as the flanks wear, each flank point at its own face position; the
loaded TE of the worn mesh from the same load sharing), ``resonance`` (a housing
mode between bearing and sensor), ``bearing`` (McFadden & Smith impacts with slip jitter, load
zone modulation for the inner race, ringing a 2-10 kHz mode), ``speed`` (1-2 % at 1-3 Hz),
``friction`` (sensor >= 30 deg off the line of action).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.signal import bilinear, lfilter, resample_poly

FS = 25600.0
FAMILIES = ("clean", "runout", "wear", "resonance", "bearing", "speed", "friction")
# the effect GearWatch should name for each family (``clean``: none)
EXPECTED = {"clean": None, "runout": "eccentricity", "wear": "wear_profile",
            "resonance": "transfer_path_resonance", "bearing": "bearing_defect",
            "speed": "speed_fluctuation", "friction": "tooth_friction"}

Z1, Z2 = 36, 90
MN = 7e-3  # normal module, m
BETA = math.radians(26.0)
ALPHA_N = math.radians(20.0)
FACE = 0.070  # face width, m
C_PRIME = 14.0e9  # ISO 6336-1 single-pair stiffness, N/m per m of face (14 N/(mm um))
RHO = 7850.0  # steel, kg/m^3
E_STAR = 2.1e11 / (2 * (1 - 0.3**2))  # contact modulus of two steel bodies, Pa
OVERSAMPLE = 4  # internal rate / FS: the excitation's high harmonics do not alias
PAD_S = 0.25  # lead-in / lead-out generated and cut off, s (the filters' transients decay in it)
HOUSING_KG = 40.0  # the reference gearbox's housing modal mass (a parameter, not code)
BEARING_N_M = 6.0e8


@dataclass(frozen=True)
class Pair:
    """Geometry of the pair, written from the textbook formulas (ISO 21771)."""

    alpha_t: float = field(init=False)
    rb1: float = field(init=False)
    rb2: float = field(init=False)
    path: float = field(init=False)  # transverse length of the path of contact, m
    pbt: float = field(init=False)  # transverse base pitch, m
    eps_a: float = field(init=False)
    eps_b: float = field(init=False)
    s_pitch: float = field(init=False)  # pitch point's distance from the start of contact, m

    def __post_init__(self) -> None:
        at = math.atan(math.tan(ALPHA_N) / math.cos(BETA))
        mt = MN / math.cos(BETA)
        r1, r2 = Z1 * mt / 2, Z2 * mt / 2
        rb1, rb2 = r1 * math.cos(at), r2 * math.cos(at)
        ra1, ra2 = r1 + MN, r2 + MN
        a = r1 + r2
        g1 = math.sqrt(ra1**2 - rb1**2)
        g2 = math.sqrt(ra2**2 - rb2**2)
        path = g1 + g2 - a * math.sin(at)
        pbt = math.pi * mt * math.cos(at)
        set_ = object.__setattr__
        set_(self, "alpha_t", at)
        set_(self, "rb1", rb1)
        set_(self, "rb2", rb2)
        set_(self, "path", path)
        set_(self, "pbt", pbt)
        set_(self, "eps_a", path / pbt)
        set_(self, "eps_b", FACE * math.sin(BETA) / (math.pi * MN))
        # the contact starts on the wheel's tip circle: distance from there to the pitch point
        set_(self, "s_pitch", g2 - r2 * math.sin(at))


PAIR = Pair()


def _contact_lines(u: np.ndarray, n_face: int = 256) -> np.ndarray:
    """Per mesh phase ``u`` (in base pitches, any real): the summed contact-line length
    (relative to the face width).

    A tooth pair's transverse contact point at face position ``w`` (0..1) lies at path
    coordinate ``s = (u + j - eps_b w) p_bt``; it carries load where ``0 <= s <= path``.
    """
    p = PAIR
    length = np.zeros_like(u)
    jmax = int(math.ceil(p.eps_a + p.eps_b)) + 1
    for j in range(-jmax, jmax + 1):
        # exact loaded fraction of the face: w in [(u + j - eps_a) / eps_b, (u + j) / eps_b]
        # within [0, 1] (continuous, piecewise linear: no slice steps to alias)
        length += np.clip(np.minimum(1.0, (u + j) / p.eps_b)
                          - np.maximum(0.0, (u + j - p.eps_a) / p.eps_b), 0.0, None)
    return length


# Archard run-in grid: mesh phases x face slices of the contacts, flank nodes along the path
WEAR_PHASES, WEAR_SLICES, WEAR_NODES = 256, 48, 241
WEAR_STEP_M = 2e-6  # increment of the pinion's maximum depth per step (load sharing redone)


class _WearGrid:
    """Every contact (tooth pair j, face slice w) at every mesh phase u of one period; each
    slice of each pair a spring of ``k_slice`` (the Winkler form of the ``c_gamma`` mesh)."""

    def __init__(self, u: np.ndarray) -> None:
        p = PAIR
        self.w = (np.arange(WEAR_SLICES) + 0.5) / WEAR_SLICES
        jmax = int(math.ceil(p.eps_a + p.eps_b)) + 1
        j = np.arange(-jmax, jmax + 1)
        s = (u[:, None, None] + j[None, :, None] - p.eps_b * self.w[None, None, :]) * p.pbt
        self.on = (s >= 0) & (s <= p.path)
        self.s = np.clip(s, 0.0, p.path)
        self.nodes = np.linspace(0.0, p.path, WEAR_NODES)
        k_mean = C_PRIME * FACE * (0.75 * p.eps_a + 0.25)
        self.k_slice = k_mean / p.eps_a / WEAR_SLICES  # mean over a period: k_mean
        # the flank node a contact sits on (per face slice)
        self.node = np.rint(self.s / p.path * (WEAR_NODES - 1)).astype(int)
        cb = math.cos(math.atan(math.tan(BETA) * math.cos(p.alpha_t)))
        self.cos_bb = cb
        # rolling speeds / pinion speed: the radii of curvature (transverse) at the contact
        rho1 = p.rb1 * math.tan(p.alpha_t) - p.s_pitch + self.nodes
        rho2 = (p.rb1 + p.rb2) * math.tan(p.alpha_t) - rho1
        slide = np.abs(rho1 - rho2 * Z1 / Z2)
        self.slide_p = slide / rho1  # pinion flank: one pass per pinion revolution
        self.slide_w = slide / (rho2 * Z1 / Z2) * Z1 / Z2  # wheel flank: z1/z2 passes

    def gaps(self, depth: np.ndarray) -> np.ndarray:
        """Transverse gap of every contact for the normal depth ``depth`` (nodes x slices)."""
        g = np.empty(self.on.shape)
        for k in range(WEAR_SLICES):
            g[:, :, k] = np.interp(self.s[:, :, k], self.nodes, depth[:, k])
        return g / self.cos_bb

    def approach(self, gaps: np.ndarray, force: float) -> np.ndarray:
        """Exact load sharing: per phase the approach ``d`` with ``k sum max(d - g, 0) = W``
        (contacts sorted by gap; the first count whose approach stays below the next gap)."""
        g = np.sort(np.where(self.on, gaps, np.inf).reshape(gaps.shape[0], -1), axis=1)
        n = np.arange(1, g.shape[1] + 1)
        with np.errstate(invalid="ignore"):
            d = (force / self.k_slice + np.cumsum(np.where(np.isfinite(g), g, 0.0), axis=1)) / n
        nxt = np.concatenate([g[:, 1:], np.full((g.shape[0], 1), np.inf)], axis=1)
        ok = np.isfinite(g) & (d <= nxt)
        return d[np.arange(g.shape[0]), np.argmax(ok, axis=1)]

    def flank_load(self, gaps: np.ndarray, force: float) -> np.ndarray:
        """Load per unit contact length (N/m) at each flank node and face slice: a flank
        point meets its mate once per pass, at one mesh phase."""
        d = self.approach(gaps, force)
        f = self.k_slice * np.clip(d[:, None, None] - gaps, 0.0, None)
        per_len = f / (FACE / WEAR_SLICES / self.cos_bb)
        out = np.zeros((WEAR_NODES, WEAR_SLICES))
        for k in range(WEAR_SLICES):
            m = self.on[:, :, k]
            tot = np.bincount(self.node[:, :, k][m], per_len[:, :, k][m], WEAR_NODES)
            cnt = np.bincount(self.node[:, :, k][m], minlength=WEAR_NODES)
            have = cnt > 0
            out[:, k] = np.interp(self.nodes, self.nodes[have], tot[have] / cnt[have])
        return out


_WEAR_CACHE: dict = {}


def _archard_flanks(wear_um: float, runin_nm: float) -> tuple[np.ndarray, np.ndarray]:
    """Normal wear depths (m) of the pinion and wheel flanks (nodes x face slices) when the
    pinion's deepest point has lost ``wear_um``, run in at pinion torque ``runin_nm``.

    Archard ``dh = k p ds``: a flank point crosses the Hertz band ``2a`` while the mate slides
    ``2a |v1 - v2| / v_i`` past it, so its depth per pass is ``k w |v1 - v2| / v_i`` (``p_mean
    2a = w``, the load per unit length of the contact line; the half-width cancels). ``w`` is
    the exact load sharing of the worn flanks at the run-in torque, recomputed after every
    step of ``WEAR_STEP_M``; each flank point keeps its own depth (its load depends on the
    mesh phase at which it meets its mate, so a helical flank wears unevenly across the face).
    Both flanks wear: the wheel's point ``z1 / z2`` times per pinion revolution.
    """
    key = (round(wear_um, 6), round(runin_nm, 3))
    if key not in _WEAR_CACHE:
        g = _WearGrid(np.arange(WEAR_PHASES) / WEAR_PHASES)
        force = runin_nm / PAIR.rb1
        hp = np.zeros((WEAR_NODES, WEAR_SLICES))
        hw = np.zeros_like(hp)
        target = wear_um * 1e-6
        while hp.max() < target - 1e-12:
            w = g.flank_load(g.gaps(hp + hw), force)
            rp, rw = w * g.slide_p[:, None], w * g.slide_w[:, None]
            kn = min(WEAR_STEP_M, target - hp.max()) / rp.max()
            hp, hw = hp + kn * rp, hw + kn * rw
        _WEAR_CACHE[key] = (hp, hw)
    return _WEAR_CACHE[key]


def _worn_te(u: np.ndarray, wear_um: float, runin_nm: float, torque_nm: float) -> np.ndarray:
    """Extra loaded TE (m) of the worn flanks at mesh phases ``u`` (one period) at the
    operating torque: the approach of the worn mesh minus that of the perfect one."""
    hp, hw = _archard_flanks(wear_um, runin_nm)
    g = _WearGrid(u)
    force = torque_nm / PAIR.rb1
    return g.approach(g.gaps(hp + hw), force) - g.approach(np.zeros(g.on.shape), force)


@njit(cache=False)
def _mesh_in_time(k: np.ndarray, e: np.ndarray, de: np.ndarray, load: float, m_e: float,
                  c: float, dt: float) -> np.ndarray:  # pragma: no cover (compiled)
    """Mesh force (N) of the one-sided mesh ``m_e d'' = W - F``,
    ``F = max(k(t) (d - e(t)) + c (d' - e'(t)), 0)`` while ``d > e`` (else 0), integrated by
    semi-implicit Euler from the static state; ``d`` the approach along the line of action."""
    n = k.size
    out = np.empty(n)
    d = e[0] + load / k[0]
    v = de[0]
    for i in range(n):
        gap = d - e[i]
        f = 0.0
        if gap > 0.0:
            f = k[i] * gap + c * (v - de[i])
            if f < 0.0:
                f = 0.0
        out[i] = f
        v += (load - f) / m_e * dt
        d += v * dt
    return out


def _band_limited(tab: np.ndarray, h_max: int) -> np.ndarray:
    """One period tabulated on a uniform grid, its Fourier series cut after harmonic ``h_max``."""
    c = np.fft.rfft(tab)
    c[h_max + 1:] = 0.0
    return np.fft.irfft(c, n=tab.size)


def _housing_mode(fs: float, fn: float, zeta: float):
    """Digital base-excited oscillator (relative response) by the bilinear transform."""
    wn = 2 * fs * math.tan(math.pi * fn / fs)
    return bilinear([-1.0, 0.0, 0.0], [1.0, 2 * zeta * wn, wn**2], fs=fs)


def _fir_response(x: np.ndarray, fs: float, h_of_f) -> np.ndarray:
    """Apply a frequency response ``h_of_f(f)`` (complex) to ``x`` by FFT.

    The record is generated with ``PAD_S`` of lead-in and lead-out that are tapered to zero
    before the transform, so the FFT's periodic wrap has no jump to ring on; the caller cuts
    the pads off afterwards.
    """
    f = np.fft.rfftfreq(x.size, 1.0 / fs)
    m = int(PAD_S * fs)
    ramp = 0.5 - 0.5 * np.cos(np.linspace(0.0, math.pi, m))
    xt = x.copy()
    xt[:m] *= ramp
    xt[-m:] *= ramp[::-1]
    return np.fft.irfft(np.fft.rfft(xt) * h_of_f(f), n=x.size)


@dataclass
class Case:
    x: np.ndarray  # sensor signal, m/s^2
    rpm: float
    torque_nm: float
    family: str
    truth: dict
    sensor_deg: float
    instance: int
    contact_lost: float = 0.0  # share of the time the teeth are apart (mesh force zero)


def generate(family: str, rng: np.random.Generator, seconds: float = 2.0,
             rpm: float | None = None, torque_nm: float | None = None,
             sensor_deg: float | None = None, extra: tuple[str, ...] = (),
             instance: int | None = None) -> Case:
    """One recording of ``family`` (and optionally ``extra`` families at once), random
    plausible parameters from ``rng``.

    ``instance`` seeds what makes one gearbox differ from the drawing (TE harmonics, damping,
    bearing stiffness, the housing's structure-noise mode); drawn from ``rng`` when not given.
    :func:`baseline_of` makes the healthy recording of the same instance.

    Returns
    -------
    Case   signal, operating point, family, the true parameters, sensor direction
    """
    if family not in FAMILIES or any(e not in FAMILIES for e in extra):
        raise ValueError(f"`family` must be one of {FAMILIES}, got {family!r} {extra!r}")
    kinds = {family, *extra} - {"clean"}
    p = PAIR
    if instance is None:
        instance = int(rng.integers(2**31))
    inst = np.random.default_rng(instance)
    rpm = float(rng.uniform(2400, 3600)) if rpm is None else rpm
    torque = float(rng.uniform(800, 2000)) if torque_nm is None else torque_nm
    if sensor_deg is None:
        sensor_deg = float(rng.uniform(35, 60)) if "friction" in kinds else 0.0
    fp = rpm / 60.0
    fs = FS * OVERSAMPLE  # everything is synthesised at this rate, then decimated to FS
    n_out = int(round(seconds * FS))
    pad = int(PAD_S * fs)
    n = n_out * OVERSAMPLE + 2 * pad
    t = np.arange(n) / fs
    truth: dict = {}

    # pinion angle (revolutions) against time; a speed fluctuation warps it
    rev = fp * t
    if "speed" in kinds:
        d, fs_ = rng.uniform(0.01, 0.02), rng.uniform(1.0, 3.0)
        rev = fp * (t + d / (2 * math.pi * fs_) * np.sin(2 * math.pi * fs_ * t))
        truth["speed"] = {"depth": d, "freq_hz": fs_}
    u = rev * Z1  # mesh cycles

    wear_um = rng.uniform(20, 60) if "wear" in kinds else 0.0
    # one mesh period tabulated finely, read at the (warped) mesh phase
    grid = np.linspace(0.0, 1.0, 1024, endpoint=False)
    length = _contact_lines(grid)
    wear_te = np.zeros_like(grid)
    if wear_um:
        runin = float(rng.uniform(max(torque, 1500.0), 3000.0))  # the load it wore at
        wear_te = _worn_te(grid, wear_um, runin, torque)
        truth["wear"] = {"max_depth_um": wear_um, "run_in_nm": runin}
    k_mean = C_PRIME * FACE * (0.75 * p.eps_a + 0.25)
    k_tab = k_mean * length / length.mean()
    frac = np.mod(u, 1.0) * grid.size
    i0 = np.floor(frac).astype(int) % grid.size
    wgt = frac - np.floor(frac)

    # harmonics of the mesh kept below 0.4 x the internal rate (the mesh rate at its fastest):
    # a worn profile's or the friction sign's steps have harmonics far above it, and read at
    # discrete times they would alias into the band (a continuous gearbox makes no such lines)
    h_max = int(0.4 * fs / (Z1 * fp * 1.03))

    def read(tab: np.ndarray) -> np.ndarray:
        tab = _band_limited(tab, h_max)
        return tab[i0] * (1 - wgt) + tab[(i0 + 1) % grid.size] * wgt

    w_static = torque / p.rb1  # transverse load along the line of action, N
    a1, a2 = inst.uniform(2.0, 5.0) * 1e-6, inst.uniform(0.5, 1.5) * 1e-6
    ph1, ph2 = inst.uniform(-math.pi, math.pi, 2)
    # unloaded separation of the flanks along the line of action (geometric TE, the worn
    # flanks' gap at this load, runout): the loaded TE is this plus the deflection W / k(t)
    te = read(wear_te)
    te += a1 * np.cos(2 * math.pi * u + ph1) + a2 * np.cos(4 * math.pi * u + ph2)
    if "runout" in kinds:
        e_r, phr = rng.uniform(10, 30) * 1e-6, rng.uniform(-math.pi, math.pi)
        # runout moves the pinion's centre: once per revolution along the line of action, and
        # the base-pitch timing of the teeth shifts by the same arc (phase modulation)
        te += e_r * np.sin(2 * math.pi * rev + phr)
        shift = e_r * np.cos(2 * math.pi * rev + phr) / p.pbt
        te += a1 * (np.cos(2 * math.pi * (u + shift) + ph1) - np.cos(2 * math.pi * u + ph1))
        truth["runout"] = {"pinion_um": e_r * 1e6}
    te -= te.mean()

    # equivalent mass of the pair in the line of action (solid discs, webbed wheel 0.63)
    mt = MN / math.cos(BETA)
    j1 = 0.5 * RHO * math.pi * FACE * (Z1 * mt / 2) ** 4
    j2 = 0.63 * 0.5 * RHO * math.pi * FACE * (Z2 * mt / 2) ** 4
    m_e = 1.0 / (p.rb1**2 / j1 + p.rb2**2 / j2)
    m1 = 0.9 * RHO * math.pi * FACE * (Z1 * mt / 2) ** 2
    zeta_m = inst.uniform(0.04, 0.08)
    zeta_b = inst.uniform(0.03, 0.05)
    kb = BEARING_N_M * inst.uniform(0.9, 1.1)
    f_structure = inst.uniform(3000, 5000)

    def bearing(f: np.ndarray) -> np.ndarray:  # bearing force / applied force on the pinion
        w = 2 * math.pi * f
        cb = 2 * zeta_b * math.sqrt(kb * m1)
        return (kb + 1j * w * cb) / (kb + 1j * w * cb - m1 * w**2)

    # the mesh in time: teeth push, never pull (contact is lost where the dynamic load would
    # exceed the static one, as it does near the mesh resonance at light load)
    k_t = read(k_tab)
    c_m = 2 * zeta_m * math.sqrt(k_mean * m_e)
    f_mesh = _mesh_in_time(k_t, te, np.gradient(te, 1.0 / fs), w_static, m_e, c_m, 1.0 / fs)
    contact_lost = float(np.mean(f_mesh[pad:-pad] <= 0.0))
    w_dyn = f_mesh - f_mesh.mean()
    a_loa = _fir_response(w_dyn, fs, bearing) / HOUSING_KG
    a_off = np.zeros(n)
    if "friction" in kinds:
        mu = rng.uniform(0.06, 0.12)
        # sign of sliding of each contact: + before the pitch point, - after; the net friction
        # force is mu x (load on the contacts before P - load on those after P)
        sgn_tab = _friction_sign(grid)
        f_fric = mu * f_mesh * read(sgn_tab)
        a_off = _fir_response(f_fric - f_fric.mean(), fs, bearing) / HOUSING_KG
        truth["friction"] = {"mu": mu}
    th = math.radians(sensor_deg)
    x = math.cos(th) * a_loa + math.sin(th) * a_off

    if "bearing" in kinds:
        x = x + _bearing_impacts(t, rev, fp, rng, truth, x.std())
    if "resonance" in kinds:
        fn, zeta, g = rng.uniform(2500, 7000), rng.uniform(0.01, 0.05), rng.uniform(0.8, 2.0)
        b, a = _housing_mode(fs, fn, zeta)
        x = x + g * lfilter(b, a, x)
        truth["resonance"] = {"freq_hz": fn, "damping_ratio": zeta, "gain": g}

    x = resample_poly(x, 1, OVERSAMPLE)[pad // OVERSAMPLE:pad // OVERSAMPLE + n_out]
    n = n_out
    # structure noise (broadband forcing through a 3-5 kHz housing mode) and sensor noise
    b, a = _housing_mode(FS, f_structure, 0.05)
    s_noise = lfilter(b, a, rng.normal(size=n))
    x = x + 0.03 * x.std() * s_noise / max(s_noise.std(), 1e-30)
    x = x + rng.normal(scale=0.1 * x.std(), size=n)
    return Case(x=x, rpm=rpm, torque_nm=torque, family=family, truth=truth,
                sensor_deg=sensor_deg, instance=instance, contact_lost=contact_lost)


def baseline_of(case: Case, seed: int = 0, seconds: float = 2.0) -> Case:
    """The healthy recording of ``case``'s gearbox instance at its operating point and sensor
    direction (other noise: a recording made earlier)."""
    return generate("clean", np.random.default_rng(seed), seconds=seconds, rpm=case.rpm,
                    torque_nm=case.torque_nm, sensor_deg=case.sensor_deg,
                    instance=case.instance)


def _friction_sign(u: np.ndarray, n_face: int = 256) -> np.ndarray:
    """Net sliding direction of the loaded contacts at mesh phase ``u`` (-1..1)."""
    p = PAIR
    w = (np.arange(n_face) + 0.5) / n_face
    out = np.zeros_like(u)
    total = np.zeros_like(u)
    jmax = int(math.ceil(p.eps_a + p.eps_b)) + 1
    for j in range(-jmax, jmax + 1):
        s = ((u[:, None] + j) - p.eps_b * w[None, :]) * p.pbt
        on = (s >= 0) & (s <= p.path)
        out += np.where(on, np.sign(p.s_pitch - s), 0.0).sum(axis=1)
        total += on.sum(axis=1)
    return out / np.maximum(total, 1)


def _bearing_impacts(t: np.ndarray, rev: np.ndarray, fp: float, rng: np.random.Generator,
                     truth: dict, level: float) -> np.ndarray:
    """McFadden & Smith (1984): impacts at the defect rate with 1-2 % slip jitter, each ringing
    a structural mode; an inner-race defect's impacts are modulated by the load zone once per
    revolution (Stribeck load distribution, ``q = (1 - cos(theta) / (2 eps))^1.11``)."""
    inner = bool(rng.integers(0, 2))
    # a tapered roller bearing of 18 rollers, pitch 110 mm, roller 16 mm, contact 15 deg
    nb, dp, d, ca = 18, 0.110, 0.016, math.radians(15.0)
    r = d / dp * math.cos(ca)
    order = nb / 2 * (1 + r) if inner else nb / 2 * (1 - r)
    f_d = order * fp
    fr, zeta = rng.uniform(2000, 10000), rng.uniform(0.02, 0.06)
    jitter = rng.uniform(0.01, 0.02)
    n_imp = int(t[-1] * f_d) + 2
    gaps = (1.0 + jitter * rng.standard_normal(n_imp)) / f_d
    times = np.cumsum(gaps) - gaps[0] * rng.uniform()
    out = np.zeros_like(t)
    dt = t[1] - t[0]
    n_ring = int(8.0 / (zeta * 2 * math.pi * fr) / dt) + 1
    tau = np.arange(n_ring) * dt
    ring = np.exp(-zeta * 2 * math.pi * fr * tau) * np.sin(2 * math.pi * fr * tau)
    amp = rng.uniform(1.0, 2.5) * level
    for ti in times:
        k = int(ti / dt)
        if k < 0 or k >= t.size:
            continue
        a = amp
        if inner:
            theta = 2 * math.pi * np.interp(ti, t, rev)
            a *= max(0.0, 1 - math.cos(theta) / (2 * 0.5)) ** 1.11 / 2.0 ** 1.11
        m = min(n_ring, t.size - k)
        out[k:k + m] += a * ring[:m]
    truth["bearing"] = {"order": order, "race": float(inner), "ring_hz": fr,
                        "damping_ratio": zeta}
    return out
