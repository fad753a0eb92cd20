"""Cyclic symmetry of tuned bladed stages: the blades' nodal-diameter (ND) coordinates and the split they allow.

A stage of N blades at angles α_b, blade b with coordinates η_b (n_b of them, in the frame of its
own root), is written in collective coordinates c_g by the real discrete Fourier transform
η_b = Σ_g F_gb c_g: F's rows are 1/√N (ND 0), √(2/N) cos nα_b and √(2/N) sin nα_b (ND n,
1 ≤ n < N/2) and (-1)^b/√N (ND N/2, N even), orthogonal where the blades are evenly spaced (checked).
The change is constant, so the equations in c are the model's turned by an orthogonal matrix.

Where the stage is tuned (identical blades), a blade's coupling to its disk node holding the
harmonics 0 and ±1 of θ + α_b only (kinematics.py), the sum over blades leaves the coordinates of
ND 2 … N/2 coupled to nothing: each of them is the blade on a root held still, the same block for
all N − 3. This is checked on the turned matrices (every harmonic of M, D, K, relative to the blade
block, to CYCLIC_TOLERANCE), never assumed: a mistuned stage fails it and is left whole.

What is left (the "hub problem": the model's other DOFs, the ND 0 and ND 1 coordinates) is an
ordinary linear time-periodic system. Turning each ND 1 (cos, sin) pair by θ gives the fixed-frame
multi-blade (Coleman) coordinates a cos(θ + α_b) + b sin(θ + α_b), in which it is constant where
the rest of the model is constant in the fixed frame (anisotropic bearings, but no eccentric disk);
the caller checks that with rotating_frame.rotating_frame_variation on ``coleman_pairs``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse

from .eigen import quadratic_eigenproblem
from .periodic_modes import PeriodicModes

# a stage is split where its ND ≥ 2 coordinates' coupling to anything else, their blocks' θ-varying terms and
# the differences between their blocks are below this share of the blade block's largest entry
CYCLIC_TOLERANCE = 1e-9
# the wave matrix must be orthogonal to this (evenly spaced blades)
SPACING_TOLERANCE = 1e-12


@dataclass(frozen=True)
class BladeStage:
    """One stage's blades: ``dofs`` (N, n_b), the model index of blade b's local coordinate j; ``angles`` (N,), rad."""

    dofs: np.ndarray
    angles: np.ndarray

    @property
    def count(self) -> int:
        return len(self.angles)


@dataclass(frozen=True)
class Waves:
    """The real DFT of a stage: ``matrix`` F (N × N, row g a collective coordinate), each row's ``diameter``
    (ND, 0 … N/2) and ``sine`` (True for the sin nα_b rows)."""

    matrix: np.ndarray
    diameter: np.ndarray
    sine: np.ndarray


def waves(angles: np.ndarray) -> Waves | None:
    """The wave matrix of blades at these angles; None where it is not orthogonal (unevenly spaced blades)."""
    n = len(angles)
    rows, diameter, sine = [np.full(n, 1.0 / np.sqrt(n))], [0], [False]
    for nd in range(1, (n - 1) // 2 + 1):
        rows += [np.sqrt(2.0 / n) * np.cos(nd * angles), np.sqrt(2.0 / n) * np.sin(nd * angles)]
        diameter += [nd, nd]
        sine += [False, True]
    if n % 2 == 0 and n > 1:
        rows.append(np.cos(n // 2 * angles) / np.sqrt(n))
        diameter.append(n // 2)
        sine.append(False)
    matrix = np.array(rows)
    if np.abs(matrix @ matrix.T - np.eye(n)).max() > SPACING_TOLERANCE:
        return None
    return Waves(matrix, np.array(diameter), np.array(sine))


@dataclass(frozen=True)
class StageSplit:
    """A split stage: its ``waves``, the ``slots`` (N, n_b) of collective coordinate g's entries (the model
    indices the blades' coordinates held, reused), and the blade block's M, D, K (n_b × n_b) at the speed."""

    stage: int
    waves: Waves
    slots: np.ndarray
    blade: tuple[np.ndarray, np.ndarray, np.ndarray]

    @property
    def blade_only(self) -> np.ndarray:
        """The rows g of ND 2 and more."""
        return np.flatnonzero(self.waves.diameter >= 2)


@dataclass(frozen=True)
class CyclicSplit:
    """The model's equations in collective coordinates c (q = T c, T orthogonal) and what they split into.

    ``hub`` are the slots (indices of c) of the hub problem, ``hub_harmonics`` its M, D, K θ-harmonics
    (5, r, r) each, dense; ``coleman_pairs`` (p, 2) the ND 1 (sin, cos) slot pairs in the hub problem's
    indices, whose turn by θ (rotating_frame: q = R(θ)p) gives the fixed-frame multi-blade coordinates;
    ``stages`` the split stages; ``residual`` the largest relative coupling the check found.
    """

    transform: scipy.sparse.csr_matrix
    hub: np.ndarray
    hub_harmonics: tuple[np.ndarray, np.ndarray, np.ndarray]
    coleman_pairs: np.ndarray
    stages: tuple[StageSplit, ...]
    residual: float

    def hub_index(self, slots: np.ndarray) -> np.ndarray:
        """The hub problem's indices of model slots (all in the hub)."""
        where = np.full(self.transform.shape[0], -1)
        where[self.hub] = np.arange(len(self.hub))
        out = where[slots]
        if np.any(out < 0):
            raise ValueError("slots outside the hub problem")
        return out


