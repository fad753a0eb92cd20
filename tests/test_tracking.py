"""The tracked solver (modes followed from speed to speed, solvers/modal/tracking.py) against independent references.

References: the full dense eigenproblem (LAPACK's QR algorithm) of the same matrices at every speed;
for the inertia count, the eigenfrequencies of the undamped gyroscopic system (K_s, G, M) by the
same dense solve; and a system built so that a mode comes down from far above into the modes asked
(a grounded mass on a spring softened by the speed, Ω² as a spin's, beside a spring-mass chain
whose closed-form frequencies lie below it at rest and above it at the top speed, and not coupled
to it, as modes of different symmetry are not, e.g. a blade-blade mode and the shaft's: no
followed vector holds any of it).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse

from bladerub.model.assembly import build_model
from bladerub.model.system import load_system
from bladerub.solvers.modal import tracking
from bladerub.solvers.modal.eigen import state_matrix, vibrating
from bladerub.solvers.modal.tracking import Follower, Pencil
from bladerub.studies.modes.diagram import speed_polynomial
from bladerub.units import RPM

TOP = 3000.0 * RPM


@pytest.fixture(scope="module")
def rig_polynomial():
    return speed_polynomial(build_model(load_system("test-rig")), TOP)


def test_pencil_gives_the_polynomial_matrices_their_products_and_the_hermitian_part(rig_polynomial):
    poly = rig_polynomial
    pencil = Pencil(poly.mass, poly.damping, poly.stiffness)
    x = np.random.default_rng(1).standard_normal((poly.mass.shape[0], 3))
    for speed in (0.0, 0.37 * TOP, TOP):
        want = [a.toarray() for a in poly.at(speed)]
        for got, expected in zip(pencil.at(speed), want):
            np.testing.assert_allclose(got.toarray(), expected, rtol=0, atol=1e-14 * np.abs(expected).max())
        m, d, k = want
        for got, expected in zip(pencil.products(x, speed), (m @ x, d @ x, k @ x)):
            np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
        omega = 2 * np.pi * 700.0
        hermitian = 0.5 * (k + k.T) - omega**2 * m + 0.5j * omega * (d - d.T)
        np.testing.assert_allclose(pencil.hermitian(omega, speed).toarray(), hermitian, rtol=0, atol=1e-12 * np.abs(hermitian).max())


@pytest.mark.parametrize("share", [0.0, 1.0])
def test_inertia_count_is_the_number_of_undamped_gyroscopic_frequencies_below(rig_polynomial, share):
    poly = rig_polynomial
    pencil = Pencil(poly.mass, poly.damping, poly.stiffness)
    m, d, k = (a.toarray() for a in pencil.at(share * TOP))
    lam = scipy.linalg.eigvals(state_matrix(m, 0.5 * (d - d.T), 0.5 * (k + k.T)))
    frequencies = np.sort(np.abs(lam[lam.imag > 0]))
    for f_hz in (50.0, 300.0, 1000.0, 2400.0, 4500.0):
        omega = 2 * np.pi * f_hz
        below = np.sum(frequencies < omega)
        assert pencil.undamped_count(omega, share * TOP) == below
        # Sylvester's law on the dense Hermitian matrix itself
        assert np.sum(scipy.linalg.eigvalsh(pencil.hermitian(omega, share * TOP).toarray()) < 0.0) == below


N_CHAIN, K_CHAIN, M_CHAIN = 30, 1.0e6, 0.5
# the extra mass's frequency √(k_e(Ω)/m_e): 2400 rad/s at rest (above the chain's modes that ARPACK
# returns for the count, 143 … 1290 rad/s), 100 rad/s at the top speed (below the chain's lowest)
M_EXTRA, OMEGA_REST, OMEGA_TOP, TOP_SPEED = 0.1, 2400.0, 100.0, 100.0
COUNT = 5


def crossing_system():
    """M, (D,), (K₀, 0, K₂) of the chain (fixed-fixed) and the extra mass on its own spring."""
    n = N_CHAIN + 1
    k0 = np.zeros((n, n))
    for i in range(N_CHAIN - 1):
        k0[i:i + 2, i:i + 2] += K_CHAIN * np.array([[1.0, -1.0], [-1.0, 1.0]])
    k0[0, 0] += K_CHAIN
    k0[N_CHAIN - 1, N_CHAIN - 1] += K_CHAIN
    k0[N_CHAIN, N_CHAIN] = M_EXTRA * OMEGA_REST**2
    k2 = np.zeros((n, n))
    k2[N_CHAIN, N_CHAIN] = -M_EXTRA * (OMEGA_REST**2 - OMEGA_TOP**2) / TOP_SPEED**2
    mass = np.diag(np.r_[np.full(N_CHAIN, M_CHAIN), M_EXTRA])
    damping = 1e-6 * k0 + 1.0 * mass
    csr = scipy.sparse.csr_matrix
    return csr(mass), (csr(damping),), (csr(k0), csr(np.zeros((n, n))), csr(k2))


def dense_lowest(mass, damping, stiffness, speed, count):
    m, d = mass.toarray(), damping[0].toarray()
    k = sum(speed**p * c.toarray() for p, c in enumerate(stiffness))
    lam = scipy.linalg.eigvals(state_matrix(m, d, k))
    return np.sort(np.abs(lam[vibrating(lam)]))[:count]


def follow(speeds):
    mass, damping, stiffness = crossing_system()
    follower = Follower(Pencil(mass, damping, stiffness), COUNT, 0.0)
    got, want = [], []
    for speed in speeds:
        lam, _ = follower(speed, 0.0)
        got.append(np.sort(np.abs(lam))[:COUNT])
        want.append(dense_lowest(mass, damping, stiffness, speed, COUNT))
    return np.array(got), np.array(want), follower


SPEEDS = np.linspace(0.0, TOP_SPEED, 40)


def test_a_mode_coming_down_from_above_is_found_at_every_speed():
    """The extra mass's mode starts above every followed mode and ends below the modes asked: at every
    speed the COUNT lowest frequencies are the dense solve's, to 1e-6 each, and the count sent a speed
    after the first to the sparse solve (the mode was in no basis when it came within the followed ones)."""
    got, want, follower = follow(SPEEDS)
    chain_lowest = 2.0 * np.sqrt(K_CHAIN / M_CHAIN) * np.sin(np.pi / (2 * (N_CHAIN + 1)))
    assert want[-1, 0] < 0.9 * chain_lowest < want[0, 0]   # the mode came down below the chain's lowest
    assert np.all(np.abs(got - want) <= 1e-6 * want)
    assert 1 < follower.sparse_solves <= 3    # followed at the other speeds


def test_without_the_count_the_mode_coming_down_is_missed(monkeypatch):
    """The same speeds with the inertia count taken as agreeing: the followed modes miss the mode that came
    down (the dense solve has it), so that the count is what finds it above."""
    monkeypatch.setattr(tracking, "count_agrees", lambda *args: True)
    got, want, follower = follow(SPEEDS)
    assert follower.sparse_solves == 1
    assert np.any(np.abs(got - want) > 1e-3 * want)


FOLLOWED = 8   # the chain's mode whose frequency the cases below are placed by


def chain_modes_and_count(followed: int, asked_top: float, extra_at: float | None):
    """followed_eigenpairs from the chain's ``followed`` lowest modes (the dense solve's, exact), asking every
    mode up to ``asked_top`` times the FOLLOWED-th one's |λ| (through the margin), at rest (the extra mass's
    mode far above, 2400 rad/s) or at the speed where that mode's undamped frequency (√eig(K, M)) is
    ``extra_at`` times the FOLLOWED-th chain mode's; and the followed |λ| and the undamped frequencies there."""
    mass, damping, stiffness = crossing_system()
    pencil = Pencil(mass, damping, stiffness)
    chain = 2.0 * np.sqrt(K_CHAIN / M_CHAIN) * np.sin(np.arange(1, N_CHAIN + 1) * np.pi / (2 * (N_CHAIN + 1)))
    speed = 0.0
    if extra_at is not None:
        target = extra_at * chain[FOLLOWED - 1]
        speed = TOP_SPEED * np.sqrt((OMEGA_REST**2 - target**2) / (OMEGA_REST**2 - OMEGA_TOP**2))
    m, d, k = (a.toarray() for a in pencil.at(speed))
    lam, vectors = scipy.linalg.eig(state_matrix(m, d, k))
    keep = np.flatnonzero(vibrating(lam) & (np.abs(vectors[N_CHAIN]) < 1e-9 * np.abs(vectors).max(axis=0)))
    keep = keep[np.argsort(np.abs(lam[keep]))][:followed]
    x = vectors[:N_CHAIN + 1, keep]
    frequency = np.abs(lam[keep])
    margin = asked_top * frequency[FOLLOWED - 1] - frequency[COUNT - 1]
    follower = Follower(pencil, COUNT, 0.0)
    previous = (x, mass @ x, x[:, :0], x[:, :0])
    found = tracking.followed_eigenpairs(pencil, speed, previous, COUNT, margin, follower.mass_solve,
                                         follower.static_solve)
    return found, frequency, np.sqrt(np.sort(scipy.linalg.eigvalsh(k, m)))


