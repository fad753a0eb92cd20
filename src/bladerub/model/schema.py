"""JSON Schemas of the system and case files, built from the loader's own key tables (keys.py).

Editors with a TOML language server (Taplo, Even Better TOML) complete and check a file against
them: ``bladerub schema system > bladerub-system.schema.json``. The loader stays the judge of
what a file means (ranges that depend on other fields, node numbers, blades inside the casing).
"""

from __future__ import annotations

from typing import Any

from ..errors import ConfigError
from .keys import CASE_TABLES, TABLES, Key

_MATERIAL_REF = {"anyOf": [{"type": "string"}, {"$ref": "#/$defs/material"}]}


def _bounds(key: Key) -> dict[str, float]:
    """The key's absolute bounds, as JSON Schema states them of a number."""
    return {k: v for k, v in (("minimum", key.minimum), ("maximum", key.maximum)) if v is not None}


def _value(key: Key) -> dict[str, Any]:
    kind = key.kind
    if kind.startswith(("table:", "tables:", "named:")):
        form, name = kind.split(":")
        ref = {"$ref": f"#/$defs/{name}"}
        out = {"table": ref, "tables": {"type": "array", "items": ref},
               "named": {"type": "object", "additionalProperties": ref}}[form]
    elif kind in ("coefficient", "numbers"):      # a number or a list of them, each within the bounds
        number = {"type": "number", **_bounds(key)}
        numbers = {"type": "array", "items": number}
        out = {"anyOf": [number, numbers]} if kind == "coefficient" else numbers
    elif kind == "material":
        out = dict(_MATERIAL_REF)
    elif kind == "delta0":
        number = {"type": "number", "minimum": key.minimum, "maximum": key.maximum}
        out = {"anyOf": [number, {"type": "object", "propertyNames": {"pattern": "^[1-9][0-9]*$"},
                                  "additionalProperties": number}]}
    elif kind == "rubbing_blades":
        chosen = [{"type": "array", "items": {"type": "integer", "minimum": 1}}, {"const": "all"}]
        by_stage = {"type": "object", "propertyNames": {"pattern": "^[1-9][0-9]*$"},
                    "additionalProperties": {"anyOf": chosen}}
        out = {"anyOf": [*chosen, by_stage]}
    else:
        out = {"number": {"type": "number"}, "positive": {"type": "number", "exclusiveMinimum": 0},
               "non_negative": {"type": "number", "minimum": 0}, "integer": {"type": "integer"},
               "node": {"type": "integer", "minimum": 1}, "nodes": {"type": "array", "items": {"type": "integer", "minimum": 1}},
               "string": {"type": "string"}}[kind]
        out = {**out, **_bounds(key)}
    return {**out, "description": key.doc}


def _table(name: str) -> dict[str, Any]:
    return {"type": "object", "additionalProperties": False,
            "properties": {k: _value(key) for k, key in TABLES[name].items()}}


SCHEMAS = {"system": ("system", "bladerub system file"), "case": ("case", "bladerub case file")}


def json_schema(which: str) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a system file ("system") or a case file ("case")."""
    if which not in SCHEMAS:
        raise ConfigError("schema", which, f"one of {', '.join(SCHEMAS)}")
    root, title = SCHEMAS[which]
    schema = {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title, **_table(root)}
    if which == "system":
        schema["required"] = ["shaft", "bearings"]
        schema["$defs"] = {name: _table(name) for name in TABLES if name != "system" and name not in CASE_TABLES}
    else:
        schema["required"] = ["speed_rpm"]
        schema["$defs"] = {name: _table(name) for name in CASE_TABLES if name != "case"}
    return schema
