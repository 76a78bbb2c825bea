"""A third reference for worn-gear transmission error and for tooth friction, sharing no code
with ``simulator/`` or ``tests/independent_gearbox.py``.

GearWatch's simulator and the independent generator disagree on what Archard wear does to the
mesh harmonics and on how large the friction lines are. This script computes both quantities
a third way, the way the wear literature does (Flodin & Andersson, Wear 207, 1997; Bajpai,
Kahraman & Anderson, J. Tribology 126, 2004):

Wear
* the helical pair's contact lines discretised in face slices; each slice of each tooth pair is
  a Winkler spring of stiffness ``c dw`` (``c`` per unit face width, so the mean mesh stiffness
  is ISO 6336-1's ``c_gamma b``);
* quasi-static load sharing at every mesh phase: the approach ``delta`` with
  ``sum c dw max(delta - g_i, 0) = W``, ``g_i`` the combined (pinion + wheel) worn gap of the
  contact along the transverse line of action, ``W = T / r_b1``;
* Archard: a flank point's depth per pass is ``k w |v1 - v2| / v_i`` (``w`` load per unit length
  of contact; the Hertz half-width cancels: ``p_mean 2a = w``), the pinion's point once per
  pinion revolution, the wheel's ``z1 / z2`` times; depth a function of profile and face
  position, integrated in small steps with the load sharing recomputed from the worn gaps
  (run in at the design torque) until the pinion's maximum depth reaches ``h``;
* the loaded TE ``delta(u)`` of the worn mesh at the operating torque, minus that of the
  perfect involutes, and its mesh-harmonic amplitudes.

Friction
* Coulomb friction ``mu`` times each contact's load from the same load sharing, its direction
  reversing at the pitch point; the net off-line force and the friction moments on both gears,
  their mesh harmonics per 1000 N m.

Usage: python bench/wear_te_reference.py [--torque T] [--design T] [--depths 20,40,55.5]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

Z1, Z2 = 36, 90
MN, BETA, ALPHA_N, FACE = 7e-3, math.radians(26.0), math.radians(20.0), 0.070
C_PRIME = 14.0e9  # N/m per m of face, single pair (ISO 6336-1 c' = 14 N/(mm um))

AT = math.atan(math.tan(ALPHA_N) / math.cos(BETA))
MT = MN / math.cos(BETA)
R1, R2 = Z1 * MT / 2, Z2 * MT / 2
RB1, RB2 = R1 * math.cos(AT), R2 * math.cos(AT)
PBT = 2 * math.pi * RB1 / Z1
T1T2 = (R1 + R2) * math.sin(AT)  # transverse line of action between the tangent points
S_A = T1T2 - math.sqrt((R2 + MN) ** 2 - RB2**2)  # start of contact, from T1 (wheel tip)
S_E = math.sqrt((R1 + MN) ** 2 - RB1**2)  # end of contact (pinion tip)
S_P = RB1 * math.tan(AT)
EPS_A = (S_E - S_A) / PBT
EPS_B = FACE * math.sin(BETA) / (math.pi * MN)
BETA_B = math.atan(math.tan(BETA) * math.cos(AT))
C_GAMMA = C_PRIME * (0.75 * EPS_A + 0.25)


class Mesh:
    """Contacts of the pair on a (mesh phase x pair x face slice) grid, flank nodes in
    (profile x face)."""

    def __init__(self, n_u: int = 256, n_w: int = 48, n_q: int = 241) -> None:
        self.u = np.arange(n_u) / n_u
        self.w = (np.arange(n_w) + 0.5) / n_w
        self.q = np.linspace(0.0, EPS_A, n_q)  # flank node: path coordinate (base pitches)
        jmax = int(math.ceil(EPS_A + EPS_B)) + 1
        j = np.arange(-jmax, jmax + 1)
        # path coordinate of pair j at face position w: q = u + j - eps_b w (0..eps_a loaded)
        q = self.u[:, None, None] + j[None, :, None] - EPS_B * self.w[None, None, :]
        self.on = (q >= 0) & (q <= EPS_A)
        self.qc = np.clip(q, 0.0, EPS_A)
        self.k = C_GAMMA * FACE / EPS_A / n_w  # one slice of one pair, N/m (mean = c_gamma b)
        s = S_A + self.q * PBT
        v1, v2 = s, (T1T2 - s) * Z1 / Z2  # rolling speeds / w1 (radii of curvature)
        self.slide_p = np.abs(v1 - v2) / v1
        self.slide_w = np.abs(v1 - v2) / v2 * Z1 / Z2  # z1/z2 passes per pinion revolution
        self.sign = np.sign(S_P - (S_A + self.qc * PBT))  # sliding direction, + before P

    def gaps(self, depth: np.ndarray) -> np.ndarray:
        """Gap (m, transverse) of every contact for normal depth ``depth`` (n_q, n_w)."""
        g = np.empty(self.on.shape)
        for k in range(self.w.size):
            g[:, :, k] = np.interp(self.qc[:, :, k], self.q, depth[:, k])
        return g / math.cos(BETA_B)

    def balance(self, gaps: np.ndarray, force: float) -> tuple[np.ndarray, np.ndarray]:
        """Approach delta (n_u,) and contact loads (N, per slice) by bisection."""
        g = np.where(self.on, gaps, np.inf)
        lo = g.min(axis=(1, 2))
        hi = lo + force / self.k
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            f = (self.k * np.clip(mid[:, None, None] - g, 0.0, None)).sum(axis=(1, 2))
            big = f > force
            hi = np.where(big, mid, hi)
            lo = np.where(big, lo, mid)
        d = 0.5 * (lo + hi)
        return d, self.k * np.clip(d[:, None, None] - g, 0.0, None)

    def flank_load(self, load: np.ndarray) -> np.ndarray:
        """Load per unit contact length (N/m) at each flank node (n_q, n_w): the contact at
        (q, w) is met once per revolution at phase u = q + eps_b w (mod 1)."""
        per_len = load / (FACE / self.w.size / math.cos(BETA_B))
        out = np.zeros((self.q.size, self.w.size))
        cnt = np.zeros_like(out)
        for k in range(self.w.size):
            m = self.on[:, :, k]
            idx = np.clip(np.rint(self.qc[:, :, k][m] / EPS_A * (self.q.size - 1)).astype(int),
                          0, self.q.size - 1)
            np.add.at(out[:, k], idx, per_len[:, :, k][m])
            np.add.at(cnt[:, k], idx, 1)
        # nodes no sample fell on: from their neighbours
        for k in range(self.w.size):
            have = cnt[:, k] > 0
            out[:, k] = np.interp(self.q, self.q[have], out[have, k] / cnt[have, k])
        return out


def archard(mesh: Mesh, h_max: float, design_nm: float, step: float = 2e-6):
    """Self-consistent Archard wear of both flanks until the pinion's maximum depth is h_max."""
    hp = np.zeros((mesh.q.size, mesh.w.size))
    hw = np.zeros_like(hp)
    force = design_nm / RB1
    while hp.max() < h_max - 1e-12:
        _, load = mesh.balance(mesh.gaps(hp + hw), force)
        wl = mesh.flank_load(load)
        rp = wl * mesh.slide_p[:, None]
        rw = wl * mesh.slide_w[:, None]
        kn = min(step, h_max - hp.max()) / rp.max()
        hp, hw = hp + rp * kn, hw + rw * kn
    return hp, hw


