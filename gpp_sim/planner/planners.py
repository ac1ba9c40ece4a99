"""Planner classes: the paper's planner (``gpp``) and the baselines, one framework.

Each planner has ``plan(costmap, start, goal) -> Plan``. A planner instance
keeps, for the last cost map it saw, the padded traversal costs and the
obstacle distances, and one set of search buffers for maps of that size, so
repeated plans on one map allocate nothing (the cache is keyed on the cost map
object: cost maps are treated as immutable). Instances are not thread-safe;
use one per worker.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from ..map.costmap import INSCRIBED, LETHAL, NO_INFORMATION, Costmap, CostmapParams
from ..map.grid import GridFrame
from ..errors import ConfigError, GppSimError, InvalidPoseError, JobFailedError, NoPathError
from . import expanders as ex
from . import global_planner as gpl
from . import navfn as nv
from .costs import PaddedGrid
from .lower_bound import CoarseBound
from .orientation import apply_orientation
from .params import PlannerParams
from .plan import Plan, lethal_distance, path_min_clearance, traversal_cost_of_path
from .traceback import descend, parent_path, BUFFER_FULL


#: routes through meeting candidates that a plan compares at most
MEET_ROUTES = 4
#: the path through another meeting route replaces the one through the meeting cell only when
#: its integrated cost is lower by more than this (the potentials' own error; a cheaper but much
#: longer route within it would trade length for noise)
ROUTE_GAIN = 0.02
#: ``search: pruned``, ``heuristic: euclidean``: the lower bound of a cell's potential from the
#: other end per cell of straight distance, in neutral costs (the quadratic update gives 0.996
#: along a diagonal)
LOWER_BOUND_FACTOR = 0.98
#: ``search: pruned``, ``heuristic: coarse``: the coarse estimates (``lower_bound``; the least of
#: the four block values round a cell) times this are the lower bounds. The estimate is not a
#: proven bound; 1.0 held gpp's quality bound on all 3,521 cluttered-map pairs of docs/planner.md
#: and gave the exact path on the 60 bench_vs_ros pairs; 0.95 took 1.15-1.3 x the time there
COARSE_FACTOR = 1.0
#: ``search: pruned``: the first bound's slack over the estimate of mu, and its growth when a
#: search does not meet. 0.25 % (with ``EXACT_SLACK`` 0.25 %) is the least slack that keeps
#: gpp_quality.py's worst pairs where 0.5 % had them (seeds 100-699: cost 1.0089 / 1.0091 x the
#: exact path's) and settles fewer cells (plan 0.92-0.98 x); with 0 / 0 the worst was 1.0190 x
BOUND_SLACK = 0.0025
BOUND_GROWTH = 1.02
#: ``search: pruned``: a search's mu is accepted as exact only when the bound is this much above it
#: (the coarse estimate can exceed the exact potential: up to 1.6 % at the start on the hospital
#: pairs); a search that meets below that is lifted to it
EXACT_SLACK = 0.0025
#: ``search: pruned``: cells are pruned only this many neutral costs above the bound
PRUNE_MARGIN = 4.0


class _Buffers:
    """Search arrays for one padded grid size (reset lazily by the kernels).

    Potential planners use bucket queues (``heads`` + entry pool ``pcell`` /
    ``pnext``, one set per direction); the graph planners use binary heaps.
    """

    def __init__(self, n: int, *, two_sided: bool, parents: bool, buckets: int):
        self.n = n
        self.pot = np.full(n, np.inf)
        self.state = np.zeros(n, np.uint8)
        # the two-sided search lists its meeting candidates after the touched cells: room for both
        self.touched = np.empty(n + (ex.MEET_CANDIDATES if two_sided else 0), np.int32)
        self.ntouched = 0
        if buckets:
            self.heads = np.full(buckets, -1, np.int32)
            self.pcell = np.empty(n, np.int32)
            self.pnext = np.empty(n, np.int32)
        else:
            cap = max(1024, n // 2)
            self.hk = np.empty(cap)
            self.hv = np.empty(cap, np.int32)
        if two_sided:
            self.pot_b = np.full(n, np.inf)
            self.state_b = np.zeros(n, np.uint8)
            self.heads_b = np.full(buckets, -1, np.int32)
            self.pcell_b = np.empty(n, np.int32)
            self.pnext_b = np.empty(n, np.int32)
            self.routes = np.empty(MEET_ROUTES, np.int64)
            # the bidirectional search's counters and pruned lists, kept between the calls of one plan
            self.ctr = np.zeros(ex.N_CTR, np.int64)
            self.ctr_b = np.zeros(ex.N_CTR, np.int64)
            self.acc = np.full(2, np.inf)
            self.plist = np.empty(n, np.int32)
            self.plist_b = np.empty(n, np.int32)
        if parents:
            self.parent = np.full(n, -1, np.int32)
        self.path = np.empty((4096, 2))
        self.out = np.zeros(9)

    def ensure_buckets(self, count: int) -> None:
        """At least ``count`` buckets (a power of two) per direction."""
        if self.heads.shape[0] < count:
            self.heads = np.full(count, -1, np.int32)
            if hasattr(self, "heads_b"):
                self.heads_b = np.full(count, -1, np.int32)

    def widen_buckets(self, count: int) -> None:
        """At least ``count`` buckets per direction with the queued entries kept: the old circular
        array holds buckets ``cur .. cur + size - 1`` (``ctr[C_CUR]``), each list moves whole to its
        bucket's slot in the larger one (a resumed pruned search spans its whole bound)."""
        if self.heads.shape[0] >= count:
            return
        for name, ctr in (("heads", self.ctr), ("heads_b", self.ctr_b)):
            old = getattr(self, name)
            new = np.full(count, -1, np.int32)
            b = int(ctr[ex.C_CUR]) + np.arange(old.shape[0])
            new[b & (count - 1)] = old[b & (old.shape[0] - 1)]
            setattr(self, name, new)

    def grow(self) -> None:
        """Double the queue capacity (heap or bucket pool) after an OVERFLOW."""
        if hasattr(self, "hk"):
            cap = self.hk.shape[0] * 2
            self.hk = np.empty(cap)
            self.hv = np.empty(cap, np.int32)
        else:
            cap = max(16, self.pcell.shape[0] * 2)
            if cap > 64 * self.n + 1024:        # only re-opening under A* order (``reopen``) gets here
                raise JobFailedError("bucket queue grew past 64 entries per cell: re-expansions cascade "
                                   "(reopen with a heuristic); use reopen: false")
            self.pcell = np.empty(cap, np.int32)
            self.pnext = np.empty(cap, np.int32)
            if hasattr(self, "pcell_b"):
                self.pcell_b = np.empty(cap, np.int32)
                self.pnext_b = np.empty(cap, np.int32)


