"""Case 4 with the paper's k_c = k_cX and with casing.contact_stiffness: peak and mean F_n, rotor 8×.

    python scripts/contact_stiffness_case4.py [--values 3e6,1e7,3e7] [--dt 4e-5]

Prints one table row per contact stiffness (none: the paper's law), with the change from the
paper's law; the numbers are in docs/rubbing.md.
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import replace
from pathlib import Path

from bladerub.model.case import BUILTIN_CASES
from bladerub.post.features import fault_features
from bladerub.store.presets import read_text
from bladerub.studies.simulate import simulate


def measure(contact_stiffness: float | None, folder: Path, dt: float) -> dict:
    text = read_text("test-rig")[0]
    if contact_stiffness is not None:
        text = text.replace("[casing]\n", f"[casing]\ncontact_stiffness = {contact_stiffness!r}\n")
    path = folder / f"rig-{contact_stiffness}.toml"
    path.write_text(text, encoding="utf-8")
    case = BUILTIN_CASES["case4"]
    case = replace(case, system=str(path), run=replace(case.run, dt=dt))
    features = fault_features(simulate(case))
    blades = features["blades"]
    return {"peak": max(b["peak_normal_force_n"] for b in blades),
            "mean": sum(b["mean_normal_force_n"] for b in blades) / len(blades),
            "x8": features["signals"]["rotor_x"]["harmonics"][7]}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--values", default="3e6,1e7,3e7", help="contact stiffnesses (N/m) beside the paper's law")
    p.add_argument("--dt", type=float, default=4e-5, help="time step (s)")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rows = [(None, measure(None, Path(tmp), args.dt))]
        rows += [(k, measure(k, Path(tmp), args.dt)) for k in (float(v) for v in args.values.split(","))]
    ref = rows[0][1]
    print("| casing.contact_stiffness (N/m) | peak F_n (N) | mean F_n, 4 blades (N) | rotor X 8× (µm) |")
    print("|---|---|---|---|")
    for k, m in rows:
        label = "none (k_c = k_cX, the paper)" if k is None else f"{k:.3g}"
        cells = [f"{m[q] * s:.4g}" + ("" if k is None else f" ({100 * (m[q] / ref[q] - 1):+.0f} %)")
                 for q, s in (("peak", 1), ("mean", 1), ("x8", 1e6))]
        print(f"| {label} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
