"""The harmonic-balance commands: ``steady`` (one periodic steady state) and ``continue`` (a branch of them)."""

from __future__ import annotations

import sys

import numpy as np

from ..errors import ConfigError
from .options import (_case_from_args, _harmonic_balance_size, _held_output_folder, _show_progress,
                      _with_cli_run_options, _write_features)


def _newton_bar(case):
    """A bar over the Newton steps of one solve, |G| against its goal beside it; (bar, on_step)."""
    from tqdm import tqdm

    bar = tqdm(desc=f"{case.name}: Newton", unit="step", file=sys.stderr)

    def on_step(iteration, norm, goal):
        bar.set_postfix_str(f"|G| = {norm:.3g} (goal {goal:.3g})", refresh=False)
        bar.update(1)
    return bar, on_step


def _harmonics_option(value: int) -> int:
    if value < 1 or value > 200:
        raise ConfigError("--harmonics", value, "a number of harmonics from 1 to 200")
    return value


def _positive_speed(name: str, value: float) -> float:
    if not np.isfinite(value) or value <= 0:
        raise ConfigError(name, value, "a speed > 0 rev/min")
    return value


def _span(text: str, name: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(":"))
    except ValueError:
        raise ConfigError(name, text, "A:B, the two ends of the range") from None
    if not (np.isfinite(a) and np.isfinite(b)) or a == b:
        raise ConfigError(name, text, "A:B with two different finite ends")
    return a, b


