"""The one mapping-to-dataclass reader every parameter class uses.

:func:`read_dataclass` builds a frozen parameter dataclass from the keys of a mapping
that name its fields: each value is checked against the field's annotation (``float``,
``int``, ``bool``, ``str``, unions with ``None``, a footprint polygon), then the class's
own ``__post_init__`` checks ranges. Every failure is a ``ConfigError`` that names the
key's full path in the file, the value and what is allowed, so the CLI exits 2 with one
line. Fields whose type is another dataclass are not read here: the caller passes them
(``fixed``).
"""

from __future__ import annotations

import re
from dataclasses import fields
from typing import Any, Mapping

import yaml

from .errors import ConfigError

_SCALARS = ("float", "int", "bool", "str", "None")
_EXPECTED = {"float": "a number", "int": "an integer", "bool": "true or false", "str": "a string",
             "None": "null", "polygon": "a polygon [[x, y], ...] in metres",
             "triple": "a list of 3 numbers [x, y, theta]", "names": "a list of names"}


def kind_of(value: Any) -> str:
    """How a YAML value reads in an error message: ``a string ('big')``, ``a list``."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if isinstance(value, (int, float)):
        return f"a number ({value!r})"
    if isinstance(value, str):
        return f"a string ({value!r})"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return type(value).__name__


def _choices(annotation: str) -> tuple[str, ...] | None:
    """The scalar kinds a field annotation allows, or None when it is not a scalar field."""
    if annotation.startswith("tuple[tuple[float, float]"):
        return ("polygon",) + (("None",) if annotation.endswith("None") else ())
    if annotation == "tuple[float, float, float]":
        return ("triple",)
    if annotation == "tuple[str, ...]":
        return ("names",)
    parts = tuple(p.strip() for p in annotation.split("|"))
    return parts if all(p in _SCALARS for p in parts) else None


def readable_fields(cls) -> dict[str, tuple[str, ...]]:
    """Field name -> allowed kinds, for the fields of ``cls`` a file can set."""
    out = {}
    for f in fields(cls):
        kinds = _choices(f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type)))
        if kinds is not None and not f.name.startswith("_"):
            out[f.name] = kinds
    return out


def _polygon(value: Any):
    if isinstance(value, str):            # Nav2's string form "[[x, y], ...]"
        if value.strip() in ("", "[]"):
            return None
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError:
            raise ValueError from None
    if value is None or value == []:
        return None
    if not (isinstance(value, list) and all(isinstance(p, list) and len(p) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in p) for p in value)):
        raise ValueError
    return tuple((float(x), float(y)) for x, y in value)


def coerce(value: Any, kinds: tuple[str, ...]) -> Any:
    """``value`` as the first of ``kinds`` it is (ints widen to float); ValueError if none."""
    for k in kinds:
        if k == "None" and value is None:
            return None
        if k == "bool" and isinstance(value, bool):
            return value
        if k == "float" and isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        if k == "int" and isinstance(value, (int, float)) and not isinstance(value, bool) and float(value).is_integer():
            return int(value)
        if k == "str" and isinstance(value, str):
            return value
        if k == "polygon":
            try:
                return _polygon(value)
            except ValueError:
                continue
        if k == "triple" and isinstance(value, (list, tuple)) and len(value) == 3 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            return tuple(float(v) for v in value)
        if k == "names" and isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
            return tuple(value)
    raise ValueError(" or ".join(_EXPECTED[k] for k in kinds))


def read_dataclass(cls, values: Mapping[str, Any], *, source: str, paths: Mapping[str, str] | None = None,
                   fixed: Mapping[str, Any] | None = None):
    """``cls`` built from the keys of ``values`` that name its readable fields, plus ``fixed``.

    ``paths`` gives each key's full dotted path for messages (default: the key itself);
    ``source`` is the file or ``scenario ... params``.
    """
    paths = paths or {}
    kinds = readable_fields(cls)
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        if key not in kinds:
            continue
        try:
            kwargs[key] = coerce(value, kinds[key])
        except ValueError as exc:
            raise ConfigError(f"{source}: {paths.get(key, key)}: expected {exc}, got {kind_of(value)}") from None
    kwargs.update(fixed or {})
    try:
        return cls(**kwargs)
    except ConfigError as exc:     # a range check: its message names the field first
        text = str(exc)
        named = [(m.start(), k) for k in kinds for m in [re.search(rf"\b{re.escape(k)}\b", text)] if m]
        key = min(named)[1] if named else None
        where = paths.get(key, key) if key else None
        raise ConfigError(f"{source}: {where}: {text}" if where and not text.startswith(where)
                          else f"{source}: {text}") from None
    except TypeError as exc:
        raise ConfigError(f"{source}: {exc}") from None