def test_where_the_followed_modes_leave_no_gap_the_count_above_them_all_finds_a_mode_missing_there():
    """Every followed mode asked (no gap above those asked among them): the count is taken above them all.
    With the extra mass's mode far above, all the followed modes are answered (the dense solve's frequencies
    to 1e-9); with that mode 0.5 % above the top followed one (in no basis: it is coupled to none of them),
    the count finds one mode more than the followed ones, and the speed goes to the sparse solve."""
    found, frequency, undamped = chain_modes_and_count(FOLLOWED, 1.001, None)
    assert found is not None and len(found[0]) == FOLLOWED
    assert np.allclose(np.sort(np.abs(found[0])), frequency, rtol=1e-9, atol=0)
    assert undamped[FOLLOWED] > (1.0 + tracking.SEPARATION) * frequency[-1]   # nothing near the count's ω
    found, frequency, undamped = chain_modes_and_count(FOLLOWED, 1.001, 1.005)
    assert frequency[-1] < undamped[FOLLOWED] < frequency[-1] * np.sqrt(1.0 + tracking.SEPARATION)
    assert found is None


def test_the_count_lies_above_every_mode_asked_not_only_in_a_gap_above_the_followed_ones_asked():
    """The chain's FOLLOWED + 1 lowest modes followed, those up to 1.08 times the FOLLOWED-th |λ| asked: the
    gap between the FOLLOWED-th and the next chain mode (12 % wide) has its middle below that |λ|, so that a
    count there would miss the extra mass's mode at 1.07 times it (asked, in no basis); the count is taken
    above, finds it and sends the speed to the sparse solve. With that mode far above, every followed mode is
    answered."""
    found, frequency, undamped = chain_modes_and_count(FOLLOWED + 1, 1.08, None)
    assert found is not None and len(found[0]) == FOLLOWED + 1
    assert np.allclose(np.sort(np.abs(found[0])), frequency, rtol=1e-9, atol=0)
    found, frequency, undamped = chain_modes_and_count(FOLLOWED + 1, 1.08, 1.07)
    gap_middle = np.sqrt(frequency[FOLLOWED - 1] * frequency[FOLLOWED])
    extra = undamped[FOLLOWED]   # the extra mass's, between the chain's FOLLOWED-th and the next
    assert frequency[FOLLOWED] / frequency[FOLLOWED - 1] > 1.0 + tracking.SEPARATION
    assert gap_middle < extra < 1.08 * frequency[FOLLOWED - 1]
    assert found is None


