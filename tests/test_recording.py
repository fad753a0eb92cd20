"""The recording's anti-alias filter against its specification, and a run's harmonics against a run that
records every step.

References: the filter's gain and phase from scipy.signal.freqz of its taps and from pure tones
streamed through the recording kernel (closed-form cosines); the streamed rows against a direct numpy
convolution of the same values; case 3 recorded at 256 samples a revolution against the same steps
recorded at 1024 (every step, no filter).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.signal

from bladerub.model.case import BUILTIN_CASES
from bladerub.post.signals import harmonic_phasors, signal
from bladerub.solvers.timestep.decimation import (ATTENUATION_DB, PASSBAND, PASSBAND_RIPPLE, STOPBAND,
                                                  decimation_taps, prime, record_step)
from bladerub.solvers.timestep.fast_newmark import Recording
from bladerub.studies.simulate import simulate

EVERY = (2, 3, 4, 6, 16, 41)


@pytest.mark.parametrize("every", EVERY)
def test_the_filter_meets_its_specification(every):
    taps = decimation_taps(every)
    assert taps.size % 2 == 1 and np.array_equal(taps, taps[::-1])      # linear phase, centred on its own step
    delay = (taps.size - 1) // 2
    passband = np.linspace(0.0, PASSBAND / every, 5000)                # in cycles a step
    stopband = np.linspace(STOPBAND / every, 0.5, 20000)
    _, h_pass = scipy.signal.freqz(taps, worN=passband, fs=1.0)
    _, h_stop = scipy.signal.freqz(taps, worN=stopband, fs=1.0)
    # the response seen from the centre tap: real (zero phase), its gain flat in the passband
    centred = h_pass * np.exp(2j * np.pi * passband * delay)
    assert np.abs(centred.imag).max() < 1e-12
    assert np.abs(centred.real - 1.0).max() < PASSBAND_RIPPLE
    assert np.abs(h_stop).max() < 10 ** (-ATTENUATION_DB / 20)
    assert taps.sum() == pytest.approx(1.0, abs=1e-14)                 # the mean is kept


def stream(values: np.ndarray, every: int, first_step: int, maxima=(), minima=(), positive=()):
    """Stream step-rate rows values[s - 1] (s = 1, 2, ...) through the recording kernel, the steps before the
    first primed with values[0] (the initial state held), as a run does; returns the rows written."""
    n_steps, width = values.shape
    recording = Recording(first_step, every, np.zeros((width, 1)), np.zeros((width, 1)), np.zeros((width, 1)),
                          *(np.array(x, dtype=np.int64) for x in (maxima, minima, positive)))
    n_rows = recording.rows_by(n_steps)
    out = np.full((n_rows, recording.row_width(width)), np.nan)
    pending = recording.pending(width)
    args = (first_step, every, recording.taps, recording.maxima, recording.minima, recording.positive)
    prime(values[0].copy(), pending, *args)
    for s in range(1, n_steps + 1):
        if s >= recording.first_filtered_step:
            record_step(s, values[s - 1].copy(), pending, out, 0, *args)
    return out, recording


@pytest.mark.parametrize("every", (3, 4, 7))
def test_tones_in_the_passband_keep_their_amplitude_and_phase_and_tones_that_would_fold_vanish(every):
    first_step, n_steps = 5, 4000
    steps = np.arange(1, n_steps + 1)
    rate = 1.0 / every                      # the recording rate, in samples a step
    kept = [0.02, 0.1, 0.2, PASSBAND]        # × the recording rate
    folding = [STOPBAND, 0.9, 1.1, 1.2]      # fold onto 0.25, 0.1, 0.1, 0.2 of it
    phase = 0.7
    values = np.column_stack([np.cos(2 * np.pi * f * rate * steps + phase) for f in kept + folding])
    out, recording = stream(values, every, first_step)
    centres = first_step + every * np.arange(1, out.shape[0] + 1)
    whole = centres - recording.delay >= 1          # the rows whose window holds no primed step
    out, centres = out[whole], centres[whole]
    for c, f in enumerate(kept):
        # a least-squares fit of a cos + b sin at the tone's frequency: its amplitude and phase
        basis = np.column_stack([np.cos(2 * np.pi * f * rate * centres), np.sin(2 * np.pi * f * rate * centres)])
        (a, b), *_ = np.linalg.lstsq(basis, out[:, c], rcond=None)
        assert abs(np.hypot(a, b) - 1.0) < PASSBAND_RIPPLE, f
        assert abs(np.arctan2(-b, a) - phase) < 1e-9, f
    for c, f in enumerate(folding, start=len(kept)):
        assert np.abs(out[:, c]).max() < 10 ** (-ATTENUATION_DB / 20), f


@pytest.mark.parametrize("every,first_step", [(1, 0), (4, 0), (4, 33), (5, 2)])
def test_streamed_rows_are_the_convolution_the_extremes_and_the_own_step_values(every, first_step):
    rng = np.random.default_rng(every + first_step)
    n_steps = 600
    values = rng.standard_normal((n_steps, 3))
    values[:, 2] = np.where(rng.random(n_steps) < 0.3, rng.random(n_steps), 0.0)     # a force: zero or positive
    out, recording = stream(values, every, first_step, maxima=(0, 2), minima=(1,), positive=(2,))
    taps, delay = recording.taps, recording.delay
    held = np.concatenate([np.repeat(values[:1], 2 * delay + every, axis=0), values])   # steps ≤ 0 hold step 0's
    start = 2 * delay + every                                                         # held[start] is step 1
    for k in range(1, out.shape[0] + 1):
        centre = first_step + k * every
        window = held[start + centre - 1 - delay:start + centre + delay]
        np.testing.assert_allclose(out[k - 1, :3], taps @ window, rtol=0, atol=1e-14)
        interval = values[centre - every:centre]                                   # steps centre − every + 1 … centre
        assert out[k - 1, 3] == interval[:, 0].max() and out[k - 1, 4] == interval[:, 2].max()
        assert out[k - 1, 5] == interval[:, 1].min()
        assert out[k - 1, 6] == np.count_nonzero(interval[:, 2] > 0) / every
        assert np.array_equal(out[k - 1, 7:], values[centre - 1])


@pytest.fixture(scope="module")
def case3_runs():
    """Case 3 at 256 and at 1024 samples a revolution: the same step (dt ≤ 4e-5 s gives 4 and 1 steps a sample)."""
    case = BUILTIN_CASES["case3"]
    return {s: simulate(case, replace(case.run, samples_per_revolution=s)) for s in (256, 1024)}


HARMONIC_SIGNALS = ("casing_x_acc", "casing_x", "casing_y", "rotor_x", "rotor_y", "rotor_theta_z", "blade1_bending")


def phasors(ds, x, orders):
    dt = float(ds.time[1] - ds.time[0])
    return harmonic_phasors(x, dt, int(ds.attrs["revolutions"]), orders, t0=float(ds.time[0]))


@pytest.mark.slow
def test_case3_harmonics_up_to_a_quarter_of_the_recording_rate_agree_with_every_step_recorded(case3_runs):
    low, high = case3_runs[256], case3_runs[1024]
    assert np.array_equal(low.final_q.values, high.final_q.values)       # the same steps: only the recording differs
    orders = 256 // 4
    for name in HARMONIC_SIGNALS + ("normal_force",):
        x_low = low.normal_force.sel(blade=1).values if name == "normal_force" else signal(low, name)
        x_high = high.normal_force.sel(blade=1).values if name == "normal_force" else signal(high, name)
        a, b = phasors(low, x_low, orders), phasors(high, x_high, orders)
        assert np.abs(np.abs(a) / np.abs(b) - 1).max() < 3e-3, name
        assert np.degrees(np.abs(np.angle(a / b))).max() < 0.3, name
    # the 256 samples taken bare (every 4th of the 1024) miss the casing's acceleration by 3.6 % at 1×
    bare = phasors(low, high.casing_x_acc.values[3::4], orders)
    assert abs(abs(bare[0]) / abs(phasors(high, high.casing_x_acc.values, 1)[0]) - 1) > 0.03
    # at 1× the casing's acceleration is −ω² times its displacement (the steps resolve 1× well)
    omega = 2 * np.pi * float(low.attrs["f_r_hz"])
    ratio = phasors(low, low.casing_x_acc.values, 1)[0] / phasors(low, low.casing_x.values, 1)[0]
    assert abs(abs(ratio) / omega**2 - 1) < 3e-3 and abs(np.angle(-ratio)) < np.radians(0.3)


@pytest.mark.slow
def test_case3_extremes_and_poincare_samples_are_the_steps_own(case3_runs):
    low, high = case3_runs[256], case3_runs[1024]
    # each sample's interval's extremes from every step: the record's largest the same whatever the recording rate
    for name in ("normal_force_max", "penetration_max", "blade_bending_max"):
        assert np.array_equal(low[name].max("time").values, high[name].max("time").values), name
    assert np.array_equal(low.blade_bending_min.min("time").values, high.blade_bending_min.min("time").values)
    np.testing.assert_allclose(low.contact_share.mean("time"), high.contact_share.mean("time"), rtol=0, atol=1e-12)
    assert float(high.normal_force_max.max()) > 0                          # the blade rubs
    # at 1024 samples a revolution the record is the steps' own: the Poincaré samples are its values at θ = 0
    assert np.array_equal(low.poincare_rotor_x.values, high.rotor_x.values[1023::1024])
    assert np.array_equal(low.poincare_casing_x_acc.values, high.casing_x_acc.values[1023::1024])
    assert np.array_equal(low.poincare_blade_bending.values, high.blade_bending.values[:, 1023::1024])