class Planner:
    """Common part: parameters, pose checks, caches, timing, orientation."""

    name = "base"
    #: the plan's first and last poses are the start and goal given (navfn: its own poses)
    pin_ends = True
    two_sided = False
    parents = False
    buckets = False

    def __init__(self, params: PlannerParams | None = None, **overrides: Any):
        base = params or PlannerParams()
        self.params = base.replace(**overrides) if overrides else base
        self._cm: Costmap | None = None
        self._grid: PaddedGrid | None = None
        self._dist: np.ndarray | None = None
        self._buf: _Buffers | None = None
        self._extra: dict[str, Any] = {}
        #: seconds spent making the kernels ready (numba compile or cache load), not part of any plan
        self.startup_s = self._warm()

    def _warm(self) -> float:
        """Plan once on a tiny map so that numba has compiled / loaded every kernel this
        planner uses before the first timed plan; returns the seconds it took."""
        t0 = time.perf_counter()
        cost = np.zeros((8, 10), np.uint8)
        cost[1:6, 5] = LETHAL          # a wall, no inflation: the planner's kernels, not the cost map's
        tiny = Costmap(cost, GridFrame(10, 8, 1.0), CostmapParams(robot_radius=0.0, inflation_radius=0.0))
        try:
            self.plan(tiny, (1.5, 1.5, 0.0), (8.5, 2.5, 0.0))
        except GppSimError:         # parameters that block the tiny map: the first real plan loads the rest
            pass
        self._cm = self._grid = self._dist = self._buf = None
        self._extra = {}
        return time.perf_counter() - t0

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params!r})"

    # ----------------------------------------------------------------- caches
    def forget_costmap(self) -> None:
        """Drop what was derived from the last cost map (translated costs, distances, coarse
        tables; the search buffers stay), so that the next plan translates the cost map again,
        as ROS's ``makePlan`` does on every call (``setCostmap``): for like-for-like timing."""
        self._cm = None
        self._dist = None
        self._extra = {k: v for k, v in self._extra.items() if k == "state"}   # the padded grid is rewritten in place

    def _prepare(self, costmap: Costmap) -> PaddedGrid:
        if self._cm is not costmap:
            src = self._extra.get("source")     # a copy of the values the grid holds (callers may reuse arrays)
            if self._grid is None or (self._grid.height, self._grid.width) != costmap.cost.shape:
                self._grid = PaddedGrid.from_costmap_values(costmap.cost, self.params)
            elif src is None or not self._grid.refresh(src, costmap.cost, self.params):
                self._grid.translate(costmap.cost, self.params)     # in place: no allocation per cost map
            self._dist = None
            self._extra = {"source": np.array(costmap.cost, copy=True)}
            self._cm = costmap
        grid = self._grid
        if self._buf is None or self._buf.n != grid.size:
            self._buf = _Buffers(grid.size, two_sided=self.two_sided, parents=self.parents,
                                 buckets=16 if self.buckets else 0)
        if self.buckets:
            p = self.params
            w = ex.bucket_width(p.neutral_cost)
            self._width = w
            # largest key increase of one update: the largest cell cost plus the heuristic change
            self._max_increase = float(p.lethal_cost) + 2.0 * p.heuristic_weight * p.neutral_cost
            self._buf.ensure_buckets(ex.bucket_count(w, self._max_increase))
        return grid

    def lethal_distance(self, costmap: Costmap) -> np.ndarray:
        """Cached distance (m) to the nearest lethal cell, per cell."""
        self._prepare(costmap)
        if self._dist is None:
            self._dist = lethal_distance(costmap.cost, costmap.resolution)
        return self._dist

    # ----------------------------------------------------------------- checks
    def _cell_of(self, costmap: Costmap, pose, what: str) -> tuple[int, int]:
        try:
            x, y = float(pose[0]), float(pose[1])
            yaw = float(pose[2]) if len(pose) > 2 else 0.0
        except (TypeError, ValueError, IndexError):
            raise InvalidPoseError(f"{what} {pose!r} must be (x, y) or (x, y, yaw) numbers") from None
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)):
            raise InvalidPoseError(f"{what} ({x}, {y}, {yaw}) is not finite")
        f = costmap.frame
        row, col = f.world_to_cell(x, y)
        if not f.contains(row, col):
            x0, y0 = f.origin_x, f.origin_y
            x1, y1 = x0 + f.width * f.resolution, y0 + f.height * f.resolution
            raise InvalidPoseError(f"{what} ({x:.3f}, {y:.3f}) is off the map "
                                   f"(x in [{x0:.3f}, {x1:.3f}), y in [{y0:.3f}, {y1:.3f}))")
        c = int(costmap.cost[row, col])
        p = self.params
        blocked = c >= p.lethal_cost and not (c == NO_INFORMATION and p.allow_unknown)
        if blocked:
            kind = {LETHAL: "a lethal (obstacle) cell", INSCRIBED: "an inscribed cell (closer than the robot "
                    f"radius {costmap.params.inscribed_radius:g} m to an obstacle)",
                    NO_INFORMATION: "unknown space and allow_unknown is false"}.get(c, "a blocked cell")
            raise InvalidPoseError(f"{what} ({x:.3f}, {y:.3f}) is in {kind}: cell (row {row}, col {col}) "
                                   f"has cost {c}; choose a pose in free space")
        return row, col

    # ------------------------------------------------------------------- plan
    def plan(self, costmap: Costmap, start, goal, *, clearance: bool = True) -> Plan:
        """Plan from ``start`` to ``goal`` ((x, y[, yaw]) in metres); raises on bad input / no path.
        ``clearance``: measure the plan's ``min_clearance_m`` (after the timed part; the closed
        loop, which never reads it, skips it)."""
        t0 = time.perf_counter()
        sr, sc = self._cell_of(costmap, start, "start")
        gr, gc = self._cell_of(costmap, goal, "goal")
        start_yaw = float(start[2]) if len(start) > 2 else 0.0
        goal_yaw = float(goal[2]) if len(goal) > 2 else 0.0
        grid = self._prepare(costmap)
        sx, sy = float(start[0]), float(start[1])
        gx, gy = float(goal[0]), float(goal[1])
        diagnostics: dict[str, Any]
        if (sx, sy) == (gx, gy):
            xy = np.array([[gx, gy]])
            diagnostics = {"expanded_forward": 0, "expanded_backward": 0, "meeting_cell": [gr, gc]}
        elif (sr, sc) == (gr, gc):
            xy = np.array([[sx, sy], [gx, gy]])
            diagnostics = {"expanded_forward": 0, "expanded_backward": 0, "meeting_cell": [gr, gc]}
        else:
            grid_xy, diagnostics = self._search(costmap, grid, (sr, sc), (gr, gc), (sx, sy), (gx, gy))
            xy = self._to_world(grid_xy, costmap)
            if self.pin_ends:
                xy[0] = (sx, sy)
                xy[-1] = (gx, gy)
        poses = np.zeros((len(xy), 3))
        poses[:, :2] = xy
        poses = apply_orientation(poses, self.params.orientation_mode, start_yaw=start_yaw, goal_yaw=goal_yaw,
                                  window_size=self.params.orientation_window_size)
        elapsed = time.perf_counter() - t0
        return Plan(poses, self.name, elapsed, diagnostics,
                    min_clearance_m=path_min_clearance(poses, costmap.cost, costmap.frame) if clearance else None)

    @staticmethod
    def _to_world(grid_xy: np.ndarray, costmap: Costmap) -> np.ndarray:
        f = costmap.frame
        out = np.empty_like(grid_xy)
        out[:, 0] = f.origin_x + (grid_xy[:, 0] - 1.0) * f.resolution
        out[:, 1] = f.origin_y + (grid_xy[:, 1] - 1.0) * f.resolution
        return out

    @staticmethod
    def _to_grid(costmap: Costmap, x: float, y: float) -> tuple[float, float]:
        f = costmap.frame
        return (x - f.origin_x) / f.resolution + 1.0, (y - f.origin_y) / f.resolution + 1.0

    def _until_fits(self, call) -> int:
        """Run ``call(buffers)`` (a search kernel) again with larger queues until it does not overflow."""
        b = self._buf
        while True:
            status = call(b)
            b.ntouched = int(b.out[ex.D_TOUCHED])
            if status != ex.OVERFLOW:
                return status
            b.grow()

    def _search(self, costmap, grid, s, g, sxy, gxy):  # pragma: no cover - abstract
        raise NotImplementedError

    def _no_path(self, costmap, sxy, gxy) -> NoPathError:
        return NoPathError(f"{self.name}: no path from ({sxy[0]:.3f}, {sxy[1]:.3f}) to ({gxy[0]:.3f}, "
                           f"{gxy[1]:.3f}): the goal is not reachable through cells of cost < "
                           f"{self.params.lethal_cost}")


