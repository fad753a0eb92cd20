"""The second floor: what each frame of reference sees of modes q(t) = e^{λt}P(Ωt).

From P's harmonics (mass-weighted, θ-mean mass) come:
- ``frequency_hz``: |λ|/2π with λ at P's dominant harmonic, the frequency the coordinates that hold
  most of the mode's energy vibrate at (what the frozen analysis approximates; Table 4 at rest);
- ``rotating_hz``: the same with the shaft's lateral DOFs seen in the rotating frame;
- ``stationary_hz``: the frequencies the shaft sees in the fixed frame (a bearing, the casing): each
  harmonic holding at least STATIONARY_SHARE of the shaft's content, strongest first; empty where
  the mode leaves the shaft at rest (blade-blade modes of nodal diameter 2 and more);
- the energy of each DOF, the whirl ratio and the blades' nodal diameter.

``frame_frequencies``, ``per_dof_energy``, ``whirl_ratios`` and ``nodal_diameters`` read them from
samples of P (any method); ``rotating_frame_content`` gives the same in closed form from
rotating-frame eigenpairs (a whole Campbell diagram's at once, ``diagram``).
"""

from __future__ import annotations

import copy

import numpy as np
import scipy.sparse

from ...model.assembly import RotorModel
from ...solvers.modal.eigen import as_real, real_times
from ...solvers.modal.periodic_modes import PeriodicModes, basis_at, harmonic_content, times_transpose
from ...solvers.modal.rotating_frame import to_rotating_frame
from .solve import lateral_pairs

STATIONARY_SHARE = 0.05


def frame_frequencies(modes: PeriodicModes, model: RotorModel, mean_mass: np.ndarray):
    """rotating_hz (m,) and stationary_hz (m, c) padded with NaN, and the shaft's share of each mode."""
    pairs = lateral_pairs(model)
    speed = np.broadcast_to(modes.speed, modes.exponent.shape)   # one per mode where they come from many speeds
    mean_mass = scipy.sparse.csr_matrix(mean_mass)
    k, content = harmonic_content(to_rotating_frame(modes, pairs).periodic, mean_mass)
    # P's harmonics sit within a few of the representative: k in FFT order covers -S/2 .. S/2 - 1
    rotating = np.abs(modes.exponent + 1j * k[np.argmax(content, axis=1)] * speed) / (2 * np.pi)
    shaft = model.dofs.part == "shaft"
    _, total = harmonic_content(modes.periodic, mean_mass)
    on_shaft = total
    if not shaft.all():   # a rotor without blades is all shaft
        on_shaft_only = scipy.sparse.diags(shaft.astype(float))
        _, on_shaft = harmonic_content(modes.periodic, on_shaft_only @ mean_mass @ on_shaft_only)
    share = on_shaft.sum(axis=1) / total.sum(axis=1)
    lists = []
    for i in range(len(modes.exponent)):
        strong = np.flatnonzero(on_shaft[i] >= STATIONARY_SHARE * on_shaft[i].sum())
        strong = strong[np.argsort(-on_shaft[i, strong])]
        found = []
        for f in np.abs(modes.exponent[i] + 1j * k[strong] * speed[i]) / (2 * np.pi):
            if all(abs(f - g) > 1e-9 * f for g in found):
                found.append(float(f))
        lists.append(found)
    width = max((len(x) for x in lists), default=0)
    stationary = np.full((len(lists), max(width, 1)), np.nan)
    for i, x in enumerate(lists):
        stationary[i, :len(x)] = x
    return rotating, stationary, share


def per_dof_energy(modes: PeriodicModes, mass_harmonics: np.ndarray | None, frozen_mass: np.ndarray | None):
    """The mass-weighted content of each DOF, averaged over a turn: Re(P̄ ⊙ M(θ)P), (m, n)."""
    periodic = modes.periodic
    if frozen_mass is not None:
        return np.real(np.conj(periodic[:, 0]) * times_transpose(periodic[:, 0], frozen_mass))
    # M(θ_j) P_j = Σ_h b_h(θ_j) M_h P_j: one sparse product per harmonic, all samples at once
    basis = np.array([basis_at(angle) for angle in modes.angles])   # (S, h)
    weighted = sum(basis[None, :, h, None] * times_transpose(periodic, mass_harmonics[h])
                   for h in range(len(mass_harmonics)) if abs(mass_harmonics[h]).max() > 0)
    return np.mean(np.real(np.conj(periodic) * weighted), axis=1)