def harmonics(x: np.ndarray, n: int = 5) -> np.ndarray:
    c = np.fft.rfft(x) / x.size * 2
    return np.abs(c[1:n + 1])


def te(mesh: Mesh, depth: np.ndarray, torque: float) -> np.ndarray:
    d, _ = mesh.balance(mesh.gaps(depth), torque / RB1)
    return d


def linear_mean_te(mesh: Mesh, depth: np.ndarray) -> np.ndarray:
    """The small-deviation approximation: the gap averaged over the loaded contacts."""
    g = mesh.gaps(depth)
    return np.where(mesh.on, g, 0.0).sum(axis=(1, 2)) / mesh.on.sum(axis=(1, 2))


def friction(mesh: Mesh, torque: float, mu: float):
    _, load = mesh.balance(np.zeros(mesh.on.shape), torque / RB1)
    f_off = mu * (load * mesh.sign).sum(axis=(1, 2))
    s = S_A + mesh.qc * PBT
    m_p = mu * (load * mesh.sign * s).sum(axis=(1, 2))  # arm of the pinion: s from T1
    m_w = mu * (load * mesh.sign * (T1T2 - s)).sum(axis=(1, 2))
    return f_off, m_p, m_w


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--torque", type=float, default=1642.0)
    ap.add_argument("--design", type=float, default=None,
                    help="run-in torque (default: the operating torque)")
    ap.add_argument("--depths", default="20,40,55.5")
    ap.add_argument("--mu", type=float, default=0.1)
    a = ap.parse_args()
    design = a.torque if a.design is None else a.design
    mesh = Mesh()
    print(f"eps_alpha {EPS_A:.3f}  eps_beta {EPS_B:.3f}  c_gamma {C_GAMMA / 1e9:.1f} N/(mm um)  "
          f"pitch point at {(S_P - S_A) / (S_E - S_A):.3f} of the path")
    e0 = te(mesh, np.zeros((mesh.q.size, mesh.w.size)), a.torque)
    print(f"unworn loaded TE at {a.torque:.0f} N m: mean {e0.mean() * 1e6:.2f} um, "
          f"h1-h5 {np.round(harmonics(e0) * 1e6, 3)} um")
    for h_um in [float(x) for x in a.depths.split(",")]:
        hp, hw = archard(mesh, h_um * 1e-6, design)
        ew = te(mesh, hp + hw, a.torque)
        lin = linear_mean_te(mesh, hp + hw)
        prof = hp.mean(axis=1) * 1e6
        print(f"h = {h_um:.1f} um (run in at {design:.0f} N m): pinion depth at A/P/E "
              f"{prof[0]:.1f}/{np.interp((S_P - S_A) / PBT, mesh.q, prof):.1f}/{prof[-1]:.1f} um, "
              f"wheel at A/E {hw.mean(axis=1)[0] * 1e6:.1f}/{hw.mean(axis=1)[-1] * 1e6:.1f} um, "
              f"face spread {np.ptp(hp, axis=1).max() * 1e6:.2f} um")
        print(f"   wear TE (load balance)  h1-h5 {np.round(harmonics(ew - e0) * 1e6, 3)} um")
        print(f"   wear TE (linear mean)   h1-h5 {np.round(harmonics(lin) * 1e6, 3)} um")
    f, mp, mw = friction(mesh, 1000.0, a.mu)
    print(f"friction at mu {a.mu}, per 1000 N m: off-line force mean {f.mean():.1f} N, "
          f"h1-h5 {np.round(harmonics(f), 1)} N; pinion moment h1-h3 "
          f"{np.round(harmonics(mp, 3), 2)} N m, wheel {np.round(harmonics(mw, 3), 2)} N m")


if __name__ == "__main__":
    main()