class GppPlanner(Planner):
    """The paper's planner: Bidirectional A* over the quadratic potential, gradient path, orientation.

    The path goes through the meeting cell (smallest ``Pf + Pb``), unless the search met on
    other routes too: among the cells that were the best meeting cell after some bucket sweep,
    those whose sum is within ``expanders.MEET_RANGE`` (2 %) of ``mu`` and that no cell already
    taken sees in a straight line (an obstacle between them; at most ``MEET_ROUTES`` in all). The A*-order potentials are a few per cent above the exact ones,
    so they cannot rank such routes; the plan then descends through each and takes the path
    of least integrated traversal cost if it is more than ``ROUTE_GAIN`` (2 %) below that
    through the meeting cell (``diagnostics["meeting_routes"]`` says how many were compared;
    one on most plans, which then cost nothing extra).
    """

    name = "gpp"
    two_sided = True
    buckets = True

    def __init__(self, params: PlannerParams | None = None, **overrides: Any):
        probe = (params or PlannerParams()).replace(**overrides) if overrides else (params or PlannerParams())
        if probe.search == "pruned" and probe.heuristic == "manhattan":
            raise ConfigError("gpp: search 'pruned' needs a lower bound of the potential and heuristic "
                              "'manhattan' overestimates diagonals; use coarse, euclidean or none, or search: astar")
        super().__init__(params, **overrides)

    def _search(self, costmap, grid, s, g, sxy, gxy):
        p = self.params
        b = self._buf
        si, gi = grid.index(*s), grid.index(*g)
        hmode = ex.HEURISTIC_CODES[p.heuristic]
        tab, cs, blk, weight = ex.NO_TABLE, 0, 1, p.heuristic_weight * p.neutral_cost
        if hmode == ex.H_COARSE and p.search != "pruned":    # the pruned search makes its own tables
            bound = self._extra.get("coarse")
            if bound is None:
                bound = self._extra["coarse"] = CoarseBound(grid, p.neutral_cost)
            tab = bound.table(gi, si)
            if tab is None:                     # not even the coarse grid joins them
                raise self._no_path(costmap, sxy, gxy)
            cs, blk, weight = bound.cs, bound.block, p.heuristic_weight
        self._dijkstra_order = hmode == ex.H_NONE or p.search == "pruned"
        if p.search == "pruned" and hmode != ex.H_NONE:
            status, retries = self._pruned(costmap, grid, si, gi, hmode, sxy, gxy)
        else:
            retries = 0
            reopen = ex.reopen_tolerance(p.reopen, hmode == ex.H_NONE)
            status = self._bidirectional(grid, si, gi, hmode, weight, reopen, tab, cs, blk)
        if status == ex.NOT_FOUND:
            raise self._no_path(costmap, sxy, gxy)
        ncand = int(b.out[ex.D_NCAND])            # listed backwards at the end of ``touched``
        nroutes = meeting_routes(b.touched[b.touched.shape[0] - ncand:], ncand, b.pot, b.pot_b,
                                 float(b.out[ex.D_MU]) * (1.0 + ex.MEET_RANGE), grid.cost, grid.stride,
                                 int(b.out[ex.D_MEET]), b.routes)
        tried = []
        for meet in b.routes[:nroutes]:
            mr, mc = divmod(int(meet), grid.stride)
            mxy = (mc + 0.5, mr + 0.5)
            fwd = descend(b.pot, grid.cost, grid.stride, mxy, si, step=p.path_step, grid_only=p.use_grid_path,
                          buffer=b.path)
            bwd = descend(b.pot_b, grid.cost, grid.stride, mxy, gi, step=p.path_step, grid_only=p.use_grid_path,
                          buffer=b.path)
            path = np.concatenate([fwd[::-1], bwd[1:]])
            tried.append((path, mr, mc, len(fwd) - 1))
        pick = 0
        if nroutes > 1:         # another route only when its path is clearly cheaper
            costs = [self._path_cost(costmap, grid, t[0], sxy, gxy) for t in tried]
            k = int(np.argmin(costs))
            if costs[0] > (1.0 + ROUTE_GAIN) * costs[k]:
                pick = k
        path, mr, mc, meeting_index = tried[pick]
        diagnostics = {
            "expanded_forward": int(b.out[ex.D_EXPANDED_F]),
            "expanded_backward": int(b.out[ex.D_EXPANDED_B]),
            "meeting_cell": [mr - 1, mc - 1],
            "meeting_index": meeting_index,
            "meeting_routes": nroutes,
            "cost": float(b.out[ex.D_MU]),
            "touched": b.ntouched,
            "reexpanded": int(b.out[ex.D_REEXPANDED]),
        }
        if p.search == "pruned":
            diagnostics["bound_retries"] = retries
        return path, diagnostics

    def _bidirectional(self, grid, si, gi, hmode, weight, reopen, tab, cs, blk, bound=ex.INF, lbw=0.0,
                       lbtabs=(ex.NO_TABLE, ex.NO_TABLE), resume=False) -> int:
        """``expanders.bidirectional_search`` on this planner's buffers; a new search is rerun
        with larger queues until they fit, a resumed one returns OVERFLOW (start again)."""
        p = self.params

        def call(b):
            return ex.bidirectional_search(
                grid.cost, grid.stride, si, gi, p.use_quadratic, hmode, weight,
                ex.STOP_CODES[p.stop_rule], p.stop_tolerance, self._width, reopen,
                b.pot, b.state, b.heads, b.pcell, b.pnext, b.pot_b, b.state_b, b.heads_b, b.pcell_b, b.pnext_b,
                b.touched, b.ntouched, b.out, tab, cs, blk, bound, lbw, lbtabs[0], lbtabs[1],
                b.ctr, b.ctr_b, b.acc, b.plist, b.plist_b, resume)
        if not resume:
            return self._until_fits(call)
        b = self._buf
        status = call(b)
        b.ntouched = int(b.out[ex.D_TOUCHED])
        return status

    def _pruned(self, costmap, grid, si, gi, hmode, sxy, gxy) -> tuple[int, int]:
        """``search: pruned``: the exact search (Dijkstra order, label-correcting), pruned where
        ``Pf`` plus a lower bound of ``Pb`` (and mirrored) exceeds ``B + m`` (``m``:
        ``PRUNE_MARGIN`` neutral costs, so that the cells upstream of a route cell near the bound,
        whose lower bound can rise faster than their potential falls, keep theirs). ``B`` starts
        at the lower bound's own estimate of ``mu`` plus ``BOUND_SLACK``. A search that meets
        with ``mu <= B + m / 2`` is exact: every cell of the exact optimal route has
        ``Pf + Pb = mu`` and was not pruned. One that meets above is run again at ``B = mu``
        (potentials are never below the exact ones, so the exact ``mu`` is within it); one that
        does not meet, at ``BOUND_GROWTH`` x the least pruned sum; one that does not meet and pruned
        nothing searched the whole reachable region: no path. Returns (status, reruns); the
        expansion counts in ``out`` are those of every run."""
        p = self.params
        b = self._buf
        stride = grid.stride
        sr, sc = divmod(si, stride)
        gr, gc = divmod(gi, stride)
        lbw = LOWER_BOUND_FACTOR * p.neutral_cost
        tabs = (ex.NO_TABLE, ex.NO_TABLE)
        cs, blk = 0, 1
        # the straight-line bound, unless coarse tables give a better one; also when the coarse grid
        # does not join the two blocks (a start or goal block that pools impassable, e.g. the robot's
        # cleared cell amid marks): then the search itself says whether a path exists
        guess = lbw * math.hypot(sr - gr, sc - gc)
        if hmode == ex.H_COARSE:
            cb = self._extra.get("coarse")
            if cb is None:
                cb = self._extra["coarse"] = CoarseBound(grid, p.neutral_cost)
            coarse = cb.lower_bounds(gi, si, COARSE_FACTOR)
            if coarse is not None:
                tabs, cs, blk = coarse, cb.cs, cb.block
                guess = max(cb.at(tabs[0], si), cb.at(tabs[1], gi)) / COARSE_FACTOR
        first = (1.0 + BOUND_SLACK) * guess
        margin = PRUNE_MARGIN * p.neutral_cost
        while True:                             # once more from the start only when a resumed search overflows
            bound, retries, resume = first, 0, False
            while True:
                status = self._bidirectional(grid, si, gi, ex.H_NONE, 0.0, ex.REOPEN_TOL, ex.NO_TABLE, cs, blk,
                                             bound + margin, lbw, tabs, resume)
                if status == ex.OVERFLOW:
                    b.grow()
                    break
                mu = float(b.out[ex.D_MU])
                if status != ex.NOT_FOUND and (1.0 + EXACT_SLACK) * mu <= bound + 0.5 * margin or (
                        status == ex.NOT_FOUND and not b.out[ex.D_PRUNED] < ex.INF):
                    return status, retries
                # lifted in steps (a resumed search keeps its work): at least to the least pruned sum,
                # at most to mu (every potential is at least the exact one, so the exact mu is within it)
                if status == ex.NOT_FOUND:
                    bound = BOUND_GROWTH * max(float(b.out[ex.D_PRUNED]) - margin, bound)
                else:                   # accepts this mu with half the margin to spare (the route's
                    bound = (1.0 + EXACT_SLACK) * mu    # neighbours then keep theirs: m / 2 less gave 3e-7 x mu)
                # the resumed search's keys span 0 .. bound + margin (+ one update)
                b.widen_buckets(ex.bucket_count(self._width, bound + margin + self._max_increase))
                retries += 1
                resume = True

    def _path_cost(self, costmap, grid, path, sxy, gxy) -> float:
        """Integrated traversal cost of a padded-grid path with the plan's pinned ends."""
        xy = self._to_world(path, costmap)
        xy[0] = sxy
        xy[-1] = gxy
        return traversal_cost_of_path(xy, grid.unpad(grid.cost), costmap.frame)


    def last_potentials(self) -> dict[str, np.ndarray]:
        """[H, W] views of the last search: forward / backward potentials (inf = none)
        and the cells each direction settled (closed: expanded, and in Dijkstra order (``search:
        pruned``, ``heuristic: none``) below the direction's last bucket, which a search whose
        bound was lifted can have expanded before a re-admitted cell lowers them). Valid until
        the next plan()."""
        g, b = self._grid, self._buf
        if g is None or b is None:
            raise RuntimeError("no plan has been made yet")
        out = {"forward": g.unpad(b.pot), "backward": g.unpad(b.pot_b)}
        for key, pot, state, ctr in (("forward", b.pot, b.state, b.ctr), ("backward", b.pot_b, b.state_b, b.ctr_b)):
            settled = state == 2
            if self._dijkstra_order:
                settled &= pot < (ctr[ex.C_CUR] * self._width if ctr[ex.C_QN] > 0 else np.inf)
            out[key + "_settled"] = g.unpad(settled)
        return out


