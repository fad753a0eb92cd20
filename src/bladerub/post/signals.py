"""Signal analysis of a simulation result: spectra in Hz and orders, harmonics, the lines that stand out, order tracks.

The fault-feature table built from them is ``features``."""

from __future__ import annotations

import numpy as np
import xarray as xr

# the signals the feature table reads, and the variable and blade each comes from
FEATURE_SIGNALS = {
    "rotor_x": ("rotor_x", None),
    "rotor_theta_z": ("rotor_theta_z", None),
    "casing_x_acc": ("casing_x_acc", None),
    "blade1_bending": ("blade_bending", 1),
}
# A harmonic stands out when it is a local maximum of the harmonic sequence and exceeds by this
# factor a robust local floor: the median of the harmonics 2 to SPREAD orders away on either side
# (the immediate neighbours are left out, so that a broad resonance hump counts at its top), not
# counting the lines of the families that carry their own excitation, 1× (the unbalance) and
# the blade-passing multiples, which would otherwise raise the floor of their neighbours ...
PROMINENCE = 1.5
SPREAD = 4
# ... and holds at least this share of the signal's largest harmonic.
FLOOR = 1e-3


def amplitude_spectrum(x: np.ndarray, dt: float, window: str = "hann") -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum: a sinusoid of amplitude A on a bin reads A (Hann, coherent gain corrected)."""
    x = np.asarray(x, float)
    w = np.hanning(len(x) + 1)[:-1] if window == "hann" else np.ones(len(x))  # periodic Hann
    spectrum = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2.0 / w.sum()
    return np.fft.rfftfreq(len(x), dt), spectrum


def signal_source(name: str) -> tuple[str, int | None]:
    """The variable and blade (None: no blade) a signal name reads: ``rotor_x``, ``blade2_bending`` ..."""
    var, blade = FEATURE_SIGNALS.get(name, (name, None))
    if name not in FEATURE_SIGNALS and name.startswith("blade") and name.endswith("_bending"):
        var, blade = "blade_bending", int(name[5:-8])
    return var, blade


def signal(ds: xr.Dataset, name: str, prefix: str = "") -> np.ndarray:
    """A named signal's values; ``prefix`` = "poincare_": its once-per-revolution samples."""
    var, blade = signal_source(name)
    da = ds[prefix + var]
    return (da.sel(blade=blade) if blade is not None else da).values


def largest(ds: xr.Dataset, name: str) -> xr.DataArray:
    """A rub signal's (``normal_force``, ``penetration`` ...) largest values over each recorded interval, taken
    at the step rate (``<name>_max``); a result without them (an older file) gives the samples themselves."""
    return ds[f"{name}_max"] if f"{name}_max" in ds else ds[name]


def smallest(ds: xr.Dataset, name: str) -> xr.DataArray:
    """A signal's smallest values over each recorded interval at the step rate (``<name>_min``; an older file: the
    samples themselves)."""
    return ds[f"{name}_min"] if f"{name}_min" in ds else ds[name]


def contact_share(ds: xr.Dataset) -> xr.DataArray:
    """Each blade's share of the steps in contact, over each recorded interval (an older file: of the samples)."""
    return ds.contact_share if "contact_share" in ds else (ds.normal_force > 0.0).astype(float)


def harmonic_phasors(x: np.ndarray, dt: float, revolutions: int, n_max: int, t0: float = 0.0) -> np.ndarray:
    """Complex amplitudes c_k of k = 1..n_max × f_r, with x(t) ≈ Σ |c_k| cos(2π k f_r t + arg c_k).

    The record (first sample at ``t0``) holds a whole number of revolutions, so each harmonic lies
    on a bin of the Hann-windowed spectrum; the phase is referred to t = 0, where the shaft
    angle θ = Ωt is zero, so it reads as the phase against the shaft's reference mark.
    """
    x = np.asarray(x, float)
    w = np.hanning(len(x) + 1)[:-1]
    spectrum = np.fft.rfft((x - x.mean()) * w) * 2.0 / w.sum()
    orders = np.arange(1, n_max + 1)
    bins = revolutions * orders
    keep = bins < len(spectrum)
    f_r = revolutions / (len(x) * dt)
    return spectrum[bins[keep]] * np.exp(-2j * np.pi * orders[keep] * f_r * t0)