def test_inertia_of_sparse_hermitian_matrices_is_the_count_of_negative_eigenvalues():
    """inertia.HermitianInertia (the compiled LDLᴴ in an order made once) against the eigenvalues of the same
    matrices (LAPACK's eigvalsh): random indefinite Hermitian matrices on one sparse pattern, shifted across
    their spectrum; and a matrix whose every leading pivot is zero in any order (no count)."""
    from bladerub.solvers.modal.inertia import HermitianInertia

    rng = np.random.default_rng(3)
    n = 60
    a = scipy.sparse.random(n, n, density=0.06, random_state=rng) + 1j * scipy.sparse.random(n, n, density=0.06, random_state=rng)
    a = (a + a.conj().T + scipy.sparse.identity(n)).tocsr()
    a.sort_indices()
    inertia = HermitianInertia(a.indices, a.indptr, n)
    spectrum = scipy.linalg.eigvalsh(a.toarray())
    for shift in np.linspace(spectrum[0] - 0.1, spectrum[-1] + 0.1, 25):
        shifted = (a - shift * scipy.sparse.identity(n)).tocsr()
        shifted.sort_indices()
        assert np.array_equal(shifted.indices, a.indices)
        assert inertia.negative_count(shifted.data) == np.sum(spectrum < shift)
    swap = scipy.sparse.csr_matrix(np.array([[0.0, 1.0], [1.0, 0.0]]))
    assert HermitianInertia(swap.indices, swap.indptr, 2).negative_count(swap.data.astype(complex)) == -1