def cmd_steady(args) -> int:
    import warnings
    from dataclasses import replace

    from ..solvers.periodic.harmonic_balance import NewtonFailed
    from ..studies.steady import steady_state
    from ..store.runstore import replace_atomically

    case = _case_from_args(args)
    if args.speed_rpm is not None:
        case = replace(case, speed_rpm=_positive_speed("--speed-rpm", args.speed_rpm))
    n_harmonics = _harmonics_option(args.harmonics)
    with _held_output_folder(args.out) as out:
        bar, on_step = None, None
        if _show_progress(args):
            print(f"{case.name}: harmonic balance at {case.speed_rpm:g} rev/min, "
                  f"{_harmonic_balance_size(case, n_harmonics)}; the operator is built before the first Newton step",
                  file=sys.stderr)
            bar, on_step = _newton_bar(case)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                ds = steady_state(case, n_harmonics=n_harmonics, run=case.run, on_step=on_step)
            except NewtonFailed as exc:
                print(f"bladerub: error: {exc}; try more harmonics or another speed", file=sys.stderr)
                return 3
            finally:
                if bar is not None:
                    bar.close()
        for w in caught:
            print(f"bladerub: warning: {w.message}", file=sys.stderr)
        replace_atomically(out / "result.nc", lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf"))
        _write_features(ds, out)
        print(f"\nharmonic balance: H = {ds.attrs['harmonics']}, {ds.attrs['time_samples']} time samples, "
              f"{ds.attrs['newton_iterations']} Newton steps; top three harmonics hold "
              f"{ds.attrs['top_energy_fraction']:.2g} of the energy")
        print(f"written: {out / 'result.nc'}, {out / 'features.json'}, {out / 'response.png'}")
    return 0


TIMED_OUTPUTS = ("branch_at_timed.nc", "timed.nc")


def cmd_continue(args) -> int:
    from dataclasses import replace

    from ..model.case import checked_delta0_um, load_case
    from ..post.branch_plots import plot_branch
    from ..studies.branch import branch_at, compare_with_branch, continue_case, timed_points
    from ..store.runstore import replace_atomically

    case = _with_cli_run_options(load_case(args.case), args)
    if args.delta0_um is not None:
        if args.from_rpm is not None or args.to_rpm is not None:
            raise ConfigError("--delta0-um", args.delta0_um, "either --delta0-um A:B or --from-rpm/--to-rpm, not both")
        start, end = _span(args.delta0_um, "--delta0-um")
        for v in (start, end):
            checked_delta0_um("--delta0-um", v)
        parameter = "delta0"
        if args.speed_rpm is not None:
            case = replace(case, speed_rpm=_positive_speed("--speed-rpm", args.speed_rpm))
    else:
        if args.speed_rpm is not None:
            raise ConfigError("--speed-rpm", args.speed_rpm, "--delta0-um A:B with it (a speed branch has --from-rpm/--to-rpm)")
        if args.from_rpm is None or args.to_rpm is None:
            raise ConfigError("--from-rpm/--to-rpm", (args.from_rpm, args.to_rpm),
                              "both ends of the speed range (or --delta0-um A:B)")
        start, end = _positive_speed("--from-rpm", args.from_rpm), _positive_speed("--to-rpm", args.to_rpm)
        if start == end:
            raise ConfigError("--to-rpm", end, "a speed other than --from-rpm")
        parameter = "speed"
    if args.step <= 0 or not np.isfinite(args.step):
        raise ConfigError("--step", args.step, "a positive arclength step (of the scaled variables)")
    if args.stability_every < 1:
        raise ConfigError("--stability-every", args.stability_every, "a positive number of points")
    if args.timed < 0:
        raise ConfigError("--timed", args.timed, "a number of time integrations >= 0")
    n_harmonics = _harmonics_option(args.harmonics)
    progress = _show_progress(args)
    with _held_output_folder(args.out) as out:
        if progress:
            judged = "" if args.no_stability else (f"; the stability of every {args.stability_every}th point"
                                                   if args.stability_every > 1 else "; the stability of each point")
            print(f"{case.name}: a branch of up to {args.max_points} points, each a harmonic balance of "
                  f"{_harmonic_balance_size(case, n_harmonics)}{judged}", file=sys.stderr)
        branch = continue_case(case, parameter, start, end, n_harmonics=n_harmonics,
                               step=args.step, max_points=args.max_points, stability=not args.no_stability,
                               run=case.run, progress=progress, stability_every=args.stability_every)
        replace_atomically(out / "branch.nc", lambda tmp: branch.to_netcdf(tmp, engine="h5netcdf"))
        for name in TIMED_OUTPUTS:      # an earlier run's, compared with another branch
            (out / name).unlink(missing_ok=True)
        timed = None
        if args.timed:
            values = np.linspace(start, end, args.timed)
            # the harmonic balance at the time integrations' own values, each judged, to compare with them
            at = branch_at(case, branch, values, case.run, stability=not args.no_stability, progress=progress)
            replace_atomically(out / "branch_at_timed.nc", lambda tmp: at.to_netcdf(tmp, engine="h5netcdf"))
            timed = compare_with_branch(at, timed_points(case, parameter, values, case.run, progress=progress))
            replace_atomically(out / "timed.nc", lambda tmp: timed.to_netcdf(tmp, engine="h5netcdf"))
        plot_branch(branch, timed).savefig(out / "branch.png", dpi=110)
        key = branch.attrs["parameter"]
        print(f"{branch.sizes['point']} points from {branch[key].values[0]:g} to {branch[key].values[-1]:g} "
              f"{branch[key].attrs['units']} (H = {branch.attrs['harmonics']})")
        print(f"folds at: {branch.attrs['folds']}")
        if "stable" in branch:
            print(f"unstable points: {int((~branch.stable.values).sum())}; bifurcations: {branch.attrs['bifurcations']}")
        if timed is not None:
            for v, d, s in zip(timed[key].values, timed.branch_difference.values, timed.nearest_segment_stable.values):
                print(f"  time integration at {v:g}: " + (f"{100 * d:.3g} % from the branch there "
                                                          f"({'stable' if s else 'unstable'})" if np.isfinite(d)
                                                          else "beyond the branch's reach"))
        print(f"written: {out / 'branch.nc'}, {out / 'branch.png'}"
              + (f", {out / 'branch_at_timed.nc'}, {out / 'timed.nc'}" if timed is not None else ""))
    return 0