def transform(n: int, stages: list[tuple[BladeStage, Waves]]) -> scipy.sparse.csr_matrix:
    """T (n × n, orthogonal): q = T c, the blades' coordinates from the collective ones, identity elsewhere."""
    inside = np.zeros(n, dtype=bool)
    rows, cols, values = [], [], []
    for stage, w in stages:
        # η_{b,j} = Σ_g F_gb c_{g,j}: the slot of (g, j) is the index blade g's coordinate j held
        b, g = np.meshgrid(np.arange(stage.count), np.arange(stage.count), indexing="ij")
        for j in range(stage.dofs.shape[1]):
            rows.append(stage.dofs[b, j].ravel())
            cols.append(stage.dofs[g, j].ravel())
            values.append(w.matrix[g, b].ravel())
        inside[stage.dofs.ravel()] = True
    rest = np.flatnonzero(~inside)
    rows, cols = np.concatenate(rows + [rest]), np.concatenate(cols + [rest])
    values = np.concatenate(values + [np.ones(len(rest))])
    return scipy.sparse.csr_matrix((values, (rows, cols)), shape=(n, n))


def _stage_residual(turned: list[list[scipy.sparse.csr_matrix]], slots: np.ndarray, blade_only: np.ndarray) -> float:
    """The check of one stage on the turned harmonics (turned[matrix][harmonic], CSR): the largest of the
    ND ≥ 2 rows' entries outside their own block, their blocks' terms in cos θ … sin 2θ, and their constant blocks'
    differences from the first, each relative to that matrix's first blade block (its largest entry)."""
    n = turned[0][0].shape[0]
    rows = slots[blade_only].ravel()            # group by group, n_b each
    groups, width = len(blade_only), slots.shape[1]
    inside = np.zeros(n, dtype=bool)
    inside[rows] = True
    own = np.kron(np.eye(groups, dtype=bool), np.ones((width, width), dtype=bool))
    worst = 0.0
    for harmonics in turned:
        blocks = [h[rows] for h in harmonics]
        among = [b[:, rows].toarray() for b in blocks]   # the ND ≥ 2 coordinates among themselves
        reference = among[0][:width, :width]
        scale = np.abs(reference).max()
        if scale == 0.0:
            scale = max(abs(h).max() for h in harmonics)
            if scale == 0.0:
                continue
        for h, (block, dense) in enumerate(zip(blocks, among)):
            coo = block.tocoo()
            coupled = [np.abs(coo.data[~inside[coo.col]]).max(initial=0.0), np.abs(dense[~own]).max(initial=0.0)]
            if h == 0:   # every group's block the first one's
                diagonal = dense.reshape(groups, width, groups, width)[np.arange(groups), :, np.arange(groups), :]
                coupled.append(np.abs(diagonal - reference).max())
            else:
                coupled.append(np.abs(dense[own]).max())
            worst = max(worst, max(coupled) / scale)
    return worst


