"""Parameter files and output paths: YAML reading, the parameter warning class, output checks.

Parameter files are read by :mod:`gpp_sim.nav.param_tree` (Nav2 node and plugin namespaces, or a
flat mapping); this module sits below it and imports nothing of the project but its errors.
"""

from __future__ import annotations

import contextlib
import os
import sys
import warnings
from pathlib import Path
from typing import Any, Iterator

import yaml

from .errors import ConfigError


class ParameterWarning(UserWarning):
    """A parameter that is unknown, unsupported or clamped (the CLI prints it as one line)."""


@contextlib.contextmanager
def one_line_warnings(prefix: str) -> Iterator[None]:
    """Within the block every ParameterWarning reaches stderr as one line, ``PREFIX: warning: MESSAGE``
    (each time it occurs); other warnings as Python shows them. The CLI and batch workers use it."""
    previous = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, ParameterWarning):
            print(f"{prefix}: warning: {message}", file=sys.stderr)
        else:
            previous(message, category, filename, lineno, file, line)

    with warnings.catch_warnings():
        warnings.simplefilter("always", ParameterWarning)
        warnings.showwarning = show
        yield


def read_yaml(path: str | os.PathLike, *, what: str) -> Any:
    """Parse a YAML file; every failure is a ConfigError naming the file (and line)."""
    p = Path(path)
    try:
        # libyaml's parser where PyYAML has it (same documents, about 5x faster on large scenario files)
        return yaml.load(p.read_text(encoding="utf-8"), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except FileNotFoundError:
        raise ConfigError(f"{p}: {what} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: cannot read {what} ({exc})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{p}: invalid YAML{at}") from None


def file_in_the_way(folder: str | os.PathLike) -> Path | None:
    """The nearest existing ancestor of ``folder`` (itself included) when it is not a folder, else None."""
    for a in (Path(folder), *Path(folder).parents):
        if a.exists():
            return None if a.is_dir() else a
    return None


def check_output_file(path: str | os.PathLike, *, suffixes: tuple[str, ...] | None = None,
                      what: str = "output file", example: str = "out") -> Path:
    """An output path that can be written, or a ConfigError that says how to fix it."""
    p = Path(path)
    if suffixes and p.suffix.lower() not in suffixes:
        raise ConfigError(f"{p}: a {what} must end in {', '.join(suffixes)}")
    if p.is_dir():
        raise ConfigError(f"{p}: is a directory; give a file name such as {p / example}")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        blocker = file_in_the_way(parent)
        if blocker is not None:
            raise ConfigError(f"{p}: {blocker} is a file, not a folder; choose another path")
        raise ConfigError(f"{p}: folder {parent} does not exist; create it first (mkdir -p {parent})")
    if not os.access(parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise ConfigError(f"{p}: cannot write there (permission denied); choose a writable folder")
    return p
