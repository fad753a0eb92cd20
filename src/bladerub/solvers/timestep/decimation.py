"""The recording's anti-alias filter: every channel band-limited before it is decimated, as a data-acquisition
system records it.

A run records one row every M steps (M = ``Recording.every``). Taken bare, each value would fold whatever
lies above half the recording rate onto the orders below: under rub impulses the casing's acceleration
has lines at 255× and 257× a third as strong as its 1× (case 3), which read into 1× at 256 samples a
revolution as a 3.6 % error. Each recorded value is instead a low-pass FIR over the step-rate values,
centred on its own step:

    y_k = Σ_j h_j x(s_k − D + j),  j = 0 … 2D,

with h symmetric (linear phase), so that its constant delay D is taken out by the centring and the phase
is zero at every frequency. h is a Kaiser-windowed sinc (``scipy.signal.kaiserord`` and ``firwin``) with
its gain flat to PASSBAND_RIPPLE up to a quarter of the recording rate (order S/4 at S samples a
revolution) and ATTENUATION_DB down from three quarters of it on, the band that folds onto that quarter:
what a row holds up to order S/4 is the step-rate signal's, to 1e-4. (Orders S/4 to S/2 lie in the
filter's transition and are not to be read.) Its length grows with M (43 taps at M = 4), its cost per
step does not: about 11 products of a row.

The filter runs inside the step loop, as a streaming decimator over the step-rate rows: step s adds
h_j times its row to each of the at most ⌊2D/M⌋ + 1 rows whose window holds it (``record_step``), and a
row is complete, and written out, D steps after its own. Those pending rows (``Recording.pending``) are
the filter's whole state: checkpointed with the integrator's, a resumed run goes on bit for bit. Each
pending row also keeps, over the steps since the row before (s_{k−1}, s_k], the largest and the
smallest value of chosen channels and the share of those steps on which others are positive (the
extremes that stay unfiltered: peak rub force, peak penetration, largest tip bending, contact), and the
unfiltered row of its own step (the Poincaré samples).

Steps before the first (s ≤ 0) are the initial state held (:func:`prime`): a run's transient, discarded
anyway, normally holds the windows of its first rows. At M = 1 the filter is the identity (h = [1]).
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.signal

from ...jit import NO_REFCOUNT, njit

PASSBAND = 0.25        # of the recording rate: the band the filter keeps flat (order S/4)
STOPBAND = 0.75        # of the recording rate: from here on, what would fold onto the passband, attenuated
ATTENUATION_DB = 80.0  # there; the Kaiser window's passband ripple is the same 1e-4
PASSBAND_RIPPLE = 1e-3  # the specification its gain meets up to PASSBAND (0.1 %)


@functools.lru_cache(maxsize=64)
def _taps(every: int) -> tuple:
    if every == 1:
        return (1.0,)
    # the transition's width in units of the step rate's Nyquist frequency; Kaiser's formulas are estimates
    # (at 80 dB, 79 dB were reached at M = 3): designed for 2 dB more, and lengthened until the response
    # meets the specification (the shortest so found at M = 2 … 41)
    numtaps, beta = scipy.signal.kaiserord(ATTENUATION_DB + 2.0, 2.0 * (STOPBAND - PASSBAND) / every)
    numtaps |= 1        # odd: a centre tap on the sample's own step
    passband = np.linspace(0.0, PASSBAND / every, 512)     # in cycles a step
    stopband = np.linspace(STOPBAND / every, 0.5, 512)
    while True:
        taps = scipy.signal.firwin(numtaps, 0.5 * (PASSBAND + STOPBAND) / every, window=("kaiser", beta), fs=1.0)
        gain_pass = np.abs(scipy.signal.freqz(taps, worN=passband, fs=1.0)[1])
        gain_stop = np.abs(scipy.signal.freqz(taps, worN=stopband, fs=1.0)[1])
        # (a margin of 10 % for the lobes' peaks between the grid's points)
        if np.abs(gain_pass - 1.0).max() < PASSBAND_RIPPLE and gain_stop.max() <= 0.9 * 10 ** (-ATTENUATION_DB / 20):
            break
        numtaps += 2
    # a row's interval (s_k − M, s_k], where its extremes are taken, lies inside its window
    assert (numtaps - 1) // 2 >= every - 1, (numtaps, every)
    return tuple(taps)


def decimation_taps(every: int) -> np.ndarray:
    """The symmetric FIR taps (odd in number, centred) that band-limit the step-rate values of a recording of
    one row every ``every`` steps."""
    if every < 1:
        raise ValueError(f"every = {every}: a recording takes one row every 1 or more steps")
    return np.array(_taps(int(every)))


def pending_rows(taps_size: int, every: int) -> int:
    """How many rows are in the making at once: the filter's window, 2D + 1 steps, spans ⌊2D/M⌋ + 1 of them."""
    return (taps_size - 1) // every + 1