def cyclic_split(harmonics, candidates: list[BladeStage], tolerance: float = CYCLIC_TOLERANCE) -> CyclicSplit | None:
    """The split of the equations whose M, D, K θ-harmonics are ``harmonics`` (three sequences of five n × n
    matrices, sparse or dense) by the stages among ``candidates`` that are tuned (N ≥ 3, evenly spaced, and
    passing the check); None where none is."""
    matrices = [[scipy.sparse.csr_matrix(h) for h in family] for family in harmonics]
    n = matrices[0][0].shape[0]
    spaced = [(k, s, w) for k, s in enumerate(candidates) if s.count >= 3 and (w := waves(s.angles)) is not None]
    split: list[StageSplit] = []
    residual = 0.0
    while spaced:
        t = transform(n, [(s, w) for _, s, w in spaced])
        turned = [[(t.T @ m @ t).tocsr() for m in family] for family in matrices]
        checks = []
        for k, s, w in spaced:
            # collective coordinate g's slots are the indices blade g's coordinates held
            blade_only = np.flatnonzero(w.diameter >= 2)
            checks.append(_stage_residual(turned, s.dofs, blade_only) if len(blade_only) else 0.0)
        passed = [c <= tolerance for c in checks]
        if all(passed):
            residual = max(checks, default=0.0)
            for (k, s, w) in spaced:
                first = s.dofs[np.flatnonzero(w.diameter >= 2)[0]] if s.count >= 4 else None
                blade = tuple(np.zeros((0, 0)) if first is None else family[0][first][:, first].toarray()
                              for family in turned)
                split.append(StageSplit(k, w, s.dofs, blade))
            break
        spaced = [x for x, ok in zip(spaced, passed) if ok]   # the mistuned stages stay whole
    if not split:
        return None
    blade_only = np.concatenate([st.slots[st.blade_only].ravel() for st in split] + [np.zeros(0, dtype=int)])
    keep = np.ones(n, dtype=bool)
    keep[blade_only] = False
    hub = np.flatnonzero(keep)
    hub_harmonics = tuple(np.array([h[hub][:, hub].toarray() for h in family]) for family in turned)
    where = np.full(n, -1)
    where[hub] = np.arange(len(hub))
    pairs = []
    for st in split:
        cos, sin = (np.flatnonzero((st.waves.diameter == 1) & (st.waves.sine == s))[0] for s in (False, True))
        pairs.append(np.stack([where[st.slots[sin]], where[st.slots[cos]]], axis=1))
    return CyclicSplit(t, hub, hub_harmonics, np.concatenate(pairs), tuple(split), residual)


@dataclass(frozen=True)
class BladeOnlyModes:
    """The blade-only modes of the split stages: each one's exponent λ (Im λ > 0), ND and stage (its index among
    the candidates); its shape (``shapes``) is a wave ``patterns[w]`` over the stage's blades times the
    blade's eigenvector ``vectors[:, v]``, at the stage's ``slots``."""

    exponent: np.ndarray
    diameter: np.ndarray
    stage: np.ndarray
    split_stage: np.ndarray              # each mode's position in ``slots``, ``patterns``, ``vectors``
    pattern: np.ndarray
    vector: np.ndarray
    slots: tuple[np.ndarray, ...]
    patterns: tuple[np.ndarray, ...]
    vectors: tuple[np.ndarray, ...]
    n_dof: int

    def shapes(self, index: np.ndarray) -> np.ndarray:
        """The shapes (n, len(index)) of the modes at ``index`` in the model's coordinates (unit length, the same
        at every angle)."""
        index = np.asarray(index, dtype=int)
        out = np.zeros((self.n_dof, len(index)), dtype=complex)
        for k, slots in enumerate(self.slots):
            mine = np.flatnonzero(self.split_stage[index] == k)
            at = index[mine]
            # blade b's coordinate j of mode i: pattern_b · φ_j
            out[slots[:, :, None], mine[None, None, :]] = \
                self.patterns[k][self.pattern[at]].T[:, None, :] * self.vectors[k][:, self.vector[at]][None, :, :]
        return out


