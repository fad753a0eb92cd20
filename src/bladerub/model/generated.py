"""A generated family of compressor-like machines, for tests and benchmarks at a real machine's size.

``generated_machine(stages, blades, elements, anisotropic)`` builds a steel shaft of ``elements`` equal
elements between two bearings, with ``stages`` bladed disks spread over its middle half, each stage
``blades`` titanium blades (stage k's blades a little shorter than stage k − 1's, as a compressor's
are), its own casing, and optionally one mistuned blade. The bearings are isotropic, or anisotropic
fluid-film-like ones (kyy ≠ kxx, kxy = −kyx rising with speed, given as speed tables). The numbers
are made up to look like a small axial compressor; nothing here is a real machine. It is written as
the tables of a system file and loaded by ``System.from_dict``, so it is checked as a file is.
"""

from __future__ import annotations

import numpy as np

from .system import System

SPAN_M = 1.2            # bearing to bearing
SHAFT_DIAMETER_M = 0.08
DISK_RADIUS_M = 0.14
FIRST_BLADE_LENGTH_M = 0.06
# each stage's blades shorter than the last's by this share, as in a compressor's stages
BLADE_TAPER = 0.12
# the table of the anisotropic bearings: speeds (rev/min), direct stiffness rising with the speed,
# cross-coupling kxy = −kyx growing as a fluid film's does
BEARING_SPEEDS_RPM = (0.0, 5000.0, 10000.0, 15000.0)


def generated_machine(stages: int = 2, blades: int | tuple[int, ...] = (24, 30), elements: int = 20,
                      anisotropic: bool = True, mistuned: bool = True, n_modes: int = 3) -> System:
    """A machine of ``stages`` bladed disks of ``blades`` blades each (an int, or one count per stage) on a shaft
    of ``elements`` elements (at least 2 more than the stages), on isotropic or anisotropic speed-tabled bearings;
    with ``mistuned``, the last stage's third blade is 0.5 % longer."""
    counts = (blades,) * stages if isinstance(blades, int) else tuple(blades)
    if len(counts) != stages:
        raise ValueError(f"{stages} stages need {stages} blade counts, not {counts}")
    if elements < stages + 2:
        raise ValueError(f"{elements} shaft elements cannot hold {stages} disks between two bearings")
    n_nodes = elements + 1
    # the disks on nodes spread over the shaft's middle half
    disk_nodes = np.unique(np.round(np.linspace(0.3, 0.7, stages) * elements).astype(int) + 1)
    if len(disk_nodes) < stages:
        raise ValueError(f"{elements} shaft elements are too few to give {stages} disks nodes of their own")
    data: dict = {
        "name": f"generated-{stages}x{'-'.join(map(str, counts))}-{elements}el-{'aniso' if anisotropic else 'iso'}",
        "description": "generated compressor-like machine (bladerub.model.generated); made-up numbers",
        "materials": {"steel": {"density": 7800.0, "youngs_modulus": 2.0e11, "poisson_ratio": 0.3},
                      "titanium": {"density": 4430.0, "youngs_modulus": 1.14e11, "poisson_ratio": 0.34}},
        "shaft": {"material": "steel", "element_lengths": [SPAN_M / elements] * elements,
                  "outer_diameters": [SHAFT_DIAMETER_M] * elements},
        "bearings": [_bearing(node, anisotropic) for node in (1, n_nodes)],
        "torsional_restraint": {"node": 1},
        "disks": [],
        "damping": {"xi1": 0.02, "xi2": 0.02},
    }
    for k, (node, count) in enumerate(zip(disk_nodes, counts)):
        length = FIRST_BLADE_LENGTH_M * (1.0 - BLADE_TAPER) ** k
        mass = 8.0 * (1.0 - 0.1 * k)
        radius = DISK_RADIUS_M * (1.0 - 0.05 * k)
        blade_set = {"count": int(count), "length": length, "width": 0.5 * length, "thickness": 0.05 * length,
                     "material": "titanium", "stagger_angle_deg": 35.0, "n_modes": n_modes}
        if mistuned and k == stages - 1 and count >= 3:
            blade_set["overrides"] = [{"blade": 3, "length": 1.005 * length}]
        data["disks"].append({
            "node": int(node), "mass": mass, "polar_inertia": 0.5 * mass * radius**2,
            "diametral_inertia": 0.25 * mass * radius**2, "radius": radius,
            "eccentricity": 2.0e-5, "eccentricity_phase_deg": 90.0 * k,
            "blades": blade_set,
            "casing": {"mass": 10.0, "kx": 8.0e6, "ky": 9.0e6, "cx": 2000.0, "cy": 2000.0,
                       "radius": radius + 1.005 * length + 1.5e-3, "friction_coefficient": 0.15},
        })
    return System.from_dict(data)


def _bearing(node: int, anisotropic: bool) -> dict:
    if not anisotropic:
        return {"node": node, "kxx": 8.0e7, "kyy": 8.0e7, "kz": 2.0e7, "cxx": 3000.0, "cyy": 3000.0, "cz": 1000.0}
    speeds = np.array(BEARING_SPEEDS_RPM)
    rise = speeds / speeds[-1]
    return {"node": node, "speeds_rpm": list(BEARING_SPEEDS_RPM),
            "kxx": list(6.0e7 * (1.0 + 0.3 * rise)), "kyy": list(9.0e7 * (1.0 + 0.2 * rise)),
            "kxy": list(1.5e7 * rise), "kyx": list(-1.5e7 * rise),
            "cxx": [3000.0] * len(speeds), "cyy": [4000.0] * len(speeds), "cxy": [0.0] * len(speeds),
            "cyx": [0.0] * len(speeds), "kz": 2.0e7, "cz": 1000.0}
