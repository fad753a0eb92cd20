"""The keys of the system and case files: which keys each table knows, their kind and unit.

The loader (system.py, case.py) refuses any key not listed here, and :mod:`bladerub.model.schema`
turns the same tables into a JSON Schema for editors, so the two cannot drift apart.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Key:
    """One key: its kind (how the schema describes it) and what it means, with its unit."""

    kind: str   # number, positive, non_negative, integer, string, node, nodes, material, numbers, coefficient,
    #             rubbing_blades, delta0, or "table:NAME" / "tables:NAME" / "named:NAME" for nested tables
    doc: str
    minimum: float | None = None
    maximum: float | None = None


MATERIAL = {
    "density": Key("positive", "density (kg/m^3)"),
    "youngs_modulus": Key("positive", "Young's modulus (Pa)"),
    "poisson_ratio": Key("number", "Poisson's ratio, in (-1, 0.5); default 0.3", -1.0, 0.5),
}
SHAFT = {
    "element_lengths": Key("numbers", "length of each shaft element, node to node (m)"),
    "outer_diameters": Key("numbers", "outer diameter of each element (m)"),
    "inner_diameters": Key("numbers", "inner diameter of each element (m); default solid"),
    "material": Key("material", "a [materials] name, or a material table"),
}
_DIRECTION = {"xx": "X force per X motion", "xy": "X force per Y motion (cross-coupling)",
              "yx": "Y force per X motion (cross-coupling)", "yy": "Y force per Y motion"}
BEARING = {
    "node": Key("node", "shaft node of the bearing (from 1)"),
    "speeds_rpm": Key("numbers", "speeds (rev/min, ascending) of the coefficient tables; a coefficient given as a "
                                 "list has one value per speed, interpolated linearly, held beyond the ends"),
    **{f"k{d}": Key("coefficient", f"stiffness, {text} (N/m); a number or a list per speeds_rpm")
       for d, text in _DIRECTION.items()},
    "kz": Key("coefficient", "axial stiffness (N/m)"),
    **{f"c{d}": Key("coefficient", f"damping, {text} (N s/m); a number or a list per speeds_rpm")
       for d, text in _DIRECTION.items()},
    "cz": Key("coefficient", "axial damping (N s/m)"),
    "kx": Key("coefficient", "the same as kxx (the first file format)"),
    "ky": Key("coefficient", "the same as kyy (the first file format)"),
    "cx": Key("coefficient", "the same as cxx (the first file format)"),
    "cy": Key("coefficient", "the same as cyy (the first file format)"),
}
TORSIONAL_RESTRAINT = {
    "node": Key("node", "shaft node whose twist is held"),
    "stiffness": Key("positive", "torsional spring (N m/rad); without it the twist is held rigidly"),
}
DISK = {
    "node": Key("node", "shaft node of the disk"),
    "mass": Key("positive", "mass (kg)"),
    "polar_inertia": Key("positive", "polar moment of inertia J_p (kg m^2)"),
    "diametral_inertia": Key("positive", "diametral moment of inertia J_d (kg m^2)"),
    "radius": Key("positive", "radius where the blade roots sit, R_d (m)"),
    "eccentricity": Key("non_negative", "distance of the mass centre from the axis: the unbalance (m)"),
    "eccentricity_phase_deg": Key("number", "angle of the mass centre from blade 1 (degrees)"),
    "blades": Key("table:blades", "this disk's blades, one stage of several ([disks.blades]; without its 'disk' key)"),
    "casing": Key("table:casing", "the casing this disk's blades rub ([disks.casing])"),
}
BLADE_OVERRIDE = {
    "blade": Key("integer", "the blade this entry changes (from 1)", 1),
    "length": Key("positive", "this blade's length (m)"),
    "width": Key("positive", "this blade's width (m)"),
    "thickness": Key("positive", "this blade's thickness, along its bending (m)"),
    "material": Key("material", "this blade's material"),
    "stagger_angle_deg": Key("number", "this blade's stagger angle (degrees)"),
    "angle_deg": Key("number", "this blade's position on the disk (degrees; default evenly spaced)"),
}
BLADES = {
    "count": Key("integer", "number of blades, evenly spaced (0: no blades)", 0),
    "disk": Key("integer", "the [[disks]] entry the blades sit on (from 1)", 1),
    "n_modes": Key("integer", "assumed modes per field (u, v, ψ) of each blade", 1, 20),
    "length": Key("positive", "blade length, root to tip (m)"),
    "width": Key("positive", "blade width (m)"),
    "thickness": Key("positive", "blade thickness, along the bending direction (m)"),
    "material": Key("material", "a [materials] name, or a material table"),
    "stagger_angle_deg": Key("number", "stagger angle (degrees)"),
    "overrides": Key("tables:blade_override", "per-blade changes (mistuning): [[blades.overrides]] entries"),
    "shear_coefficient": Key("positive", "Timoshenko shear coefficient; default Cowper's for a rectangle"),
}
CASING = {
    "mass": Key("positive", "casing mass (kg)"),
    "kx": Key("positive", "casing mount stiffness in X (N/m)"),
    "ky": Key("positive", "casing mount stiffness in Y (N/m)"),
    "cx": Key("non_negative", "casing mount damping in X (N s/m)"),
    "cy": Key("non_negative", "casing mount damping in Y (N s/m)"),
    "radius": Key("positive", "inner radius of the casing R_c; R_c - (R_d + L) is the concentric gap (m)"),
    "friction_coefficient": Key("non_negative", "Coulomb friction coefficient μ at the tips", 0.0, 2.0),
    "contact_stiffness": Key("positive", "local stiffness of the wall or coating, the rub law's k_c (N/m); "
                                         "default kx, the paper's choice (the mount then counts twice)"),
}
DAMPING = {
    "xi1": Key("non_negative", "Rayleigh damping ratio on the first natural frequency", 0.0, 1.0),
    "xi2": Key("non_negative", "Rayleigh damping ratio on the second natural frequency", 0.0, 1.0),
}
SYSTEM = {
    "name": Key("string", "the system's name"),
    "description": Key("string", "free text"),
    "materials": Key("named:material", "named materials, [materials.NAME]"),
    "shaft": Key("table:shaft", "the shaft's elements"),
    "bearings": Key("tables:bearing", "[[bearings]], at least one"),
    "torsional_restraint": Key("table:torsional_restraint", "a node whose twist is held"),
    "disks": Key("tables:disk", "[[disks]]: rigid disks"),
    "blades": Key("table:blades", "the blades of a single-stage system (several stages: [disks.blades])"),
    "casing": Key("table:casing", "the 2-DOF casing of a single-stage system (several stages: [disks.casing])"),
    "damping": Key("table:damping", "Rayleigh damping (Eqs. 12-13)"),
    "output_node": Key("node", "the shaft node a case records unless it says otherwise (default: the bladed disk's)"),
}
CASE = {
    "name": Key("string", "the case's name (default: the file's name)"),
    "system": Key("string", "a preset name or a system TOML path (relative: to the case file's folder)"),
    "speed_rpm": Key("positive", "running speed (rev/min)"),
    "delta0_um": Key("delta0", "initial penetration δ0 (µm) of each stage's casing whose blades may rub: one number, "
                               "or a table by stage, {2 = 40}", -5000.0, 5000.0),
    "rubbing_blades": Key("rubbing_blades", 'the blades that may rub (numbers from 1, stage by stage), "all", '
                                            'or a table by stage: {1 = "all", 2 = [3]}'),
    "output_node": Key("node", "the main shaft node recorded, read by the features and figures "
                               "(default: the system's output_node, else the bladed disk's node)"),
    "output_nodes": Key("nodes", "further shaft nodes whose six DOFs are recorded"),
    "friction_coefficient": Key("non_negative", "friction coefficient, instead of the casing's", 0.0, 2.0),
}

# every table, by the name the nested keys refer to it with
TABLES = {"system": SYSTEM, "material": MATERIAL, "shaft": SHAFT, "bearing": BEARING,
          "torsional_restraint": TORSIONAL_RESTRAINT, "disk": DISK, "blades": BLADES, "blade_override": BLADE_OVERRIDE,
          "casing": CASING, "damping": DAMPING, "case": CASE}
