"""Case 4 with the casing radius (the clearance) changed and δ0 kept: the contact arc and the forces.

    python scripts/clearance_case4.py [--radii 0.2225,0.224,0.226,0.230]

For each casing radius: the concentric gap g0, the eccentricity e_c = g0 + δ0, the half-angle of
the arc where an undeformed rotor's tip is inside the casing, arccos(g0 / e_c), and from the run the
contact fraction, peak and mean F_n of blade 1. The numbers are in docs/input-files.md.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from bladerub import BUILTIN_CASES, load_system, simulate


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--radii", default="0.2225,0.224,0.226,0.230", help="casing radii (m)")
    args = p.parse_args()
    rig, case = load_system("test-rig"), BUILTIN_CASES["case4"]
    tip = rig.bladed_disk.radius + max(b.length for b in rig.blades.blades)
    print("| casing.radius (m) | g0 (mm) | e_c (mm) | arc half-angle, rigid (deg) | contact fraction, blade 1 "
          "| peak F_n (N) | mean F_n (N) |")
    print("|---|---|---|---|---|---|---|")
    for radius in (float(r) for r in args.radii.split(",")):
        ds = simulate(replace(case, system=rig.replace("casing.radius", radius)))
        gap = radius - tip
        ecc = float(ds.casing_offset.sel(stage=1))       # g0 + δ0
        fn = ds.normal_force.sel(blade=1).values
        print(f"| {radius:g} | {gap * 1e3:.2f} | {ecc * 1e3:.3f} | {np.degrees(np.arccos(gap / ecc)):.2f} "
              f"| {np.mean(fn > 0):.4f} | {fn.max():.2f} | {fn.mean():.3f} |")


if __name__ == "__main__":
    main()