class GlobalPlannerPlanner(Planner):
    """ROS global_planner as ``GlobalPlanner::makePlan`` runs it with its defaults: see
    :mod:`.global_planner` (Dijkstra with navfn-style priority buffers from the robot,
    QuadraticCalculator, GradientPath from the goal, outlined map, the 0.5-cell pose offset).

    Uses ``neutral_cost``, ``cost_factor``, ``lethal_cost``, ``allow_unknown``,
    ``use_quadratic`` and ``use_grid_path`` as global_planner does (``path_step``,
    ``heuristic`` and the stop parameters do not apply). The poses are global_planner's: the
    reversed descent (it ends on the start point) in metres, then the goal."""

    name = "global-planner"
    pin_ends = False

    def _prepare(self, costmap: Costmap):
        if self._cm is not costmap:
            st = self._extra.get("state")            # kept across cost maps of one size
            p = self.params
            h, w = costmap.cost.shape
            if st is None or (st.nx, st.ny) != (w, h):
                st = gpl.GlobalPlannerState(w, h, neutral=int(p.neutral_cost), factor=p.cost_factor,
                                            lethal=p.lethal_cost, allow_unknown=p.allow_unknown,
                                            quadratic=p.use_quadratic, grid_path=p.use_grid_path)
            raw = gpl.outlined(costmap.cost)
            self._grid = (raw, st.code[raw])
            self._dist = None
            self._extra = {"state": st}
            self._cm = costmap
        return self._grid

    def _search(self, costmap, grid, s, g, sxy, gxy):
        raw, codes = grid
        h, w = costmap.cost.shape
        st: gpl.GlobalPlannerState = self._extra["state"]
        f = costmap.frame
        si = s[0] * w + s[1]
        start_xy = ((sxy[0] - f.origin_x) / f.resolution - gpl.CONVERT_OFFSET,
                    (sxy[1] - f.origin_y) / f.resolution - gpl.CONVERT_OFFSET)
        goal_xy = ((gxy[0] - f.origin_x) / f.resolution - gpl.CONVERT_OFFSET,
                   (gxy[1] - f.origin_y) / f.resolution - gpl.CONVERT_OFFSET)
        saved = int(raw[si]), int(codes[si])
        if 0 < s[0] < h - 1 and 0 < s[1] < w - 1:       # clearRobotCell (outlineMap comes after it)
            raw[si] = gpl.FREE_SPACE
            codes[si] = st.code[gpl.FREE_SPACE]
        try:
            ok, xy, diag = st.make_plan(raw, codes, start_xy, goal_xy, (g[1], g[0]))
        finally:
            raw[si], codes[si] = saved
        gi = g[0] * w + g[1]
        diag.update({"expanded_forward": diag["updates"], "expanded_backward": 0, "meeting_cell": None,
                     "cost": float(st.potarr[gi])})
        if not ok:
            if "descent_status" not in diag:
                raise self._no_path(costmap, sxy, gxy)
            raise NoPathError(f"{self.name}: no path from ({sxy[0]:.3f}, {sxy[1]:.3f}) to ({gxy[0]:.3f}, "
                              f"{gxy[1]:.3f}): the goal has a potential but the descent from it failed "
                              f"({diag['descent_status']} after {diag['descent_steps']} points)")
        # cell units + 0.5 (mapToWorld's offset) in the padded-grid convention of _to_world; the goal pose
        path = np.vstack([xy + (gpl.CONVERT_OFFSET + 1.0),
                          [[(gxy[0] - f.origin_x) / f.resolution + 1.0, (gxy[1] - f.origin_y) / f.resolution + 1.0]]])
        return path, diag

    def last_potentials(self) -> dict[str, np.ndarray]:
        """[H, W] view of the last potential (inf where global_planner gave none)."""
        return _buffer_potentials(self)


