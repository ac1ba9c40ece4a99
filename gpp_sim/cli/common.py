"""What every sub-command does the same way: read the parameters once, check outputs first, print.

* :func:`load_cli_config` reads ``--params`` (Nav2 or flat) and scenario overrides into
  one :class:`~gpp_sim.nav.param_tree.SimConfig`; its warnings reach stderr as one line each
  (``main`` formats :class:`~gpp_sim.config.ParameterWarning`).
* :func:`output_path` checks an output option before any work starts.
* :func:`say` prints a human line to stdout, or to stderr when stdout carries ``--json -``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Iterable, Mapping

from ..config import check_output_file
from ..errors import ConfigError


def load_cli_config(params_path: str | None, *, defaults: Mapping[str, Any] | None = None,
                    overrides: Mapping[str, Any] | None = None):
    from ..nav.param_tree import load_config

    return load_config(params_path, defaults=defaults, overrides=overrides)


def output_path(value: str | None, option: str, *, suffixes: tuple[str, ...] | None = None,
                example: str = "out", stdout_ok: bool = False) -> Path | None:
    """The checked path of an output option (None when not given, or '-' where stdout is allowed)."""
    if value is None or (stdout_ok and value == "-"):
        return None
    return check_output_file(value, suffixes=suffixes, what=f"{option} file", example=example)


def planner_names() -> str:
    """The registered planners' names, for help texts (from the registry, so none is left out)."""
    from ..planner import PLANNERS

    return ", ".join(PLANNERS)


def check_planner_name(name: str, option: str = "--planner") -> str:
    from ..nav.param_tree import did_you_mean
    from ..planner import PLANNERS

    if name not in PLANNERS:
        exc = did_you_mean("planner", name, PLANNERS)
        raise ConfigError(f"{option} {name}: {exc}")
    return name


#: Short names of the controllers on the command line (the registry's own names work too).
CONTROLLER_ALIASES = {"rpp": "regulated_pure_pursuit", "dwb": "dwb", "mppi": "mppi"}


def check_controller_name(name: str, option: str | None = "--controller") -> str:
    """The registry name of a controller given as rpp | dwb | mppi (or its registry name); the
    error names ``option`` and the value (None: the reason alone, for argparse to prefix)."""
    from ..nav.control import CONTROLLERS
    from ..nav.param_tree import did_you_mean

    full = CONTROLLER_ALIASES.get(name, name)
    if full not in CONTROLLERS:
        exc = did_you_mean("controller", name, sorted(CONTROLLER_ALIASES))
        raise ConfigError(f"{option} {name}: {exc}" if option else str(exc))
    return full


def controller_arg(name: str) -> str:
    """:func:`check_controller_name` as an argparse ``type`` (the scripts' ``--controller``):
    a bad name is argparse's one-line usage error, exit 2."""
    import argparse

    try:
        return check_controller_name(name, option=None)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def say(text: str, *, json_to_stdout: bool) -> None:
    """A human line: stdout normally, stderr when stdout is the JSON document."""
    print(text, file=sys.stderr if json_to_stdout else sys.stdout)


def one_of(value: str, choices: Iterable[str], option: str) -> str:
    choices = list(choices)
    if value not in choices:
        from ..nav.param_tree import did_you_mean

        raise ConfigError(f"{option} {value}: {did_you_mean(option.lstrip('-'), value, choices)}")
    return value


def resolve_map_arg(value: str) -> Path:
    """``--map``: a path, or a project map name; a missing one is a MapError with the closest names."""
    import difflib

    from ..errors import MapError
    from ..resources import maps_dir, resolve_map

    path = resolve_map(value)
    if path.exists():
        return path
    names = sorted(p.stem for p in maps_dir().glob("*.yaml") if "scenarios" not in p.stem)
    close = difflib.get_close_matches(Path(value).stem, names, n=1, cutoff=0.5)
    hint = f"did you mean {close[0]}? " if close else ""
    raise MapError(f"--map {value}: map file not found; {hint}give a map YAML / .map path or one of the "
                   f"project's maps: {', '.join(names)}")
