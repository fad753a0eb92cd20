"""Figures of parameter sweeps: cascades (waterfalls) and rub maps.

As in plotting.py, each function takes a result Dataset and returns a matplotlib Figure; nothing
here computes physics. Run-up figures are in runup_plots.py, their shared helpers in figure_kit.py.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402

from .figure_kit import (_check_orders, _display, _label_line_end, _legend_below, _log_cmap, _norm,  # noqa: E402
                         _order_label, _pick, _require, _signal_units, _units, _with_case, _with_units)

# a waterfall draws at most this many frequency columns (the largest line of each group of bins)
MAX_COLUMNS = 800
# with more blades than this, a rub map's per-blade lines are told apart by a colour bar
MAX_LEGEND_BLADES = 6



def waterfall_orders(ds: xr.Dataset, max_order: int) -> list[int]:
    """The engine orders a sweep's waterfall draws: 1×, 2×, the highest order asked and every stage's
    blade-passing order (the sweep's ``blade_passing_orders``) and its multiples up to it."""
    passing = [int(n) for n in np.atleast_1d(ds.attrs.get("blade_passing_orders", [])) if n > 0]
    return sorted({1, 2, int(max_order)} | {k * n for n in passing for k in range(1, max_order // n + 1)})


def plot_waterfall(ds: xr.Dataset, signal: str = "rotor_x", delta0_um: float | None = None,
                   mu: float | None = None, max_hz: float | None = None, orders=(1, 2, 3, 4, 8),
                   log: bool = True):
    """Cascade of one signal's spectra against speed for one (δ0, μ) point of a sweep.

    x = frequency (Hz), y = speed (rev/min), colour = amplitude (log scale unless log=False).
    Engine-order lines f = k·speed/60 are drawn dashed and labelled "k×" (each line's gid is
    "order_k"); the rotor's natural frequencies, where the Dataset holds `natural_frequency_hz`,
    are drawn per mode as orange dots joined by thin lines (gid "natural_mode_<mode>").
    delta0_um and mu pick the point (default: the first; the title says so when there are several).
    max_hz defaults to 1.2 times the highest order line at the top speed, within the grid.
    A spectrum with more bins than MAX_COLUMNS is drawn at the largest line in each group of
    bins, so that narrow lines stay visible at any width.
    """
    _require(ds, ["spectrum"], "plot_waterfall")
    spec = ds["spectrum"]
    for dim in ("speed_rpm", "frequency_hz", "signal"):
        if dim not in spec.dims:
            raise ValueError(f"plot_waterfall needs `spectrum` to have a {dim!r} dimension (it has {spec.dims})")
    names = [str(s) for s in ds.signal.values]
    if signal not in names:
        raise ValueError(f"signal {signal!r} is not in the sweep; available: {names}")
    orders = _check_orders(orders)
    sub = ds
    sub, d_label, d_note = _pick(sub, "delta0_um", delta0_um, "δ0", " µm")
    sub, m_label, m_note = _pick(sub, "mu", mu, "μ")
    amp = sub["spectrum"].sel(signal=signal)
    extra = [d for d in amp.dims if d not in ("speed_rpm", "frequency_hz")]
    if extra:
        raise ValueError(f"plot_waterfall cannot reduce the spectrum's dimension(s) {extra}; select them first")
    amp = amp.transpose("speed_rpm", "frequency_hz")
    speeds = amp.speed_rpm.values.astype(float)
    freqs = amp.frequency_hz.values.astype(float)

    if max_hz is None:
        max_hz = 1.2 * max(orders) * np.nanmax(speeds) / 60.0 if orders else freqs[-1]
    max_hz = min(float(max_hz), float(freqs[-1]))
    keep = freqs <= max_hz
    units = _signal_units(ds, "spectrum", signal)
    scale, shown_units = _display(units)
    values = amp.values[:, keep] * scale
    shown_freqs = freqs[keep]
    if values.shape[1] > MAX_COLUMNS:
        group = int(np.ceil(values.shape[1] / MAX_COLUMNS))
        cut = values.shape[1] // group * group
        values = values[:, :cut].reshape(len(speeds), -1, group).max(axis=2)
        shown_freqs = shown_freqs[:cut].reshape(-1, group).mean(axis=1)

    fig, ax = plt.subplots(figsize=(10, 6.5), constrained_layout=True)
    mesh = ax.pcolormesh(shown_freqs, speeds, values, shading="nearest", cmap=_log_cmap(),
                         norm=_norm(values, log), rasterized=True)
    cbar = fig.colorbar(mesh, ax=ax, pad=0.01)
    cbar.set_label(f"{signal} amplitude ({shown_units})" if shown_units else f"{signal} amplitude")
    xlim = (float(freqs[keep][0]), max_hz)
    pad = 0.5 * (speeds[1] - speeds[0]) if len(speeds) > 1 else max(abs(speeds[0]) * 0.05, 1.0)
    ylim = (float(speeds.min()) - abs(pad), float(speeds.max()) + abs(pad))

    handles = []
    if "natural_frequency_hz" in ds:
        nat = ds["natural_frequency_hz"]
        nat = nat.sel(speed_rpm=speeds) if "speed_rpm" in nat.dims else nat
        modes = nat["mode"].values if "mode" in nat.dims else [None]
        for m in modes:
            line = nat.sel(mode=m) if m is not None else nat
            (h,) = ax.plot(np.broadcast_to(line.values, speeds.shape), speeds, "-o", color="tab:orange", lw=0.8,
                           ms=3, mec="k", mew=0.4, gid=f"natural_mode_{m}")
        handles.append(h)
        h.set_label("natural frequencies (Campbell)")
    if orders:
        s_line = np.linspace(min(0.0, float(speeds.min())), float(speeds.max()) + abs(pad), 200)
        for k in orders:
            f_line = k * s_line / 60.0
            (h,) = ax.plot(f_line, s_line, "--", color="white", lw=0.9, gid=f"order_{k:g}")
            _label_line_end(ax, f_line, s_line, _order_label(k), xlim, ylim, "white")
        h.set_label("engine orders f = k·n/60")
        handles.append(h)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(f"rotating speed ({_units(ds.speed_rpm, 'rev/min')})")
    where = ", ".join(s for s in (d_label, m_label) if s)
    notes = "; ".join(s for s in (d_note, m_note) if s)
    title = f"Cascade of {signal} spectra" + (f" at {where}" if where else "")
    title = _with_case(ds, title)
    if notes:
        title += f"\n({notes}; pass delta0_um= / mu= to choose)"
    ax.set_title(title, fontsize=10)
    _legend_below(fig, handles)
    return fig


def plot_rub_map(ds: xr.Dataset, mu: float | None = None, blade: int | None = None):
    """Maps over speed × δ0 of the peak normal rub force and the contact fraction, for one μ.

    Each quantity is the maximum over blades, or that of the chosen blade. With several δ0 values
    the two panels are colour maps (x = speed, y = δ0, one cell per simulation); with one δ0 they
    are lines against speed (the maximum, or the chosen blade, bold; gid "rub_line"), with each
    blade thin behind it when no blade is chosen.
    """
    _require(ds, ["peak_normal_force", "contact_fraction"], "plot_rub_map")
    for var in ("peak_normal_force", "contact_fraction"):
        for dim in ("speed_rpm", "blade"):
            if dim not in ds[var].dims:
                raise ValueError(f"plot_rub_map needs `{var}` to have a {dim!r} dimension (it has {ds[var].dims})")
    if ds.sizes["blade"] == 0:
        raise ValueError("plot_rub_map: the sweep has no blades")
    blades = [int(b) for b in ds.blade.values]
    if blade is not None and int(blade) not in blades:
        raise ValueError(f"blade {blade!r} is not in the sweep; available: {blades}")
    sub, m_label, m_note = _pick(ds, "mu", mu, "μ")
    has_delta = "delta0_um" in sub["peak_normal_force"].dims
    quantities = []
    for var, name, default_units in (("peak_normal_force", "peak normal force", "N"),
                                     ("contact_fraction", "contact fraction", "1")):
        da = sub[var]
        per_blade = da
        da = da.sel(blade=blade) if blade is not None else da.max("blade", skipna=True)
        dims = ("speed_rpm", "delta0_um") if has_delta else ("speed_rpm",)
        extra = [d for d in da.dims if d not in dims]
        if extra:
            raise ValueError(f"plot_rub_map cannot reduce the dimension(s) {extra} of `{var}`; select them first")
        quantities.append((da.transpose(*dims), per_blade, name, _units(ds[var], default_units)))

    which = f"blade {blade}" if blade is not None else "max over blades"
    speeds = sub.speed_rpm.values.astype(float)
    speed_label = f"rotating speed ({_units(ds.speed_rpm, 'rev/min')})"
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    if has_delta and sub.sizes["delta0_um"] > 1:
        deltas = sub.delta0_um.values.astype(float)
        for ax, (da, _, name, units), cmap in zip(axes, quantities, ("magma", "viridis")):
            values = da.values.T  # rows: δ0, columns: speed
            top = np.nanmax(values) if np.isfinite(values).any() else 0.0
            # from zero to the largest value: contact fractions of a few per cent stay readable
            norm = Normalize(0.0, top if top > 0 else 1.0)
            mesh = ax.pcolormesh(speeds, deltas, values, shading="nearest", cmap=cmap, norm=norm)
            cbar = fig.colorbar(mesh, ax=ax, pad=0.01)
            cbar.set_label(_with_units(name, units))
            ax.set_xlabel(speed_label)
            ax.set_ylabel(f"initial penetration δ0 ({_units(ds.delta0_um, 'µm')})")
            ax.set_title(f"{name}, {which}", fontsize=10)
    else:
        many = len(blades) > MAX_LEGEND_BLADES
        cmap = plt.get_cmap("viridis")
        for ax, (da, per_blade, name, units) in zip(axes, quantities):
            if blade is None:
                for i, b in enumerate(blades):
                    ax.plot(speeds, np.ravel(per_blade.sel(blade=b).values), "-", lw=0.8, alpha=0.6,
                            color=cmap(i / max(len(blades) - 1, 1)) if many else None,
                            label=f"blade {b}")
                if many:     # many blades: a colour bar instead of a legend entry each
                    from matplotlib.cm import ScalarMappable

                    fig.colorbar(ScalarMappable(Normalize(blades[0], blades[-1]), cmap), ax=ax,
                                 pad=0.01).set_label("blade")
            ax.plot(speeds, np.ravel(da.values), "k-o", ms=3, lw=1.6, gid="rub_line",
                    label=which)
            ax.set_xlabel(speed_label)
            ax.set_ylabel(_with_units(name, units))
            ax.set_title(f"{name}, {which}", fontsize=10)
            ax.grid(alpha=0.3)
        axes[1].set_ylim(-0.02, 1.02)
        lines = axes[0].get_lines()
        _legend_below(fig, lines[-1:] + ([] if blade is None and many else lines[:-1]))  # the bold line first
    title = "Rub map"
    if not (has_delta and sub.sizes["delta0_um"] > 1) and "delta0_um" in sub.coords:
        title += f" at δ0 = {float(np.ravel(sub.delta0_um.values)[0]):g} µm"
    if m_label:
        title += f", {m_label}"
    title = _with_case(ds, title)
    if m_note:
        title += f"  ({m_note}; pass mu= to choose)"
    fig.suptitle(title, fontsize=11)
    return fig
