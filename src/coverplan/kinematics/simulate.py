"""The time simulation of a plan: the schedule of every head and of the table.

Execution policies
------------------
``synchronous`` (the paper's): all axes start each move together; the heads
move *proportionally* (one normalised profile scaled per head, the longest
move setting the duration), so every neighbour gap is a convex combination of
two feasible gaps and never drops below ``s_min``.  A step lasts
``move + tool change (if any head changes tool) + settle (if anything moved)
+ max dwell of the busy heads``, with ``move = max(table, x moves)``.

``overlapped``: when the table moves (and at step 0) the step starts at the
barrier ``max_r free_r`` exactly as above, except that each head only waits
for its own tool change and dwell (and no head starts a later dwell before
the table has arrived and settled).  When the table does not move, a head
that has finished may start its x move at once, subject to two rules that
keep the gantry safe: (1) neighbours whose swept x intervals for this move
are closer than ``s_min`` are *coupled* and move together (one group, one
start at the latest member's free time, proportional profiles); (2) a group
never starts before its outer neighbours have arrived at their previous
step's centres.  Any two neighbours are then either in one proportional
group, or separated by ``s_min`` whatever their timing.  Every head's finish
time is at most the synchronous step end (induction over steps), so
``overlapped`` is never slower than ``synchronous``.

``eager`` is overlapped *without* the two rules: every head leaves as soon
as it is free.  It is unsafe and exists so that :func:`~coverplan.kinematics.check_motion` can be
shown to catch mid-move collisions.

Makespan
--------
From the start of step 0's dwell (heads and table already in place) to the
end of the last dwell; ``closed=True`` adds the return move to step 0's
position (the approach to the next plate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from coverplan.drill.bits import bit_change_matrix, plan_bit_changes
from coverplan.exceptions import InputError
from coverplan.kinematics.placement import _centres, _table_offsets
from coverplan.kinematics.profiles import Trajectory, _profile_phases, _Track
from coverplan.kinematics.spec import MachineSpec, point_dwell

POLICIES = ("synchronous", "overlapped", "eager")
GEOMETRIES = ("gantry", "paper")


@dataclass
class Motion:
    """What every axis does: head centre trajectories and the table's.

    Attributes
    ----------
    heads
        K trajectories of the head centres (x, mm).
    table
        The table offset y (mm).
    """

    heads: list[Trajectory]
    table: Trajectory


@dataclass
class TimeReport:
    """The timing of a plan on a machine under one policy.

    Attributes
    ----------
    policy
        ``"synchronous"``, ``"overlapped"`` or ``"eager"``.
    start, end
        (T,) seconds: when step t's first move begins and its last dwell ends.
    move_start, arrive, dwell_start, dwell_end
        (T, K) per head: its move towards step t begins, it arrives, it
        starts and ends processing (``dwell_start == dwell_end`` when idle).
    centres
        (T, K) head centres (x, mm).
    table_y
        (T,) table offsets (mm).
    makespan
        Seconds from the start to the end of the last dwell (plus the return
        move with ``closed``).
    totals
        ``move``, ``settle``, ``tool_change``, ``bit_change``, ``dwell`` seconds summed over
        steps on the critical path (synchronous) or per head (overlapped);
        ``table_travel`` and ``head_travel`` in mm.
    utilisation
        (K,) fraction of the makespan each head spends processing.
    motion
        The trajectories, for :func:`~coverplan.kinematics.check_motion`.
    parts
        Synchronous only: (T, 5) seconds of each step spent in ``move``,
        ``settle``, ``tool_change``, ``bit_change`` and ``dwell`` (the rows
        sum to the makespan, without the closing move).
    spec
        The machine it was timed on.
    """

    policy: str
    start: np.ndarray
    end: np.ndarray
    move_start: np.ndarray
    arrive: np.ndarray
    dwell_start: np.ndarray
    dwell_end: np.ndarray
    centres: np.ndarray
    table_y: np.ndarray
    makespan: float
    totals: dict = field(default_factory=dict)
    utilisation: np.ndarray | None = None
    motion: Motion | None = field(default=None, repr=False)
    parts: np.ndarray | None = field(default=None, repr=False)
    spec: MachineSpec | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict:
        """Summary numbers, JSON-ready (no per-step arrays)."""
        return {
            "policy": self.policy,
            "makespan": float(self.makespan),
            "totals": {k: float(v) for k, v in self.totals.items()},
            "utilisation": [float(u) for u in (self.utilisation if self.utilisation is not None else [])],
        }


def _plan_arrays(plan, spec: MachineSpec, geometry: str | None = None):
    """The plan's arrays and the geometry to time it in (default: the plan machine's spacing rule)."""
    if geometry is None:
        geometry = getattr(plan.machine, "spacing", "gantry")
    if geometry not in GEOMETRIES:
        raise InputError(f"geometry must be one of {', '.join(GEOMETRIES)}, got {geometry!r}")
    k = plan.machine.heads
    delta = plan.machine.delta if spec.delta is None else spec.delta
    s_min = plan.machine.s_min if spec.s_min is None else spec.s_min
    steps = np.asarray(plan.steps, dtype=np.int64).reshape(-1, k)
    pos = np.asarray(plan.positions, dtype=np.float64).reshape(-1, 2 * k)
    if steps.shape[0] == 0:
        raise InputError("the plan has no steps")
    if spec.heads is not None and spec.heads != k:
        raise InputError(f"the machine has {spec.heads} heads, the plan {k}")
    if geometry == "paper":
        s_min = s_min - 2.0 * delta
    return steps, pos, k, delta, s_min, geometry


def time_plan(
    plan,
    spec: MachineSpec,
    *,
    policy: str = "synchronous",
    dwell=None,
    points=None,
    tool=None,
    tools=None,
    closed: bool = False,
    geometry: str | None = None,
    bit_changes=None,
) -> TimeReport:
    """Time every step of ``plan`` on the machine ``spec``.

    Parameters
    ----------
    plan
        A :class:`coverplan.plan.Plan` (steps, positions, machine).
    spec
        The machine's kinematics.
    policy
        ``"synchronous"`` (all axes start and stop each move together),
        ``"overlapped"`` (a free head moves on while others work when the
        table stays; never slower) or ``"eager"`` (unsafe, for tests).
    dwell
        Per-point seconds (N,) or one number; default from ``points.dwell``
        and then ``spec.dwell``.
    points
        Optional :class:`coverplan.io.PointSet`: its ``dwell``, ``tool`` and
        ``tools`` are used when not given explicitly.
    tool, tools
        Tool index per point and the tool list (tool changes, per-tool dwell).
    closed
        Add the return move from the last step to the first.
    bit_changes
        ``[(head, step), ...]`` fresh bits (each stop costs
        ``spec.bit_change_s``, shared by the heads changing at it); default
        the plan's ``bit_changes``, else those of the tools' hit limits
        (:func:`coverplan.drill.bits.bit_changes`).
    geometry
        Default: the plan machine's spacing rule.  ``"gantry"``: centres
        within ``delta`` of their points and ``s_min`` apart (every plan of
        the gantry rule can be placed so, for any K).  ``"paper"``: every
        head's centre *at* its plan position and ``s_min - 2*delta`` between
        centres -- the paper's Eq. 6 taken literally, for plans made under
        ``spacing="paper"`` (for K >= 3 a real gantry cannot always carry
        those).

    Returns
    -------
    TimeReport

    Raises
    ------
    InputError
        Unknown policy, a step whose heads cannot be placed on this machine
        (y span above ``2*delta`` or centres closer than ``s_min``).
    """
    if policy not in POLICIES:
        raise InputError(f"policy must be one of {', '.join(POLICIES[:2])}, got {policy!r}")
    steps, pos, _, delta, s_min, geometry = _plan_arrays(plan, spec, geometry)
    n_pts = int(plan.n_points)
    if points is not None:
        dwell = points.dwell if dwell is None else dwell
        tool = points.tool if tool is None else tool
        tools = points.tools if tools is None else tools
    dw = point_dwell(spec, n_pts, dwell=dwell, tool=tool, tools=tools)
    tl = np.zeros(n_pts, dtype=np.int64) if tool is None else np.asarray(tool, dtype=np.int64)
    busy = steps >= 0
    xs, ys = pos[:, 0::2], pos[:, 1::2]
    ty = _table_offsets(ys, busy, delta)
    cx = xs.copy() if geometry == "paper" else _centres(xs, busy, delta, s_min)
    d_step = np.where(busy, dw[np.where(busy, steps, 0)], 0.0)
    tc = np.where(_tool_changes(steps, busy, tl, machine_wide=spec.controller is not None), spec.tool_change, 0.0)
    tc_tool = tc
    if spec.bit_change_s > 0:
        bc = plan_bit_changes(plan, tl, tools) if bit_changes is None else bit_changes
        if bc:
            tc = np.maximum(tc, np.where(bit_change_matrix(steps.shape, bc), spec.bit_change_s, 0.0))
    schedule = _Schedule(spec, policy, s_min, busy, cx, ty, d_step, tc, tc_tool=tc_tool)
    for t in range(steps.shape[0]):
        if policy == "synchronous":
            schedule.synchronous_step(t)
        else:
            schedule.overlapped_step(t)
    return schedule.report(closed)


def bit_stop_seconds(plan, points, spec) -> float:
    """Seconds the bit changes of ``plan`` add to its synchronous makespan on ``spec``.

    The changes are the plan's own ``bit_changes``, else those of the hit
    limits of ``points``' tools (:func:`coverplan.drill.bits.plan_bit_changes`).
    Each step with a change stops the machine ``spec.bit_change_s``, less any
    tool change of that step (the heads change bits during it): added to the
    compiled model (:func:`coverplan.kinematics.compiled.plan_seconds`, which
    has no bit changes) this is :func:`time_plan`'s synchronous makespan.
    """
    bc_s = float(getattr(spec, "bit_change_s", 0.0) or 0.0)
    if bc_s <= 0:
        return 0.0

    tool = np.asarray(points.tool, dtype=np.int64)
    changes = plan_bit_changes(plan, tool, getattr(points, "tools", None))
    if not changes:
        return 0.0
    steps = np.asarray(plan.steps, dtype=np.int64)
    wide = getattr(spec, "controller", None) is not None
    tc = np.where(_tool_changes(steps, steps >= 0, tool, machine_wide=wide), float(spec.tool_change), 0.0).max(axis=1)
    ts = np.unique([int(t) for _, t in changes])
    return float(np.maximum(bc_s - tc[ts], 0.0).sum())


def _tool_changes(steps: np.ndarray, busy: np.ndarray, tool: np.ndarray, *, machine_wide: bool = False) -> np.ndarray:
    """(T, K): True where a head's tool differs from the last one it used.

    ``machine_wide`` (a machine run by a controller, :class:`~coverplan.kinematics.spec.ControllerSpec`):
    one tool change (``M6``) changes every head's tool, so a step whose tool differs from the
    previous step's changes for every head, and a head that comes back after a pass without it
    does not change again.
    """
    change = np.zeros(steps.shape, dtype=bool)
    if machine_wide:
        first = np.argmax(busy, axis=1)  # the step's tool: its first busy head's
        step_tool = tool[steps[np.arange(len(steps)), first]]
        change[1:, :] = (step_tool[1:] != step_tool[:-1])[:, None]
        return change
    for r in range(steps.shape[1]):
        rows = np.flatnonzero(busy[:, r])
        if rows.size > 1:
            tt = tool[steps[rows, r]]
            change[rows[1:], r] = tt[1:] != tt[:-1]
    return change


def _line_phases(dx: float, dy: float, spec: MachineSpec) -> list:
    """Phases of a coordinated line over the unit path: the heads' largest move ``dx``, the table's ``dy``.

    LinuxCNC's traverse: the path speed and acceleration are the tightest of the axes'
    (``min v_i / d_i``, ``min a_i / d_i``), with a trapezoidal profile (no jerk limit).
    """
    v, a = math.inf, math.inf
    for d, lim in ((dx, spec.x), (dy, spec.y)):
        if d > 0:
            v, a = min(v, lim.vmax / d), min(a, lim.amax / d)
    if not math.isfinite(v):
        return []
    if a < v * v:
        ta = math.sqrt(1.0 / a)
        spec_ph = [(ta, a), (ta, -a)]
    else:
        ta = v / a
        spec_ph = [(ta, a), (1.0 / v - v / a, 0.0), (ta, -a)]
    phases, p, vel = [], 0.0, 0.0
    for dt, acc in spec_ph:
        if dt <= 0:
            continue
        phases.append((dt, p, vel, acc, 0.0))
        p += vel * dt + acc * dt * dt / 2
        vel += acc * dt
    return [(dt, p0 / p, v0 / p, a0 / p, 0.0) for dt, p0, v0, a0, _ in phases]


def _duration(phases) -> float:
    """Seconds of a move made of ``phases`` (see :func:`_profile_phases`)."""
    return sum(p[0] for p in phases)


class _Schedule:
    """The simulation of one policy, step by step (see the module notes).

    It holds the axes' tracks, the per-step arrays of the :class:`TimeReport`
    and, per head, ``free`` (when it has finished its last activity) and
    ``arrived`` (when it reached its latest centre); ``table_ready`` is when
    the table has arrived and settled (no dwell starts before).
    """

    def __init__(
        self,
        spec: MachineSpec,
        policy: str,
        s_min: float,
        busy: np.ndarray,
        cx: np.ndarray,
        ty: np.ndarray,
        d_step: np.ndarray,
        tc: np.ndarray,
        *,
        tc_tool: np.ndarray | None = None,
    ) -> None:
        n, k = busy.shape
        self.spec, self.policy, self.s_min, self.k = spec, policy, s_min, k
        self.busy, self.cx, self.ty, self.d_step, self.tc = busy, cx, ty, d_step, tc
        self.heads = [_Track(0.0, float(cx[0, r])) for r in range(k)]
        self.table = _Track(0.0, float(ty[0]))
        self._phase_cache: dict[tuple[str, float], list] = {}
        self.ms, self.arr, self.ds, self.de = (np.zeros((n, k)) for _ in range(4))
        self.start, self.end = np.zeros(n), np.zeros(n)
        self.free = np.zeros(k)
        self.arrived = np.zeros(k)
        self.table_ready = 0.0
        self.tc_tool = tc if tc_tool is None else tc_tool  # the tool changes alone (tc: with the bit changes)
        self.parts = np.zeros((n, 5))
        self.tot = {"move": 0.0, "settle": 0.0, "tool_change": 0.0, "bit_change": 0.0, "dwell": 0.0}

    # -- moves ---------------------------------------------------------------

    def phases(self, axis: str, d: float) -> list:
        """The profile of a move over ``d`` on ``axis`` ("x" or "y"), cached."""
        key = (axis, d)
        if key not in self._phase_cache:
            self._phase_cache[key] = _profile_phases(d, self.spec.x if axis == "x" else self.spec.y)
        return self._phase_cache[key]

    def move_heads(self, members: list[int], c_from: np.ndarray, c_to: np.ndarray, t0: float) -> float:
        """Move ``members`` proportionally from ``c_from`` to ``c_to``, starting at t0; returns the duration."""
        dxs = c_to[members] - c_from[members]
        big = int(np.argmax(np.abs(dxs)))
        dmax = float(abs(dxs[big]))
        if dmax <= 0:
            return 0.0
        ph = self.phases("x", dmax)
        dur = _duration(ph)
        for r, dx in zip(members, dxs, strict=True):
            if dx != 0:
                self.heads[r].move(t0, ph, float(c_from[r]), float(dx) / dmax)
        return dur

    def move_table(self, y_from: float, y_to: float, t0: float) -> float:
        """Move the table from ``y_from`` to ``y_to``, starting at t0; returns the duration."""
        dy = float(y_to - y_from)
        if dy == 0:
            return 0.0
        ph = self.phases("y", abs(dy))
        self.table.move(t0, ph, float(y_from), math.copysign(1.0, dy))
        return _duration(ph)

    def coordinated_move(self, t: int, t0: float) -> float:
        """Step t's move as one coordinated line (LinuxCNC's traverse): every axis on one profile.

        The path (0 to 1) is a trapezoid whose speed and acceleration are the tightest of the
        moving axes' (``v_i / d_i``, ``a_i / d_i``); each axis follows it scaled by its distance.
        """
        dxs = self.cx[t] - self.cx[t - 1]
        dy = float(self.ty[t] - self.ty[t - 1])
        dmax = float(np.abs(dxs).max()) if self.k else 0.0
        ph = _line_phases(dmax, abs(dy), self.spec)
        if not ph:
            return 0.0
        for r in range(self.k):
            if dxs[r] != 0:
                self.heads[r].move(t0, ph, float(self.cx[t - 1, r]), float(dxs[r]))
        if dy != 0:
            self.table.move(t0, ph, float(self.ty[t - 1]), dy)
        return _duration(ph)

    def barrier_moves(self, t: int, t0: float) -> tuple[float, float, float]:
        """Start every move of step t at t0 (the synchronous pattern): (x time, move time, settle)."""
        ctl = self.spec.controller
        if ctl is not None and ctl.coordinated and t > 0:
            m = self.coordinated_move(t, t0)
            return m, m, (self.spec.settle if m > 0 else 0.0)
        t_y = self.move_table(self.ty[t - 1], self.ty[t], t0) if t > 0 else 0.0
        t_x = self.move_heads(list(range(self.k)), self.cx[t - 1], self.cx[t], t0) if t > 0 else 0.0
        m = max(t_x, t_y)
        settle = self.spec.settle if m > 0 else 0.0
        return t_x, m, settle

    # -- steps ---------------------------------------------------------------

    def controller_seconds(self, t: int, moved: bool) -> float:
        """What the controller adds before step t fires (:class:`~coverplan.kinematics.spec.ControllerSpec`)."""
        ctl = self.spec.controller
        if ctl is None or t == 0:
            return 0.0
        return ctl.step_s + ctl.head_s * int(self.busy[t].sum()) + (ctl.move_s if moved else 0.0)

    def synchronous_step(self, t: int) -> None:
        """Step t of ``synchronous``: everything starts when the last head is free.

        The controller's seconds (:meth:`controller_seconds`) are counted with the settle."""
        t0 = float(self.free.max())
        t_x, m, settle = self.barrier_moves(t, t0)
        settle += self.controller_seconds(t, m > 0)
        tchange = float(self.tc[t].max())
        ttool = float(self.tc_tool[t].max())
        go = t0 + m + tchange + settle
        self.ms[t], self.arr[t] = t0, t0 + t_x
        self.ds[t] = go
        self.de[t] = go + self.d_step[t]
        self.free[:] = go + self.d_step[t].max()
        self.arrived[:] = t0 + t_x
        self.tot["move"] += m
        self.tot["settle"] += settle
        self.tot["tool_change"] += ttool
        self.tot["bit_change"] += tchange - ttool
        self.parts[t] = (m, settle, ttool, tchange - ttool, float(self.d_step[t].max()))
        self.tot["dwell"] += float(self.d_step[t].max())
        self._close_step(t)

    def overlapped_step(self, t: int) -> None:
        """Step t of ``overlapped`` or ``eager``: a barrier when the table moves, else heads leave when free."""
        if t == 0 or self.ty[t] != self.ty[t - 1]:
            self._table_step(t)
        else:
            self._head_groups_step(t)
        de, ds, busy = self.de, self.ds, self.busy
        de[t] = ds[t] + self.d_step[t]
        self.free = np.where(busy[t], de[t], self.arr[t])
        de[t] = np.where(busy[t], de[t], ds[t])
        self._close_step(t)

    def _table_step(self, t: int) -> None:
        """A step that moves the table: all moves start together, each head waits only for its own tool."""
        t0 = float(self.free.max())
        t_x, m, settle = self.barrier_moves(t, t0)
        settle += self.controller_seconds(t, m > 0)
        self.ms[t], self.arr[t] = t0, t0 + t_x
        self.ds[t] = t0 + m + self.tc[t] + settle
        self.arrived[:] = t0 + t_x
        self.table_ready = t0 + m + settle

    def _head_groups_step(self, t: int) -> None:
        """A step with the table still: every group of heads moves as soon as its members are free."""
        cx = self.cx
        moved = cx[t] != cx[t - 1]
        new_arrived = self.arrived.copy()
        for g in self._groups(t, moved):
            t0 = float(self.free[g].max())
            if self.policy == "overlapped":
                outer = [r for r in (g[0] - 1, g[-1] + 1) if 0 <= r < self.k]
                if outer:
                    t0 = max(t0, float(self.arrived[outer].max()))
            dur = self.move_heads(g, cx[t - 1], cx[t], t0)
            for r in g:
                self.ms[t, r] = t0
                self.arr[t, r] = t0 + dur
                new_arrived[r] = t0 + dur
                ctl = self.controller_seconds(t, bool(moved.any()))
                self.ds[t, r] = max(
                    t0 + dur + self.tc[t, r] + (self.spec.settle if moved[r] else 0.0) + ctl, self.table_ready
                )
        self.arrived = new_arrived

    def _groups(self, t: int, moved: np.ndarray) -> list[list[int]]:
        """Runs of neighbours coupled at step t: their swept x intervals come closer than ``s_min``.

        Only ``overlapped`` couples heads; under ``eager`` every head is its own group.
        """
        lo = np.minimum(self.cx[t], self.cx[t - 1])
        hi = np.maximum(self.cx[t], self.cx[t - 1])
        groups: list[list[int]] = [[0]]
        for r in range(1, self.k):
            coupled = (
                self.policy == "overlapped" and (moved[r] or moved[r - 1]) and lo[r] - hi[r - 1] < self.s_min - 1e-9
            )
            if coupled:
                groups[-1].append(r)
            else:
                groups.append([r])
        return groups

    def _close_step(self, t: int) -> None:
        self.start[t] = self.ms[t].min()
        self.end[t] = self.de[t][self.busy[t]].max()

    # -- the result ----------------------------------------------------------

    def report(self, closed: bool) -> TimeReport:
        """The :class:`TimeReport` once every step is simulated (``closed``: add the return move)."""
        makespan = float(self.free.max()) if self.policy != "synchronous" else float(self.free[0])
        if closed and len(self.ty) > 1:
            t0 = makespan
            t_y = self.move_table(self.ty[-1], self.ty[0], t0)
            t_x = self.move_heads(list(range(self.k)), self.cx[-1], self.cx[0], t0)
            makespan = t0 + max(t_x, t_y)
        util = self.d_step.sum(axis=0) / makespan if makespan > 0 else np.zeros(self.k)
        motion = Motion([h.done() for h in self.heads], self.table.done())
        return TimeReport(
            self.policy,
            self.start,
            self.end,
            self.ms,
            self.arr,
            self.ds,
            self.de,
            self.cx,
            self.ty,
            makespan,
            self._totals(),
            util,
            motion,
            self.parts if self.policy == "synchronous" else None,
            self.spec,
        )

    def _totals(self) -> dict:
        """Seconds on the critical path (synchronous) or summed per head, and the travels in mm."""
        tot = self.tot
        if self.policy != "synchronous":
            tot = {
                "move": float((self.arr - self.ms).sum()),
                "settle": 0.0,
                "tool_change": float(self.tc_tool.sum()),
                "bit_change": float((self.tc - self.tc_tool).sum()),
                "dwell": float(self.d_step.sum()),
            }
            tot["settle"] = float((self.ds - self.arr).sum() - tot["tool_change"] - tot["bit_change"])
        tot["table_travel"] = float(np.abs(np.diff(self.ty)).sum())
        tot["head_travel"] = float(np.abs(np.diff(self.cx, axis=0)).sum())
        return tot