def whirl_ratios(modes: PeriodicModes, model: RotorModel) -> np.ndarray:
    """+1 forward circular, -1 backward, from the shaft's X, Y content in the fixed frame, all harmonics.

    A harmonic whose frequency Im λ + kΩ is negative whirls the other way round.
    """
    dofs = model.dofs
    shaft = dofs.part == "shaft"
    s = modes.periodic.shape[1]
    c = np.fft.fft(modes.periodic, axis=1) / s
    k = np.fft.fftfreq(s, 1.0 / s)
    x, y = c[:, :, shaft & (dofs.kind == "X")], c[:, :, shaft & (dofs.kind == "Y")]
    forward = np.sum(np.abs(x + 1j * y) ** 2, axis=2)
    backward = np.sum(np.abs(x - 1j * y) ** 2, axis=2)
    sign = np.sign(modes.exponent.imag[:, None] + k[None, :] * np.broadcast_to(modes.speed, modes.exponent.shape)[:, None])
    net = np.sum(sign * (forward - backward), axis=1)
    norm = np.sum(forward + backward, axis=1)
    return np.divide(net, norm, out=np.zeros_like(net), where=norm > 0)


def nodal_diameters(modes: PeriodicModes, model: RotorModel) -> np.ndarray:
    """The dominant circumferential wave number of the blades' motion, 0 … N_b/2 (-1 without blades or with one).

    With several stages, that of the stage whose blades move most in the mode, over its own blades.
    """
    n_modes = len(modes.exponent)
    dofs = model.dofs
    best, energy = np.full(n_modes, -1), np.full(n_modes, -np.inf)
    first = 0
    for k, stage in enumerate(model.system.stages, 1):
        blades = stage.blades.blades
        n_blades = len(blades)
        numbers = range(first + 1, first + n_blades + 1)
        first += n_blades
        if n_blades < 2:
            continue
        angles = np.deg2rad([b.angle_deg for b in blades])
        per_blade = np.array([modes.periodic[:, :, (dofs.part == "blade") & (dofs.number == b)]
                              for b in numbers])                   # (blade, mode, sample, coordinate)
        waves = np.arange(n_blades)
        phase = np.exp(-1j * np.outer(waves, angles))                 # (wave, blade)
        content = np.sum(np.abs(np.einsum("wb,bmjc->wmjc", phase, per_blade)) ** 2, axis=(2, 3))
        folded = np.minimum(waves, n_blades - waves)
        strength = np.zeros((n_blades // 2 + 1, content.shape[1]))
        np.add.at(strength, folded, content)
        total = strength.sum(axis=0)
        larger = total > energy
        best[larger], energy[larger] = np.argmax(strength, axis=0)[larger], total[larger]
    return best


def blade_only_content(shapes: np.ndarray, exponent: np.ndarray, diameter: np.ndarray, mean_mass) -> dict:
    """What the samples of P(θ) would say of a cyclic split's blade-only modes (shapes (n, m)), in closed form:
    P is φ at every angle, on the blades' DOFs alone, whose mass blocks the split found constant and coupled
    to nothing else, so that the energy of each DOF is Re(φ̄ ⊙ M̄φ) (M̄ the θ-mean mass); the shaft stays at
    rest (no frequency seen from it, no whirl), and the blades' frame sees |λ|."""
    energy = np.real(np.conj(shapes) * (scipy.sparse.csr_matrix(mean_mass) @ shapes)).T
    m = len(exponent)
    return {"energy": energy, "whirl_ratio": np.zeros(m), "rotating_hz": np.abs(exponent) / (2 * np.pi),
            "stationary_hz": np.full((m, 1), np.nan), "shaft_share": np.zeros(m), "nodal_diameter": diameter}


# ----------------------------------------------------------------------------- rotating frame, closed form
class HarmonicWeight:
    """Re(c_hᴴ W c_h) for P(θ) = R(θ)φ's three harmonics (c₋₁, c₀, c₁) of rotating-frame vectors φ, W sparse
    symmetric: each harmonic lives on its own DOFs, so that only W's blocks there enter.

    A pair (a, b) turned by θ is e^{iθ}(a + ib)/2 (1, -i) + e^{-iθ}(a - ib)/2 (1, i); the DOFs outside the
    pairs (axial, torsional, blades) keep harmonic 0. So c₀ is φ off the pairs, and c_{∓1} is z = (a ∓ ib)/2
    at each pair's x place and sz at its y place (s = ±i): c_hᴴ W c_h = zᴴ W_h z with the pairs' Hermitian
    W_h = W_xx + sW_xy + s̄W_yx + W_yy, made once."""

    def __init__(self, weight, pairs: np.ndarray):
        weight = weight.toarray() if scipy.sparse.issparse(weight) else np.asarray(weight)   # its blocks cut dense
        self.pairs = pairs
        self.single = np.setdiff1d(np.arange(weight.shape[0]), pairs.ravel())
        self.outside = scipy.sparse.csr_matrix(weight[np.ix_(self.single, self.single)])
        x, y = pairs[:, 0], pairs[:, 1]
        xx, xy, yx, yy = (weight[np.ix_(r, c)] for r in (x, y) for c in (x, y))
        self.on_pairs = tuple(scipy.sparse.csr_matrix(xx + yy + s * xy + np.conj(s) * yx) for s in (1j, -1j))

    def on_dofs(self, kept: np.ndarray) -> "HarmonicWeight":
        """W on the DOFs ``kept`` alone (a DOF mask holding every pair; W's rows and columns off it zeroed): the
        pairs' blocks stay W's own (shared), so that c∓1's energies are W's; c₀'s block is cut to the DOFs kept
        off the pairs (see centre_energies)."""
        if not kept[self.pairs].all():
            raise ValueError("the kept DOFs must hold every pair")
        restricted = copy.copy(self)
        inside = kept[self.single]
        restricted.single = self.single[inside]
        restricted.outside = self.outside[inside][:, inside]
        return restricted

    def centre_energies(self, vectors: np.ndarray) -> np.ndarray:
        """(m,): the energies of c₀ (φ off the pairs) for each column φ."""
        single = vectors[self.single]
        return column_inner(single, real_times(self.outside, single))

    def energies(self, vectors: np.ndarray) -> np.ndarray:
        """(3, m): the energies of c₋₁, c₀, c₁ for each column φ."""
        out = np.empty((3, vectors.shape[1]))
        out[1] = self.centre_energies(vectors)
        a, b = vectors[self.pairs[:, 0]], vectors[self.pairs[:, 1]]
        for h, sign, weight in ((0, -1.0, self.on_pairs[0]), (2, 1.0, self.on_pairs[1])):
            z = 0.5 * (a + sign * 1j * b)
            out[h] = column_inner(z, weight @ z)
        return out


def column_inner(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Re(x_jᴴ y_j) of each column pair, on the real views (as_real): no conjugated copy of x, whose
    megabyte-sized temporaries cost the diagram's description more in page faults than in arithmetic."""
    parts = np.einsum("ij,ij->j", as_real(x), as_real(y))
    return parts[0::2] + parts[1::2]


def fixed_frame_exponents(lam: np.ndarray, vectors: np.ndarray, speed: np.ndarray, mean_mass: HarmonicWeight):
    """Rotating-frame eigenpairs (λ, φ) with Im λ ≥ 0 as exponents in the model's coordinates: λ + idΩ with
    d the dominant (θ-mean-mass weighted) harmonic of R(θ)φ, conjugated where its frequency comes out
    negative (what the conjugate eigenpair gives). Returns (exponent, conjugated, the harmonics' energies)."""
    energies = mean_mass.energies(vectors)
    # ties go to harmonic 0 first, then 1, then -1: the order of the sampled FFT's harmonics
    dominant = np.array([0, 1, -1])[np.argmax(energies[[1, 2, 0]], axis=0)]
    exponent = lam + 1j * dominant * speed
    conjugated = (exponent.imag < 0.0) & (lam.imag > 0.0)
    return np.where(conjugated, np.conj(exponent), exponent), conjugated, energies


def rotating_frame_content(lam: np.ndarray, vectors: np.ndarray, speed: np.ndarray, total: np.ndarray,
                           model: RotorModel, rotating_mass, shaft_mass: HarmonicWeight | None) -> dict:
    """What describe_modes takes from the samples of P(θ) = R(θ)φ, in closed form from φ and P's three
    harmonics (rotating-frame eigenpairs (λ, φ), Im λ ≥ 0; ``total``: the harmonics' θ-mean-mass energies from
    fixed_frame_exponents, ``shaft_mass`` the θ-mean mass on the shaft's DOFs alone (HarmonicWeight.on_dofs of
    the θ-mean mass's, whose pairs' blocks it shares), None where the rotor is
    all shaft).

    - the energy of a group of DOFs made of whole pairs (all that the shares sum) is the same at
      every angle, φ_Gᴴ(M̃φ)_G with M̃ = RᵀM(θ)R the rotating-frame mass: Re(φ̄ ⊙ M̃φ) stands for
      the per-DOF energy;
    - rotating_hz is |λ|/2π (P seen in the rotating frame is φ, one harmonic); the frequencies the
      shaft shows are |λ + ihΩ| of its harmonics h = -1, 0, 1;
    - a pair's harmonic 1 whirls forward as a + ib, its harmonic -1 backward as a - ib;
    - the blades (harmonic 0) move as φ at every angle: one sample tells their nodal diameters.
    Conjugating a mode (fixed_frame_exponents) changes none of these; its shape is conjugated by the caller.
    """
    pairs = lateral_pairs(model)
    weighted = as_real(real_times(rotating_mass, vectors))
    weighted *= as_real(vectors)   # Re(φ̄ ⊙ M̃φ) = re·re + im·im, in place
    energy = (weighted[:, 0::2] + weighted[:, 1::2]).T
    on_shaft = total
    if shaft_mass is not None:   # the pairs are the shaft's: only c₀'s energy differs from the whole rotor's
        on_shaft = np.stack([total[0], shaft_mass.centre_energies(vectors), total[2]])
    share = on_shaft.sum(axis=0) / total.sum(axis=0)
    seen = np.abs(lam[None, :] + 1j * np.array([-1, 0, 1])[:, None] * speed[None, :]) / (2 * np.pi)   # (3, m)
    # the harmonics holding STATIONARY_SHARE of the shaft's content, strongest first, each frequency once
    strength = np.where(on_shaft >= STATIONARY_SHARE * on_shaft.sum(axis=0), on_shaft, -np.inf)
    order = np.argsort(-strength, axis=0)
    found = np.where(np.isfinite(np.take_along_axis(strength, order, axis=0)), np.take_along_axis(seen, order, axis=0),
                     np.nan)
    repeated = np.zeros(found.shape, dtype=bool)
    for j in (1, 2):
        repeated[j] = np.any(np.abs(found[j] - found[:j]) <= 1e-9 * found[j], axis=0)
    found[repeated] = np.nan
    stationary = np.take_along_axis(found, np.argsort(np.isnan(found), axis=0, kind="stable"), axis=0)
    width = max(1, int(np.isfinite(stationary).sum(axis=0).max(initial=0)))
    xy = pairs[0::2]   # the rows alternate the nodes' (X, Y) and (θX, θY)
    forward = np.sum(np.abs(vectors[xy[:, 0]] + 1j * vectors[xy[:, 1]]) ** 2, axis=0)
    backward = np.sum(np.abs(vectors[xy[:, 0]] - 1j * vectors[xy[:, 1]]) ** 2, axis=0)
    net = np.sign(lam.imag + speed) * forward - np.sign(lam.imag - speed) * backward
    norm = forward + backward
    one_sample = PeriodicModes(lam, vectors.T[:, None, :], 0.0)
    return {"energy": energy, "whirl_ratio": np.divide(net, norm, out=np.zeros_like(net), where=norm > 0),
            "rotating_hz": np.abs(lam) / (2 * np.pi), "stationary_hz": stationary[:width].T, "shaft_share": share,
            "nodal_diameter": nodal_diameters(one_sample, model)}
