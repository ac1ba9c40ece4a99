"""Typed errors. Each message names the file, field or value and says how to fix it.

The CLI maps ``InputError`` subclasses to exit code 2 and ``JobFailedError``
subclasses to exit code 1, printing the message as one line.
"""

from __future__ import annotations


class GppSimError(Exception):
    """Base class of every error gpp_sim raises on purpose."""


class InputError(GppSimError, ValueError):
    """Invalid input or usage (CLI exit code 2)."""


class JobFailedError(GppSimError, RuntimeError):
    """A valid job that did not succeed (CLI exit code 1)."""


class MapError(InputError):
    """A map file or map YAML field is missing, malformed or unsupported."""


class ConfigError(InputError):
    """A parameter file, scenario file or option value is invalid."""


class InvalidPoseError(InputError):
    """A start or goal pose is off the map, not finite, or in a blocked cell."""


class NoPathError(JobFailedError):
    """The planner searched everything reachable and found no path to the goal."""


class NoValidControl(JobFailedError):
    """The controller found no legal command this cycle (nav2_core::NoValidControl)."""
