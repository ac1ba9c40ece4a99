"""Checks shared by the controller server's plugin parameters (checkers, path handler, smoother, RPP collision).

Each plugin's parameters are a frozen dataclass with Nav2's names; it lists its numeric
ranges in ``_RANGES`` (name -> (lower bound, lower bound inclusive?, upper bound or None))
and inherits :class:`PluginParams`, whose ``__post_init__`` checks every field (booleans are
booleans, numbers finite and in range) and whose :meth:`PluginParams.from_mapping` builds one
from the keys of a mapping that it knows, naming the source in the error.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any, ClassVar, Mapping

from ..errors import ConfigError


class PluginParams:
    """Mixin for a frozen parameter dataclass with a ``_RANGES`` table."""

    _RANGES: ClassVar[Mapping[str, tuple[float, bool, float | None]]] = {}

    def __post_init__(self) -> None:
        for f in fields(self):
            name, value = f.name, getattr(self, f.name)
            if f.type in ("bool", bool):
                if not isinstance(value, bool):
                    raise ConfigError(f"{name} must be true or false, got {value!r}")
                continue
            if name not in self._RANGES:
                continue
            lo, lo_incl, hi = self._RANGES[name]
            ok = (not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
                  and (value >= lo if lo_incl else value > lo) and (hi is None or value <= hi))
            if not ok:
                bound = f"{'>=' if lo_incl else '>'} {lo:g}" + (f" and <= {hi:g}" if hi is not None else "")
                raise ConfigError(f"{name} must be a finite number {bound}, got {value!r}")
            object.__setattr__(self, name, float(value))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "parameters"):
        """Build from the keys of ``values`` this class knows (others belong to other plugins)."""
        names = {f.name for f in fields(cls)}
        try:
            return cls(**{k: v for k, v in values.items() if k in names})
        except (ConfigError, TypeError) as exc:
            raise ConfigError(f"{source}: {exc}") from None


def make_plugin(registry: Mapping[str, type], plugin: str, values: Mapping[str, Any] | None, *, kind: str,
                source: str):
    """An instance of the class ``registry`` names ``plugin`` (a ``package::`` prefix is dropped), built
    with its ``params_type`` from ``values``."""
    cls = registry.get(plugin.split("::")[-1])
    if cls is None:
        raise ConfigError(f"{source}: unknown {kind} plugin {plugin!r} (known: {', '.join(registry)})")
    return cls(cls.params_type.from_mapping(values or {}, source=source))