def harmonic_amplitudes(x: np.ndarray, dt: float, revolutions: int, n_max: int) -> np.ndarray:
    """Amplitudes of 1..n_max × f_r; the record holds a whole number of revolutions, so each lies on a bin."""
    return np.abs(harmonic_phasors(x, dt, revolutions, n_max))


def outstanding_harmonics(amplitudes: np.ndarray, blade_passing_order: int | tuple[int, ...] = 0) -> list[tuple[int, float]]:
    """(order, prominence) of the harmonics that stand out from their neighbours.

    Prominence is the amplitude over the median of the harmonics 2..SPREAD orders below and
    above, leaving out 1× and the multiples of ``blade_passing_order`` (the lines of other
    families; with several stages, of each stage's); where every neighbour is such a line, over
    the median of them all.
    """
    a = np.asarray(amplitudes)
    out = []
    top = a.max() if a.size else 0.0
    if not top > 0.0:   # a signal at rest (a casing no blade touches) has no peaks
        return out
    orders = (blade_passing_order,) if np.isscalar(blade_passing_order) else tuple(blade_passing_order)

    def family_line(j: int) -> bool:
        order = j + 1
        return order == 1 or any(n and order % n == 0 for n in orders)

    for i, value in enumerate(a):
        if value < FLOOR * top or any(a[j] > value for j in (i - 1, i + 1) if 0 <= j < len(a)):
            continue
        window = [j for j in range(i - SPREAD, i + SPREAD + 1) if 0 <= j < len(a) and abs(j - i) >= 2]
        background = [a[j] for j in window if not family_line(j)] or [a[j] for j in window]
        reference = float(np.median(background)) if background else 0.0
        prominence = value / reference if reference > 0 else float("inf")
        if prominence > PROMINENCE:
            out.append((i + 1, float(prominence)))
    return out


def order_track(x: np.ndarray, t: np.ndarray, theta: np.ndarray, speed_rpm: np.ndarray, n_orders: int,
                revolutions_per_block: int = 4, samples_per_revolution: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """Orders 1..n_orders against speed, by resampling at equal shaft angles, with their phase.

    The signal is interpolated (cubic spline) at ``samples_per_revolution`` equal steps of the
    rotor angle θ(t); each block of ``revolutions_per_block`` whole revolutions then holds every
    order on an FFT bin (rectangular window). Returns (mean speed of each block in rev/min,
    complex amplitudes c of shape (blocks, n_orders), with x ≈ Σ_k |c_k| cos(kθ + arg c_k) over the
    block: the phase against the shaft's reference mark θ = 0).
    """
    from scipy.interpolate import CubicSpline

    if samples_per_revolution < 2 * n_orders + 2:
        raise ValueError(f"samples_per_revolution = {samples_per_revolution} cannot resolve {n_orders} orders")
    step = 2 * np.pi / samples_per_revolution
    angles = theta[0] + step * np.arange(int((theta[-1] - theta[0]) / step) + 1)
    times = np.interp(angles, theta, t)
    resampled = CubicSpline(t, x)(times)
    block = revolutions_per_block * samples_per_revolution
    n_blocks = len(resampled) // block
    bins = revolutions_per_block * np.arange(1, n_orders + 1)
    speeds, amplitudes = np.zeros(n_blocks), np.zeros((n_blocks, n_orders), dtype=complex)
    orders = np.arange(1, n_orders + 1)
    for b in range(n_blocks):
        seg = resampled[b * block:(b + 1) * block]
        amplitudes[b] = np.fft.rfft(seg)[bins] * 2.0 / block * np.exp(-1j * orders * angles[b * block])
        speeds[b] = np.interp(times[b * block:(b + 1) * block].mean(), t, speed_rpm)
    return speeds, amplitudes
