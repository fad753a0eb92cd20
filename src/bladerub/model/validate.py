"""Checks of the numbers and names in system and case files, and the TOML reader they share.

Every check raises :class:`ConfigError` naming the field, the value and what is expected, so
that the CLI can print one line and exit with code 2.
"""

from __future__ import annotations

import json
import math
import numbers
import re
import tomllib
from typing import Any

from ..errors import ConfigError
from . import keys
from .keys import MAX_LENGTH_M


def finite_number(path: str, value: Any) -> float:
    # numbers.Real: what TOML gives (int, float) and what Python code may hand over (numpy's scalars)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(path, value, "a number")
    try:
        v = float(value)  # an integer beyond the float range (~1.8e308) raises OverflowError here
    except OverflowError:
        # not the value itself in the message: past 4300 digits Python refuses to print it
        raise ConfigError(path, None, f"a finite number, not an integer of {_digits(value)} digits") from None
    if not math.isfinite(v):
        raise ConfigError(path, value, "a finite number")
    return v


def positive_number(path: str, value: Any, unit: str) -> float:
    v = finite_number(path, value)
    if v <= 0.0:
        raise ConfigError(path, value, f"a positive number ({unit})")
    return v




def length_m(path: str, value: Any, what: str, allow_zero: bool = False) -> float:
    """A positive (or, with allow_zero, non-negative) length in metres, refusing sizes that read as mm or µm."""
    v = non_negative(path, value, "m") if allow_zero else positive_number(path, value, "m")
    top = MAX_LENGTH_M[what]
    if v > top:
        raise ConfigError(path, v, f"a {what} in metres, at most {top:g} m (was it given in millimetres"
                                   f"{' or micrometres' if what == 'eccentricity' else ''}?)")
    return v


def non_negative(path: str, value: Any, unit: str) -> float:
    v = finite_number(path, value)
    if v < 0.0:
        raise ConfigError(path, value, f"a number >= 0 ({unit})")
    return v


def as_integer(path: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ConfigError(path, value, f"an integer >= {minimum}")
    return int(value)


def as_table(path: str, value: Any) -> dict:
    if not isinstance(value, dict):
        raise ConfigError(path, value, "a table")
    return value


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def field_name(path: str, key: Any) -> str:
    """The field name of a key in a table, spelled as in TOML: quoted unless bare.

    A user's key can hold anything, a newline included; quoting keeps the error message one line.
    """
    key = str(key)  # System.from_dict may be handed a dict with keys of any type
    name = key if _BARE_KEY.fullmatch(key) else json.dumps(key)
    return f"{path}.{name}" if path else name


def no_unknown_keys(path: str, table: dict, known: set[str]) -> None:
    for key in table:
        if key not in known:
            expected = ", ".join(sorted(known))
            raise ConfigError(field_name(path, key), table[key], f"no such key; known keys here: {expected}")


def _digits(value: int) -> str:
    """'about N' decimal digits of an integer, without str(), which refuses more than 4300."""
    return f"about {int(abs(value).bit_length() * math.log10(2)) + 1}"


# an integer of more bits is beyond the float range (and, past 4300 digits, cannot even be printed)
_MAX_INT_BITS = 1024


def no_huge_integers(data: Any) -> None:
    """Reject integers no field can hold before any check puts one in an error message.

    TOML reads hexadecimal, octal and binary literals of any length, and Python refuses to turn an
    integer of more than 4300 decimal digits into text, so such a value would break ConfigError's
    own message. Iterative, and safe on shared or cyclic containers (System.from_dict takes dicts).
    """
    stack, seen = [("", data)], set()
    while stack:
        path, value = stack.pop()
        if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > _MAX_INT_BITS:
            raise ConfigError(path, None, f"a number of sensible size, not an integer of {_digits(value)} digits")
        if isinstance(value, (dict, list)):
            if id(value) in seen:
                continue
            seen.add(id(value))
            if isinstance(value, dict):
                stack.extend((field_name(path, k), v) for k, v in value.items())
            else:
                stack.extend((f"{path}[{i}]", v) for i, v in enumerate(value))



def parse_toml(text: str, origin: str) -> dict:
    """TOML text as a dict; anything tomllib refuses (or chokes on) as a ConfigError on ``origin``."""
    try:
        return tomllib.loads(text.removeprefix("\ufeff"))   # a byte-order mark, as some editors write, is no content
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(origin, None, f"valid TOML ({exc})") from None
    except RecursionError:  # tomllib recurses once per level of nested arrays and inline tables
        raise ConfigError(origin, None, "valid TOML with arrays and inline tables nested less deeply") from None
    except ValueError as exc:  # int() refuses a decimal literal of more than 4300 digits
        reason = str(exc).split(";")[0]  # without its advice to call sys.set_int_max_str_digits()
        raise ConfigError(origin, None, f"valid TOML with numbers of sensible size ({reason})") from None


def within_bounds(table: str, d: Any, path: str = "") -> None:
    """Every number of a file's table, and of the tables inside it, within its key's absolute bounds (keys.py).

    Run after the parts' own checks, which say first what is of the wrong kind, sign or unit; this
    catches the magnitudes no part of a rotor has (a 1e-300 m element, a 1e308 kg disk).
    """
    spec = keys.TABLES[table]
    if not isinstance(d, dict):
        return
    for name, value in d.items():
        key = spec.get(name)
        if key is None:
            continue
        field = field_name(path, name)
        kind = key.kind
        form, _, inner = kind.partition(":")
        if form == "table" or (kind == "material" and isinstance(value, dict)):
            within_bounds(inner or "material", value, field)
        elif form == "tables" and isinstance(value, list):
            for i, entry in enumerate(value):
                within_bounds(inner, entry, f"{field}[{i}]")
        elif form == "named" and isinstance(value, dict):
            for entry_name, entry in value.items():
                within_bounds(inner, entry, field_name(field, entry_name))
        elif isinstance(value, list):
            for i, x in enumerate(value):
                _bounded(f"{field}[{i}]", x, key)
        else:
            _bounded(field, value, key)


def _bounded(path: str, value: Any, key: keys.Key) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return
    low = -math.inf if key.minimum is None else key.minimum
    high = math.inf if key.maximum is None else key.maximum
    if not low <= value <= high:
        span = (f"from {low:g} to {high:g}" if key.minimum is not None and key.maximum is not None
                else f"at least {low:g}" if key.maximum is None else f"at most {high:g}")
        raise ConfigError(path, value, f"a value {span} for the {key.doc}")


# Beyond this ratio of a system's largest to its smallest stiffness (or mass), its matrices hold
# no digits of the smaller part: double precision keeps 16, an eigen solve or a step loses some.
MAX_SPREAD = 1e12


def well_conditioned(quantity: str, parts: list[tuple[float, str, str]]) -> None:
    """Refuse a system whose largest ``quantity`` ("stiffness (N/m)", "mass (kg)") exceeds its smallest by
    more than MAX_SPREAD. ``parts``: (value, field, what) of each part; the error names both ends."""
    parts = [p for p in parts if p[0] > 0]
    if len(parts) < 2:
        return
    top, bottom = max(parts), min(parts)
    if top[0] > MAX_SPREAD * bottom[0]:
        raise ConfigError(top[1], None, f"a {quantity} within {MAX_SPREAD:g} times the system's smallest: "
                                        f"the {top[2]}, {top[0]:.3g}, is {top[0] / bottom[0]:.2g} times the "
                                        f"{bottom[2]} ({bottom[1]}), {bottom[0]:.3g}: the matrices would keep "
                                        "no digit of the smaller")
