"""Nonlinear-dynamics toolkit: Poincaré sections, full spectra and the class of a steady response.

A response driven at the shaft speed is sampled once per revolution (a Poincaré section); it is
*period-n* when those samples repeat every n revolutions, *quasi-periodic* when they do not but
the motion is regular, with a spectral line that is no harmonic of the running speed (its
frequency is reported), and *chaotic* when the samples are irregular by the 0-1 test for chaos
of Gottwald & Melbourne (Proc. R. Soc. A 460, 603, 2004; the correlation method of SIAM J. Appl.
Dyn. Syst. 8, 129, 2009): K near 0 for regular, near 1 for chaotic motion.

Before a class is given, the samples are tested for having settled. A transient that still dies
out in the record, e^{-σt} in every sample, makes the differences d_k = s_{k+n} - s_k between
samples n revolutions apart decay as e^{-σt} too, whatever the orbit is and whatever frequency the
transient has (a period-n orbit cancels in d exactly; a mode near a multiple of f_r/n shows as a
small d, but decaying at the same rate). The envelope of d over the record's last half is fitted
by an exponential; where it falls as one (CONVERGING_FALL, CONVERGING_R2), the samples are still
converging, towards a period-n orbit, and the most they can still move is the sum of the
remaining differences, d_end / (1 - e^{-σ n T}) (T a revolution). A response is *period-n* when
its last half repeats every n revolutions to the tolerance and no more than the tolerance is left
to move; it is *not settled* when it is still converging, with the decay rate, the natural mode
nearest to it and the revolutions it needs to come within the tolerance. A response whose samples
neither repeat, converge nor look chaotic, with only synchronous lines, is not settled too.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .signals import signal as named_signal
from .signals import signal_source

# samples repeat when they agree to this share of the signal's peak-to-peak range
REPEAT_TOLERANCE = 1e-3
MAX_PERIOD = 12
# the 0-1 test's K above this reads as chaos; it needs this many samples to be told
CHAOS_K = 0.5
MIN_SAMPLES_FOR_CHAOS = 50
# a spectral line counts when it reaches this share of the largest one
LINE_FLOOR = 1e-2
# the settle test: the envelope of the repeat differences over the record's last half, in this many
# windows, converges when it falls at least CONVERGING_FALL times as an exponential fitted to it with
# R² >= CONVERGING_R2; below NOISE_FLOOR of the signal's range it is round-off
SETTLE_WINDOWS = 8
CONVERGING_FALL = 2.0
CONVERGING_R2 = 0.8
NOISE_FLOOR = 1e-9


def full_spectrum(x: np.ndarray, y: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward and backward whirl spectra of the orbit (x, y): (frequency ≥ 0, forward, backward).

    z = x + iy (means removed) through a periodic Hann window: a forward circle R e^{iωt} (with
    the spin, counterclockwise from X to Y) reads R at +ω in ``forward``, a backward one at +ω
    in ``backward``; an ellipse splits into both.
    """
    z = (np.asarray(x, float) - np.mean(x)) + 1j * (np.asarray(y, float) - np.mean(y))
    n = len(z)
    w = np.hanning(n + 1)[:-1]
    spectrum = np.fft.fft(z * w) / w.sum()
    k = np.arange((n - 1) // 2 + 1)
    forward, backward = np.abs(spectrum[k]), np.abs(spectrum[-k % n])
    backward[0] = 0.0     # the mean belongs to neither direction; it is removed anyway
    return k / (n * dt), forward, backward


def full_harmonics(x: np.ndarray, y: np.ndarray, dt: float, revolutions: int,
                   n_max: int) -> tuple[np.ndarray, np.ndarray]:
    """Forward and backward whirl amplitudes of orders 1..n_max of an orbit holding whole revolutions."""
    _, forward, backward = full_spectrum(x, y, dt)
    bins = revolutions * np.arange(1, n_max + 1)
    bins = bins[bins < len(forward)]
    return forward[bins], backward[bins]


def poincare_times(t: np.ndarray, f_r: float, angle_deg: float = 0.0) -> np.ndarray:
    """Times within the record at which the shaft angle θ = 2π f_r t passes ``angle_deg`` (mod 360)."""
    first = np.ceil((t[0] * f_r - angle_deg / 360.0) - 1e-9)
    last = np.floor((t[-1] * f_r - angle_deg / 360.0) + 1e-9)
    return (np.arange(first, last + 1) + angle_deg / 360.0) / f_r


def poincare_samples(t: np.ndarray, x: np.ndarray, f_r: float, angle_deg: float = 0.0,
                     derivative: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Once-per-revolution samples of x(t) (or of its ``derivative``-th time derivative): (times, values).

    A cubic spline through the record gives the values between samples; a record with a whole
    number of samples per revolution is sampled on its own points.
    """
    from scipy.interpolate import CubicSpline

    times = poincare_times(t, f_r, angle_deg)
    spline = CubicSpline(t, x)
    return times, (spline.derivative(derivative) if derivative else spline)(times)


def revolution_samples(ds: xr.Dataset, name: str, angle_deg: float = 0.0,
                       derivative: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A named signal of a constant-speed result once per revolution: (times, values).

    At θ = 0 the result's own unfiltered samples there (``poincare_<signal>``, taken at the step rate),
    where it holds them; elsewhere, or for a derivative, :func:`poincare_samples` of the band-limited record.
    """
    stored = f"poincare_{signal_source(name)[0]}"
    if derivative == 0 and angle_deg % 360.0 == 0.0 and stored in ds and "revolution_time" in ds:
        return ds.revolution_time.values, named_signal(ds, name, prefix="poincare_")
    return poincare_samples(ds.time.values, named_signal(ds, name), float(ds.attrs["f_r_hz"]), angle_deg, derivative)


def poincare_section(ds: xr.Dataset, x: str = "rotor_x", y: str = "rotor_y", angle_deg: float = 0.0,
                     skip_revolutions: int = 0) -> xr.Dataset:
    """The Poincaré section of a signal pair of a constant-speed result, one point per revolution.

    ``x``, ``y`` name recorded signals (``rotor_x``, ``casing_x``, ``blade2_bending``, ...); a name
    ending in ``_velocity`` is the time derivative of the signal before it (``rotor_x_velocity``),
    so that X against Ẋ is ``x="rotor_x", y="rotor_x_velocity"``.
    """
    f_r = float(ds.attrs["f_r_hz"])
    out, units = {}, {}
    for axis, name in (("x", x), ("y", y)):
        base, derivative = (name[:-len("_velocity")], 1) if name.endswith("_velocity") else (name, 0)
        times, values = revolution_samples(ds, base, angle_deg, derivative)
        out[axis] = values[skip_revolutions:]
        var = "blade_bending" if base.startswith("blade") else base
        u = ds[var].attrs.get("units", "")
        units[axis] = f"{u}/s" if derivative and u else u
    times = times[skip_revolutions:]
    return xr.Dataset({"x": ("revolution", out["x"], {"units": units["x"], "long_name": x}),
                       "y": ("revolution", out["y"], {"units": units["y"], "long_name": y})},
                      coords={"revolution": np.arange(len(times)), "time": ("revolution", times, {"units": "s"})},
                      attrs={"angle_deg": angle_deg, "f_r_hz": f_r})


def poincare_variables(ds: xr.Dataset, signals=("rotor_x", "rotor_y")) -> dict:
    """The once-per-revolution samples (θ = 0) of ``signals``, as Dataset variables ``poincare_<name>``."""
    t, f_r = ds.time.values, float(ds.attrs["f_r_hz"])
    out = {}
    for name in signals:
        times, values = poincare_samples(t, named_signal(ds, name), f_r)
        out[f"poincare_{name}"] = ("revolution", values, {"units": ds[name].attrs.get("units", ""),
                                                          "long_name": f"{name} once per revolution, at θ = 0"})
    out["revolution_time"] = ("revolution", times, {"units": "s"})
    return out


def zero_one_test(phi: np.ndarray, n_c: int = 100, seed: int = 0) -> float:
    """Gottwald & Melbourne's 0-1 test for chaos (correlation method) on a sequence, e.g. Poincaré samples.

    Returns K, the median over ``n_c`` random frequencies c in (π/5, 4π/5) of the correlation
    between n and the mean square displacement D_c(n) of the translation variables (p_c, q_c),
    its oscillating part removed; near 0 for regular, near 1 for chaotic dynamics.
    """
    phi = np.asarray(phi, float)
    n_samples = len(phi)
    n = np.arange(1, max(n_samples // 10, 3) + 1)
    j = np.arange(1, n_samples + 1)
    k = []
    for c in np.random.default_rng(seed).uniform(np.pi / 5, 4 * np.pi / 5, n_c):
        p, q = np.cumsum(phi * np.cos(j * c)), np.cumsum(phi * np.sin(j * c))
        m = np.array([np.mean((p[s:] - p[:-s]) ** 2 + (q[s:] - q[:-s]) ** 2) for s in n])
        d = m - phi.mean() ** 2 * (1 - np.cos(n * c)) / (1 - np.cos(c))
        k.append(np.corrcoef(n, d)[0, 1] if np.ptp(d) > 0 else 0.0)
    return float(np.median(k))


def repeat_differences(samples: np.ndarray, n: int) -> np.ndarray:
    """|s_{k+n} - s_k| over the signals (Euclidean), for each revolution k of the (revolutions × signals) samples."""
    samples = np.asarray(samples, float).reshape(len(samples), -1)
    return np.linalg.norm(samples[n:] - samples[:-n], axis=1)


def envelope_decay(d: np.ndarray, scale: float) -> dict | None:
    """The exponential fitted to the envelope (window maxima) of ``d`` over its last half, where it converges.

    Returns {"rate": decay per revolution, "end": the fitted envelope at the last revolution, "fall": the
    fitted fall over the half, "r2": the fit's R²} when the envelope falls at least CONVERGING_FALL times
    with R² >= CONVERGING_R2 and is above round-off at the end; else None.
    """
    half = np.asarray(d, float)[len(d) // 2:]
    width = len(half) // SETTLE_WINDOWS
    if width < 1:
        return None
    n_windows = len(half) // width
    windows = half[len(half) - n_windows * width:].reshape(n_windows, width)
    envelope = windows.max(axis=1)
    if envelope[-1] <= NOISE_FLOOR * scale:
        return None
    # each window's maximum where it lies: a decaying envelope's maximum is at its window's start
    centre = len(d) - n_windows * width + width * np.arange(n_windows) + windows.argmax(axis=1)
    log_envelope = np.log(np.maximum(envelope, NOISE_FLOOR * scale))
    slope, intercept = np.polyfit(centre, log_envelope, 1)
    residual = log_envelope - (slope * centre + intercept)
    spread = np.sum((log_envelope - log_envelope.mean()) ** 2)
    r2 = 1.0 - np.sum(residual ** 2) / spread if spread > 0 else 0.0
    fall = float(np.exp(-slope * (centre[-1] - centre[0])))
    if slope >= 0 or fall < CONVERGING_FALL or r2 < CONVERGING_R2:
        return None
    return {"rate": float(-slope), "end": float(np.exp(slope * (len(d) - 1) + intercept)), "fall": fall,
            "r2": float(r2)}


def nearest_mode(decay_rate_per_s: float, modes) -> str | None:
    """The label of the mode whose decay rate is nearest (in ratio) to the given one; ``modes``: (label, σ) pairs."""
    candidates = [(label, sigma) for label, sigma in modes if sigma > 0]
    if not candidates or not decay_rate_per_s > 0:
        return None
    label, sigma = min(candidates, key=lambda m: abs(np.log(m[1] / decay_rate_per_s)))
    return f"{label} (its σ = {sigma:.3g} 1/s against the samples' {decay_rate_per_s:.3g} 1/s)"


def strongest_asynchronous_line(x: np.ndarray, dt: float, f_r: float) -> float:
    """Frequency (Hz) of the largest spectral line of x that is no harmonic of f_r; nan if none.

    A line is a local maximum reaching LINE_FLOOR of the largest; it is a harmonic when it lies
    within 1.5 bins of k f_r. Its frequency is refined by a parabola through the log amplitudes.
    """
    from scipy.signal import find_peaks

    from .signals import amplitude_spectrum

    freq, amp = amplitude_spectrum(x, dt)
    if amp.max() <= 0:
        return float("nan")
    peaks, _ = find_peaks(amp, height=LINE_FLOOR * amp.max())
    df = freq[1] - freq[0]
    asynchronous = [i for i in peaks if abs(freq[i] / f_r - np.round(freq[i] / f_r)) * f_r > 1.5 * df]
    if not asynchronous:
        return float("nan")
    i = max(asynchronous, key=lambda i: amp[i])
    if 0 < i < len(amp) - 1 and min(amp[i - 1:i + 2]) > 0:
        a, b, c = np.log(amp[i - 1:i + 2])
        offset = 0.5 * (a - c) / (a - 2 * b + c) if a - 2 * b + c != 0 else 0.0
        return float(freq[i] + offset * df)
    return float(freq[i])


def classify_response(samples: np.ndarray, x: np.ndarray, dt: float, f_r: float,
                      tolerance: float = REPEAT_TOLERANCE, max_period: int = MAX_PERIOD, modes=()) -> dict:
    """The class of a steady response from its once-per-revolution samples and a continuous signal.

    ``samples``: (revolutions, signals) Poincaré samples; ``x``: one signal, sampled every ``dt``
    over the same revolutions, for the spectrum; ``f_r``: the driving (shaft) frequency; ``modes``:
    (label, decay rate σ in 1/s) of the system's modes, to name the one a transient decays like.
    Returns {"kind": "period-n" | "quasi-periodic" | "chaotic" | "not settled", "period": n (0
    unless periodic), "frequency_hz": the asynchronous line (nan unless quasi-periodic),
    "zero_one_k": K of the 0-1 test (nan when periodic or with too few samples), "settled": whether the
    samples have settled (see the module doc), and for a response still converging "converging_to": the
    period n it converges to (else 0), "decay_rate_per_s": the samples' fitted decay σ,
    "revolutions_needed": the further revolutions until it is within the tolerance, "mode": the nearest mode}.
    """
    samples = np.asarray(samples, float).reshape(len(samples), -1)
    x = np.asarray(x, float)
    scale = float(np.ptp(x)) or 1.0
    out = {"kind": "not settled", "period": 0, "frequency_hz": float("nan"), "zero_one_k": float("nan"),
           "settled": False, "converging_to": 0, "decay_rate_per_s": float("nan"),
           "revolutions_needed": float("nan"), "mode": None}
    for n in range(1, max_period + 1):
        if len(samples) < 3 * n:
            break
        d = repeat_differences(samples, n)
        decay = envelope_decay(d, scale)
        # still converging: the most the samples can still move is the remaining differences, summed
        remaining = 0.0 if decay is None else decay["end"] / -np.expm1(-decay["rate"] * n)
        if remaining > tolerance * scale:
            sigma = decay["rate"] * f_r
            out.update(converging_to=n, decay_rate_per_s=sigma, mode=nearest_mode(sigma, modes),
                       revolutions_needed=float(np.ceil(np.log(remaining / (tolerance * scale)) / decay["rate"])))
            return out
        if decay is not None or np.max(d[len(d) // 2:]) <= tolerance * scale:
            out.update(kind=f"period-{n}", period=n, settled=True)
            return out
    if len(samples) >= MIN_SAMPLES_FOR_CHAOS:
        k = float(np.mean([zero_one_test(samples[:, s]) for s in range(samples.shape[1]) if np.ptp(samples[:, s]) > 0]))
        out["zero_one_k"] = k
        if k > CHAOS_K:
            out.update(kind="chaotic", settled=True)
            return out
    line = strongest_asynchronous_line(x, dt, f_r)
    if np.isfinite(line):
        out.update(kind="quasi-periodic", frequency_hz=line, settled=True)
    return out


def dataset_modes(ds: xr.Dataset) -> list[tuple[str, float]]:
    """(label, decay rate σ in 1/s) of a result's stable natural modes, where it holds their damping."""
    if "natural_damping_ratio" not in ds:
        return []
    stable = ds.natural_stable.values.astype(bool) if "natural_stable" in ds else np.ones(ds.sizes["mode"], bool)
    out = []
    for f, zeta, family, keep in zip(ds.natural_frequency_hz.values, ds.natural_damping_ratio.values,
                                     ds.natural_family.values, stable):
        if keep:
            out.append((f"the {f:.4g} Hz {family} mode (ζ = {zeta:.3g})", float(zeta * 2 * np.pi * f)))
    return out


def classify_result(ds: xr.Dataset, signals=("rotor_x", "rotor_y"), tolerance: float = REPEAT_TOLERANCE,
                    max_period: int = MAX_PERIOD) -> dict:
    """:func:`classify_response` of a constant-speed result, from the Poincaré samples of ``signals``, naming the
    result's natural mode nearest to the decay of a response that has not settled."""
    t = ds.time.values
    f_r = float(ds.attrs["f_r_hz"])
    samples = np.column_stack([revolution_samples(ds, s)[1] for s in signals])
    return classify_response(samples, named_signal(ds, signals[0]), float(t[1] - t[0]), f_r, tolerance, max_period,
                             dataset_modes(ds))
