"""``gpp-sim batch --png``: every run drawn on its map, coloured by status, beside a table of counts.

One row of panels per map: the map (occupied black, unknown grey), the scenarios' obstacles
(orange, as in the world and the video), each run's trajectory (the row's thinned
``trajectory``) from its start (dot) towards its goal (cross) in its status colour, and a
table of the map's runs per status with the success rate. Rows are the results file's run
objects (``map``, ``start``, ``goal``, ``status``, ``scenario_id``, ``trajectory``,
``obstacles``); a row without a trajectory (an error row, an older file) gets its start and
goal marks only, never a line that would cross walls.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Mapping

from ..errors import ConfigError

#: Status colours (colour-blind-safe Okabe-Ito where possible).
STATUS_COLOURS = {"arrived": "#009E73", "collision": "#D55E00", "timeout": "#E69F00", "no_plan": "#CC79A7",
                  "stuck": "#0072B2", "error": "#7F7F7F"}


def group_by_map(rows: Iterable[Mapping[str, Any]]) -> dict[str, list[Mapping[str, Any]]]:
    out: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        out.setdefault(str(r.get("map")), []).append(r)
    return dict(sorted(out.items()))


def status_counts(rows: Iterable[Mapping[str, Any]]) -> dict[str, int]:
    counts = {st: 0 for st in STATUS_COLOURS}
    for r in rows:
        st = str(r.get("status"))
        counts[st if st in counts else "error"] += 1
    return counts


def draw_runs(ax, rows: Iterable[Mapping[str, Any]]) -> None:
    """Draw the rows' obstacles (each distinct one once) and their runs on a matplotlib axes."""
    from matplotlib.patches import Polygon

    from ..world.obstacles import Obstacle
    from ..world.scene import OBSTACLE_RGBA

    rows = list(rows)
    seen = set()
    for r in rows:
        for k, entry in enumerate(r.get("obstacles") or ()):
            key = repr(sorted(entry.items())) if isinstance(entry, dict) else repr(entry)
            if key in seen:
                continue
            seen.add(key)
            try:
                ob = Obstacle.from_entry(dict(entry), f"row {r.get('scenario_id')} obstacle {k}")
            except (ConfigError, TypeError, ValueError):
                continue
            ax.add_patch(Polygon(ob.polygon(), closed=True, facecolor=OBSTACLE_RGBA, edgecolor="black", lw=0.5,
                                 zorder=2))
    for r in rows:
        colour = STATUS_COLOURS.get(str(r.get("status")), STATUS_COLOURS["error"])
        s, g = r.get("start"), r.get("goal")
        traj = r.get("trajectory") or []
        if len(traj) >= 2:
            ax.plot([p[0] for p in traj], [p[1] for p in traj], "-", color=colour, lw=1.0, alpha=0.8, zorder=3)
        if s:
            ax.plot([s[0]], [s[1]], "o", color=colour, ms=3, zorder=4)
        if g:
            ax.plot([g[0]], [g[1]], "x", color=colour, ms=5, zorder=4)


def draw_batch(rows: Iterable[Mapping[str, Any]], out: str | Path, *, title: str | None = None) -> Path:
    """Write the figure to ``out`` (PNG); returns the path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ..map.maps import OccupancyMap

    groups = group_by_map(rows)
    if not groups:
        raise ConfigError("--png: there are no result rows to draw")
    fig, axes = plt.subplots(len(groups), 2, figsize=(11, 4.2 * len(groups)), dpi=100,
                             gridspec_kw={"width_ratios": [1.6, 1.0]}, squeeze=False)
    for (map_path, rs), (ax, tab) in zip(groups.items(), axes):
        try:
            occ = OccupancyMap.load(map_path)
        except Exception:  # noqa: BLE001 - a map that moved: draw the runs without it
            occ = None
        if occ is not None:
            f = occ.frame
            shade = np.full(occ.data.shape, 1.0)
            shade[occ.unknown_mask()] = 0.75
            shade[occ.occupied_mask()] = 0.0
            ax.imshow(shade, origin="lower", cmap="gray", vmin=0, vmax=1, interpolation="nearest",
                      extent=(f.origin_x, f.origin_x + f.width * f.resolution,
                              f.origin_y, f.origin_y + f.height * f.resolution))
        draw_runs(ax, rs)
        ax.set_title(Path(map_path).stem, fontsize=10)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        counts = status_counts(rs)
        n = len(rs)
        cells = [[st, str(c), f"{100 * c / n:.0f} %"] for st, c in counts.items() if c]
        cells.append(["all", str(n), f"success {100 * counts['arrived'] / n:.0f} %"])
        tab.axis("off")
        table = tab.table(cellText=cells, colLabels=["status", "runs", "share"], loc="center", cellLoc="left")
        table.scale(1.0, 1.4)
        for i, (st, *_rest) in enumerate(cells, start=1):
            if st in STATUS_COLOURS:
                table[i, 0].set_facecolor(STATUS_COLOURS[st])
                table[i, 0].get_text().set_color("white")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    from .figures import save_figure

    return save_figure(fig, out)
