"""A small TOML writer for the tests that mutate a system description and write it back."""

from __future__ import annotations

import math
import re
import tomllib


class Raw(str):
    """A TOML literal written as is: dates and times, a hexadecimal integer of any length."""


def parsed(data):
    """data with each Raw literal replaced by what TOML reads it as (a datetime, an int)."""
    if isinstance(data, Raw):
        return tomllib.loads(f"v = {data}")["v"]
    if isinstance(data, dict):
        return {k: parsed(v) for k, v in data.items()}
    if isinstance(data, list):
        return [parsed(v) for v in data]
    return data


_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _key(k: str) -> str:
    return k if _BARE.fullmatch(k) else _string(k)


def _string(s: str) -> str:
    """A TOML basic string (json.dumps would write characters beyond U+FFFF as surrogate pairs: not TOML)."""
    out = []
    for c in s:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 0x20 or ord(c) == 0x7F:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def _value(v) -> str:
    if isinstance(v, Raw):
        return str(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def _is_table_array(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _write_table(lines: list[str], prefix: str, table: dict) -> None:
    for k, v in table.items():
        if not isinstance(v, dict) and not _is_table_array(v):
            lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in table.items():
        name = f"{prefix}.{_key(k)}" if prefix else _key(k)
        if isinstance(v, dict):
            lines.extend(["", f"[{name}]"])
            _write_table(lines, name, v)
        elif _is_table_array(v):
            for item in v:
                lines.extend(["", f"[[{name}]]"])
                _write_table(lines, name, item)


def to_toml(data: dict) -> str:
    lines: list[str] = []
    _write_table(lines, "", data)
    return "\n".join(lines) + "\n"