def time_summary(plan, spec: MachineSpec, *, single_plan=None, **kwargs) -> dict:
    """Makespans of both policies, the single-head makespan and the gains.

    Parameters
    ----------
    plan
        The K-head plan.
    spec
        The machine.
    single_plan
        A K = 1 plan over the same points (e.g. the pipeline's baseline), or None.
    **kwargs
        Passed to :func:`time_plan` (``dwell``, ``points``, ``tool``, ``tools``, ``closed``).

    Returns
    -------
    dict
        ``synchronous``, ``overlapped`` (seconds), ``overlap_saving`` (1 -
        overlapped / synchronous), ``utilisation`` (overlapped, per head)
        and, with ``single_plan``, ``single_head`` and ``gain_synchronous`` /
        ``gain_overlapped`` (single-head makespan / K-head makespan).
    """
    sync = time_plan(plan, spec, policy="synchronous", **kwargs)
    over = time_plan(plan, spec, policy="overlapped", **kwargs)
    out = {
        "machine": spec.name,
        "synchronous": sync.makespan,
        "overlapped": over.makespan,
        "overlap_saving": 1.0 - over.makespan / sync.makespan if sync.makespan > 0 else 0.0,
        "utilisation": over.utilisation.tolist(),
    }
    if single_plan is not None:
        one = time_plan(single_plan, spec, policy="synchronous", **kwargs).makespan
        out["single_head"] = one
        out["gain_synchronous"] = one / sync.makespan if sync.makespan > 0 else math.inf
        out["gain_overlapped"] = one / over.makespan if over.makespan > 0 else math.inf
    return out
