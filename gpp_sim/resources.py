"""Locate the project's data folders (maps/, models/, worlds/) from any working directory.

A source checkout or editable install finds them beside the package; a regular
install finds the copies that pyproject.toml places under ``<prefix>/share/gpp_sim``.
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

from .errors import ConfigError


def _data_dir(name: str) -> Path:
    here = Path(__file__).resolve().parent
    candidates = [here.parent / name,
                  Path(sys.prefix) / "share" / "gpp_sim" / name,
                  Path(sysconfig.get_path("data")) / "share" / "gpp_sim" / name]
    for c in candidates:
        if c.is_dir():
            return c
    raise ConfigError(f"cannot find the gpp_sim '{name}' folder (looked in {', '.join(map(str, candidates))}); "
                      "reinstall gpp_sim")


def maps_dir() -> Path:
    return _data_dir("maps")


def models_dir() -> Path:
    return _data_dir("models")


def worlds_dir() -> Path:
    return _data_dir("worlds")


def robot_model_path() -> Path:
    return models_dir() / "turtlebot3_burger.xml"


def resolve_map(name_or_path: str) -> Path:
    """A map path as given, or the name of one of the project's own maps (e.g. 'hospital')."""
    p = Path(name_or_path)
    if p.exists() or p.suffix:
        return p
    own = maps_dir() / f"{name_or_path}.yaml"
    return own if own.exists() else p


def extmaps_dir() -> Path:
    """``../shared/extmaps`` beside a source checkout: the external maps used by tests and benchmarks."""
    return (Path(__file__).resolve().parents[1] / ".." / "shared" / "extmaps").resolve()


def aws_hospital_map() -> Path:
    """The AWS RoboMaker hospital map of the paper (the default map of the benchmark scripts)."""
    return extmaps_dir() / "ros" / "aws_hospital" / "hospital.yaml"


def map_for_script(path) -> str:
    """A benchmark script's map: the path when the file exists, else one line on stderr naming it and
    what to run instead, and exit status 2 (a checkout without ../shared/extmaps lacks the AWS map)."""
    import sys

    p = Path(path)
    if not p.is_file():
        print(f"{Path(sys.argv[0]).name}: map {p} not found; the external maps live in ../shared/extmaps beside "
              "the repository; without them pass --map maps/hospital.yaml (the project's own map)", file=sys.stderr)
        raise SystemExit(2)
    return str(p)