def _buffer_potentials(planner: Planner) -> dict[str, np.ndarray]:
    """The last potential of a planner on navfn-style buffers (its ``_extra["state"]``), [H, W],
    inf where the propagation left the buffers' high value."""
    if planner._cm is None:
        raise RuntimeError("no plan has been made yet")
    st = planner._extra["state"]
    pot = st.potarr.astype(np.float64).reshape(st.ny, st.nx)
    pot[pot >= float(nv.POT_HIGH)] = np.inf
    return {"potential": pot}


class NavfnPlanner(Planner):
    """ROS default (navfn) as ``NavfnROS::makePlan`` runs it: see :mod:`.navfn`.

    Uses navfn's own cost translation (neutral 50, factor 0.8; ``neutral_cost`` /
    ``cost_factor`` / ``lethal_cost`` do not apply, as in ROS), ``allow_unknown``, and
    ``navfn_step_limit`` (navfn_ros's ``calcPath(nx * 4)``). The poses are navfn_ros's:
    the reversed descent in metres without the half-cell offset, then the goal; when the
    step limit cut the descent short the plan starts away from the robot and
    ``diagnostics["truncated"]`` is true."""

    name = "navfn"
    pin_ends = False

    def _prepare(self, costmap: Costmap):
        if self._cm is not costmap:
            self._grid = nv.navfn_costs(costmap.cost, self.params.allow_unknown)
            self._dist = None
            self._extra = {}
            self._cm = costmap
        h, w = costmap.cost.shape
        st = self._extra.get("state")
        if st is None or (st.nx, st.ny) != (w, h):
            st = self._extra.setdefault("state", nv.NavfnState(w, h))
        return self._grid

    def _search(self, costmap, costarr, s, g, sxy, gxy):
        h, w = costmap.cost.shape
        st: nv.NavfnState = self._extra["state"]
        si, gi = s[0] * w + s[1], g[0] * w + g[1]
        factor = self.params.max_cycles_factor
        if factor is not None:              # Nav2's NavfnPlanner: the larger side, and running out fails
            nsteps = factor * max(w, h)
        else:
            nsteps = 4 * w if self.params.navfn_step_limit else (w * h) // 2
        saved = int(costarr[si])
        if 0 < s[0] < h - 1 and 0 < s[1] < w - 1:
            costarr[si] = nv.COST_NEUTRAL          # clearRobotCell: FREE_SPACE, translated (not on the border)
        try:
            found, xy, diag = st.make_plan(costarr, si, gi, nsteps)
        finally:
            costarr[si] = saved
        if not found or len(xy) == 0:
            raise self._no_path(costmap, sxy, gxy)
        diag["truncated"] = diag["descent_status"] == "step_limit"
        diag["step_limit"] = nsteps
        if diag["truncated"] and factor is not None:
            raise NoPathError(f"navfn: the path from ({gxy[0]:.2f}, {gxy[1]:.2f}) back to ({sxy[0]:.2f}, "
                              f"{sxy[1]:.2f}) needs more than its {nsteps} path extraction cycles (max_cycles_factor "
                              f"{factor} x the larger map side, {max(w, h)} cells); raise max_cycles_factor")
        diag.update({"expanded_forward": diag["updates"], "expanded_backward": 0, "meeting_cell": None,
                     "cost": float(st.potarr[gi])})
        f = costmap.frame
        gx_cell = (gxy[0] - f.origin_x) / f.resolution
        gy_cell = (gxy[1] - f.origin_y) / f.resolution
        path = np.vstack([xy, [[gx_cell, gy_cell]]]) + 1.0      # padded-grid convention of _to_world
        return path, diag

    def last_potentials(self) -> dict[str, np.ndarray]:
        """[H, W] view of the last potential (inf where navfn gave none)."""
        return _buffer_potentials(self)


