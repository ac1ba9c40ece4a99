"""Saving matplotlib figures the way every PNG option does: closed afterwards, failures as ConfigError."""

from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError


def save_figure(fig, out: str | Path, *, option: str = "--png") -> Path:
    """Write ``fig`` to ``out`` and close it; an unwritable path is a ConfigError naming ``option``."""
    import matplotlib.pyplot as plt

    path = Path(out)
    try:
        fig.savefig(path)
    except OSError as exc:
        raise ConfigError(f"{option} {path}: cannot write ({exc.strerror or exc})") from None
    finally:
        plt.close(fig)
    return path