@njit(cache=True, inline="always", **NO_REFCOUNT)
def _start_row(slot, width, n_max, n_min, n_pos):
    for c in range(width):
        slot[c] = 0.0
    for c in range(width, width + n_max):
        slot[c] = -np.inf
    for c in range(width + n_max, width + n_max + n_min):
        slot[c] = np.inf
    for c in range(width + n_max + n_min, width + n_max + n_min + n_pos):
        slot[c] = 0.0


@njit(cache=True, inline="always", **NO_REFCOUNT)
def _add_weighted(slot, weight, raw, width):
    for c in range(width):
        slot[c] += weight * raw[c]


@njit(cache=True, inline="always", **NO_REFCOUNT)
def record_step(s, raw, pending, out, first_row, first_step, every, taps, maxima, minima, positive):
    """Step s's unfiltered row ``raw`` into the rows whose window holds it; a row complete at s goes to
    out[k − 1 − first_row] (where that is inside ``out``).

    A written row holds the filtered channels (raw's width), the maxima over the row's interval of
    raw[maxima], the minima of raw[minima], the share of its steps with raw[positive] > 0, and raw at its
    own step s_k. (Inlined into the recording's call in the step loop; the reference integrator calls it
    from Python.)"""
    width = raw.size
    n_max, n_min, n_pos = maxima.size, minima.size, positive.size
    shares = width + n_max + n_min
    delay = (taps.size - 1) // 2
    n_pending = pending.shape[0]
    # the rows k ≥ 1, centred on s_k = first_step + k·every, whose window [s_k − D, s_k + D] holds s, from the
    # latest (k, s at its tap j = s − s_k + D) down. The products alone in their loop: with the rows' other
    # work in it, it ran at half the speed (it was no longer vectorised)
    offset = s + delay - first_step
    k = offset // every
    j = offset - k * every
    if j == 0:
        _start_row(pending[k % n_pending], width, n_max, n_min, n_pos)
    index = k % n_pending
    while j < taps.size and k >= 1:
        _add_weighted(pending[index], taps[j], raw, width)
        k -= 1
        j += every
        index = index - 1 if index > 0 else n_pending - 1
    # the row whose interval (s_k − every, s_k] holds s: its extremes, and its own step's values
    k = -((first_step - s) // every)
    if k >= 1:
        slot = pending[k % n_pending]
        for i in range(n_max):
            slot[width + i] = max(slot[width + i], raw[maxima[i]])
        for i in range(n_min):
            slot[width + n_max + i] = min(slot[width + n_max + i], raw[minima[i]])
        for i in range(n_pos):
            if raw[positive[i]] > 0.0:
                slot[shares + i] += 1.0
        if s == first_step + k * every:
            for c in range(width):
                slot[shares + n_pos + c] = raw[c]
    # the row complete at s
    k = (s - delay - first_step) // every
    row = k - 1 - first_row
    if k >= 1 and s == first_step + k * every + delay and 0 <= row < out.shape[0]:
        slot, target = pending[k % n_pending], out[row]
        for c in range(slot.size):
            target[c] = slot[c]
        for i in range(n_pos):
            target[shares + i] = slot[shares + i] / every


@njit(cache=True)
def prime(raw, pending, first_step, every, taps, maxima, minima, positive):
    """The steps before step 1 that the first rows' windows reach, as ``raw`` (the initial state held)."""
    delay = (taps.size - 1) // 2
    no_rows = np.zeros((0, pending.shape[1]))
    for s in range(first_step + every - delay, 1):
        record_step(s, raw, pending, no_rows, 0, first_step, every, taps, maxima, minima, positive)