class AstarPFPlanner(Planner):
    """global_planner A* (use_dijkstra false): unidirectional A* from the start over the
    quadratic potential with the paper's Manhattan x neutral_cost heuristic, gradient path
    descended from the goal. With ``heuristic: none`` it is an exact (label-correcting)
    Dijkstra of the potential from the start (``tests/test_planner_parts.py`` holds it to a
    full-map oracle)."""

    name = "astar-pf"
    buckets = True

    def __init__(self, params: PlannerParams | None = None, **overrides: Any):
        overrides.setdefault("heuristic", "manhattan")
        overrides.setdefault("heuristic_weight", 1.0)
        if overrides["heuristic"] == "coarse":
            raise ConfigError("astar-pf: heuristic 'coarse' is gpp's (bidirectional) only; use one of "
                              "euclidean, manhattan, none")
        super().__init__(params, **overrides)

    def _search(self, costmap, grid, s, g, sxy, gxy):
        p = self.params
        b = self._buf
        si, gi = grid.index(*s), grid.index(*g)
        hmode = ex.HEURISTIC_CODES[p.heuristic]
        margin = 3.0 * p.neutral_cost
        # Dijkstra order: label-correcting (exact); A* order: only with ``reopen`` (it cascades)
        reopen = ex.reopen_tolerance(p.reopen, hmode == ex.H_NONE)
        status = self._until_fits(lambda b: ex.potential_search(
            grid.cost, grid.stride, si, gi, p.use_quadratic, hmode, p.heuristic_weight * p.neutral_cost, margin,
            self._width, reopen, b.pot, b.state, b.heads, b.pcell, b.pnext, b.touched, b.ntouched, b.out))
        if status == ex.NOT_FOUND:
            raise self._no_path(costmap, sxy, gxy)
        path = descend(b.pot, grid.cost, grid.stride, self._to_grid(costmap, *gxy), si, step=p.path_step,
                       grid_only=p.use_grid_path, buffer=b.path)[::-1]
        diagnostics = {
            "expanded_forward": int(b.out[ex.D_EXPANDED_F]),
            "expanded_backward": 0,
            "meeting_cell": None,
            "cost": float(b.out[ex.D_MU]),
            "touched": b.ntouched,
            "reexpanded": int(b.out[ex.D_REEXPANDED]),
        }
        return path, diagnostics

    def last_potentials(self) -> dict[str, np.ndarray]:
        """[H, W] views of the last search's potential (from the start) and settled cells."""
        g, b = self._grid, self._buf
        if g is None or b is None:
            raise RuntimeError("no plan has been made yet")
        return {"potential": g.unpad(b.pot), "settled": g.unpad(b.state) == 2}