@dataclass(frozen=True)
class CyclicModes:
    """Modes of a split system: ``hub``, the hub problem's in the model's coordinates (vibrating, aliases
    resolved, by ascending |λ|: those among the ``count`` lowest of all, every one where count is None), and
    every one of the ``blade_only`` modes."""

    hub: PeriodicModes
    blade_only: BladeOnlyModes
    count: int | None

    @property
    def exponent(self) -> np.ndarray:
        """The exponents of the ``count`` lowest modes of both kinds, by ascending |λ|."""
        lam = np.concatenate([self.hub.exponent, self.blade_only.exponent])
        return lam[np.argsort(np.abs(lam), kind="stable")][:self.count]


def blade_only_modes(split: CyclicSplit) -> BladeOnlyModes:
    """Each split stage's ND ≥ 2 modes: the blade block's vibrating eigenpairs (λ, φ) on a root held still, each
    as the travelling waves e^{±inα_b}φ/√N of every ND n (2 ≤ n < N/2) and the standing (-1)^bφ/√N of ND N/2."""
    columns = {k: [] for k in ("exponent", "diameter", "stage", "split_stage", "pattern", "vector")}
    slots, patterns, vectors = [], [], []
    for st in split.stages:
        if not len(st.blade_only):
            continue
        lam, shapes = quadratic_eigenproblem(*st.blade)
        w = st.waves
        waves, diameters = [], []
        for nd in np.unique(w.diameter[st.blade_only]):
            rows = np.flatnonzero(w.diameter == nd)
            cos = w.matrix[rows[~w.sine[rows]][0]]
            if len(rows) == 1:
                waves.append(cos.astype(complex))
                diameters.append(nd)
                continue
            sin = w.matrix[rows[w.sine[rows]][0]]
            waves += [(cos + 1j * sin) / np.sqrt(2.0), (cos - 1j * sin) / np.sqrt(2.0)]
            diameters += [nd, nd]
        k = len(slots)
        wave, vector = (x.ravel() for x in np.meshgrid(np.arange(len(waves)), np.arange(len(lam)), indexing="ij"))
        for name, values in (("exponent", lam[vector]), ("diameter", np.array(diameters)[wave]),
                             ("stage", np.full(len(wave), st.stage)), ("split_stage", np.full(len(wave), k)),
                             ("pattern", wave), ("vector", vector)):
            columns[name].append(values)
        slots.append(st.slots)
        patterns.append(np.array(waves))
        vectors.append(shapes)
    joined = {k: np.concatenate(v) if v else np.zeros(0, dtype=complex if k == "exponent" else int)
              for k, v in columns.items()}
    return BladeOnlyModes(**joined, slots=tuple(slots), patterns=tuple(patterns), vectors=tuple(vectors),
                          n_dof=split.transform.shape[0])


def cyclic_modes(split: CyclicSplit, hub: PeriodicModes, count: int | None = None) -> CyclicModes:
    """The hub problem's modes ``hub`` (vibrating, in its coordinates, aliases resolved, by ascending |λ|) in
    the model's coordinates, those among the ``count`` lowest of all (every one where None), and every
    blade-only mode."""
    blade_only = blade_only_modes(split)
    lam = np.concatenate([hub.exponent, blade_only.exponent])
    order = np.argsort(np.abs(lam), kind="stable")
    taken = order if count is None else order[:count]
    from_hub = np.sort(taken[taken < len(hub.exponent)])
    lifted = hub.periodic[from_hub] @ split.transform[:, split.hub].T.toarray()   # q = T c
    return CyclicModes(PeriodicModes(hub.exponent[from_hub], lifted, hub.speed), blade_only, count)