class RelaxedAstarPlanner(Planner):
    """Relaxed A*: the binary map only (passable = traversal cost finite), 8-connected,
    octile step costs, optimal grid path of cell centres (no cost map, no potential)."""

    name = "relaxed-astar"
    parents = True

    def _passable(self, grid: PaddedGrid) -> np.ndarray:
        m = self._extra.get("passable")
        if m is None:
            m = (grid.cost < np.inf).astype(np.uint8)
            self._extra["passable"] = m
        return m

    def _search(self, costmap, grid, s, g, sxy, gxy):
        b = self._buf
        si, gi = grid.index(*s), grid.index(*g)
        passable = self._passable(grid)
        # search from the goal so that parents lead from the start to the goal
        zero = self._extra.get("zero_penalty")
        if zero is None:
            zero = self._extra.setdefault("zero_penalty", np.zeros(grid.size))
        status = self._until_fits(lambda b: ex.grid_search(
            passable, zero, grid.stride, gi, si, 1.0, True, b.pot, b.state, b.parent, b.hk, b.hv, b.touched,
            b.ntouched, b.out))
        if status == ex.NOT_FOUND:
            raise self._no_path(costmap, sxy, gxy)
        cells = self._cells(b, si)
        diagnostics = {"expanded_forward": 0, "expanded_backward": int(b.out[ex.D_EXPANDED_F]),
                       "meeting_cell": None, "cost": float(b.out[ex.D_MU]), "touched": b.ntouched,
                       "cells": cells}
        return self._centres(grid, cells), diagnostics

    @staticmethod
    def _cells(b: _Buffers, si: int) -> np.ndarray:
        buf = np.empty(4096, np.int64)
        while True:
            n = parent_path(b.parent, si, buf)
            if n != BUFFER_FULL:
                return buf[:n].copy()
            buf = np.empty(buf.shape[0] * 4, np.int64)

    @staticmethod
    def _centres(grid: PaddedGrid, cells: np.ndarray) -> np.ndarray:
        r, c = np.divmod(cells, grid.stride)
        return np.stack([c + 0.5, r + 0.5], axis=1).astype(np.float64)


class WavefrontPlanner(RelaxedAstarPlanner):
    """Player wavefront: 8-connected Dijkstra from the goal with step cost = step length +
    dist_penalty * (max_radius - obstacle distance) within max_radius of obstacles (metres;
    max_radius defaults to the cost map's inflation radius); cells closer than the robot
    radius are excluded (they are inscribed); the parent-pointer path is reduced to the
    longest obstacle-free straight segments."""

    name = "wavefront"

    def _search(self, costmap, grid, s, g, sxy, gxy):
        p = self.params
        b = self._buf
        si, gi = grid.index(*s), grid.index(*g)
        passable = self._passable(grid)
        penalty = self._extra.get("penalty")
        if penalty is None:
            max_r = costmap.params.inflation_radius if p.max_radius is None else p.max_radius
            d = self.lethal_distance(costmap)
            pen = np.where(d < max_r, p.dist_penalty * (max_r - d), 0.0)
            penalty = np.zeros((grid.height + 2, grid.width + 2))
            penalty[1:-1, 1:-1] = pen
            penalty = penalty.ravel()
            self._extra["penalty"] = penalty
        status = self._until_fits(lambda b: ex.grid_search(
            passable, penalty, grid.stride, gi, si, float(costmap.resolution), False, b.pot, b.state, b.parent,
            b.hk, b.hv, b.touched, b.ntouched, b.out))
        if status == ex.NOT_FOUND:
            raise self._no_path(costmap, sxy, gxy)
        cells = self._cells(b, si)
        keep = np.empty(len(cells), np.int64)
        k = shortcut(passable, grid.stride, cells, keep)
        waypoints = cells[keep[:k]]
        diagnostics = {"expanded_forward": 0, "expanded_backward": int(b.out[ex.D_EXPANDED_F]),
                       "meeting_cell": None, "cost": float(b.out[ex.D_MU]), "touched": b.ntouched,
                       "cells": cells}
        return self._centres(grid, waypoints), diagnostics


from ..kernels import njit  # noqa: E402


@njit(cache=True)
def segment_free(grid, stride, a, b, blocked):
    """True if the straight segment between the centres of cells a and b crosses no cell
    whose ``grid`` value is ``blocked``; where it passes exactly through a cell corner, both
    cells beside the corner must be unblocked (no squeezing between blocked cells). Exact
    integer grid traversal (Amanatides & Woo)."""
    ra = a // stride
    ca = a - ra * stride
    rb = b // stride
    cb = b - rb * stride
    dr = rb - ra
    dc = cb - ca
    adr = abs(dr)
    adc = abs(dc)
    sr = 1 if dr > 0 else -1
    sc = 1 if dc > 0 else -1
    big = 1 << 60
    # crossing "times" scaled by 2*|dr|*|dc|: the k-th column boundary at (2k+1)|dr|
    tx = adr if adc > 0 else big
    ty = adc if adr > 0 else big
    if adc > 0 and adr == 0:
        tx = 1
    if adr > 0 and adc == 0:
        ty = 1
    r = ra
    c = ca
    while r != rb or c != cb:
        if tx < ty:
            c += sc
            tx += 2 * adr if adr > 0 else 2
        elif ty < tx:
            r += sr
            ty += 2 * adc if adc > 0 else 2
        else:
            if grid[r * stride + c + sc] == blocked or grid[(r + sr) * stride + c] == blocked:
                return False
            c += sc
            r += sr
            tx += 2 * adr
            ty += 2 * adc
        if grid[r * stride + c] == blocked:
            return False
    return True


@njit(cache=True)
def shortcut(passable, stride, cells, keep):
    """Indices of the waypoints of ``cells`` reduced to the longest obstacle-free segments."""
    n = cells.shape[0]
    k = 0
    keep[k] = 0
    k += 1
    i = 0
    while i < n - 1:
        j = i + 1
        while j + 1 < n and segment_free(passable, stride, cells[i], cells[j + 1], 0):
            j += 1
        keep[k] = j
        k += 1
        i = j
    return k


@njit(cache=True)
def meeting_routes(cand, ncand, pot_f, pot_b, limit, cost, stride, meet, routes):
    """Meeting cells of distinct routes: ``meet`` first, then, in increasing ``pot_f + pot_b``
    (at most ``limit``), each candidate that no cell already taken sees along a straight
    segment free of blocked cells (``cost`` inf), until ``routes`` is full; returns the count."""
    n = 0
    keys = np.empty(ncand)
    cells = np.empty(ncand, np.int64)
    for k in range(ncand):
        c = cand[k]
        sm = pot_f[c] + pot_b[c]
        if sm <= limit and c != meet:
            keys[n] = sm
            cells[n] = c
            n += 1
    order = np.argsort(keys[:n])
    routes[0] = meet
    nr = 1
    for k in range(n):
        if nr >= routes.shape[0]:
            break
        c = cells[order[k]]
        seen = False
        for j in range(nr):
            if routes[j] == c or segment_free(cost, stride, c, routes[j], np.inf):
                seen = True
                break
        if not seen:
            routes[nr] = c
            nr += 1
    return nr
