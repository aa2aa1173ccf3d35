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

from ..machine import InputError
from .placement import _centres, _table_offsets
from .profiles import Trajectory, _profile_phases, _Track
from .spec import MachineSpec, point_dwell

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
        ``move``, ``settle``, ``tool_change``, ``dwell`` seconds summed over
        steps on the critical path (synchronous) or per head (overlapped);
        ``table_travel`` and ``head_travel`` in mm.
    utilisation
        (K,) fraction of the makespan each head spends processing.
    motion
        The trajectories, for :func:`~coverplan.kinematics.check_motion`.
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

    def to_dict(self) -> dict:
        """Summary numbers, JSON-ready (no per-step arrays)."""
        return {"policy": self.policy, "makespan": float(self.makespan),
                "totals": {k: float(v) for k, v in self.totals.items()},
                "utilisation": [float(u) for u in (self.utilisation if self.utilisation is not None else [])]}


def _plan_arrays(plan, spec: MachineSpec, geometry: str | None = None):
    """The plan's arrays and the geometry to time it in (default: the plan machine's spacing rule)."""
    if geometry is None:
        geometry = getattr(plan.machine, "spacing", "gantry")
    if geometry not in GEOMETRIES:
        raise InputError(f"geometry must be one of {', '.join(GEOMETRIES)}, got {geometry!r}")
    k = plan.machine.robots
    delta = plan.machine.delta if spec.delta is None else spec.delta
    s_min = plan.machine.s_min if spec.s_min is None else spec.s_min
    steps = np.asarray(plan.steps, dtype=np.int64).reshape(-1, k)
    pos = np.asarray(plan.positions, dtype=np.float64).reshape(-1, 2 * k)
    if steps.shape[0] == 0:
        raise InputError("the plan has no steps")
    if spec.robots is not None and spec.robots != k:
        raise InputError(f"the machine has {spec.robots} heads, the plan {k}")
    if geometry == "paper":
        s_min = s_min - 2.0 * delta
    return steps, pos, k, delta, s_min, geometry


def time_plan(plan, spec: MachineSpec, *, policy: str = "synchronous", dwell=None, points=None,
              tool=None, tools=None, closed: bool = False, geometry: str | None = None) -> TimeReport:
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
    steps, pos, k, delta, s_min, geometry = _plan_arrays(plan, spec, geometry)
    n_pts = int(plan.n_points)
    if points is not None:
        dwell = points.dwell if dwell is None else dwell
        tool = points.tool if tool is None else tool
        tools = points.tools if tools is None else tools
    dw = point_dwell(spec, n_pts, dwell=dwell, tool=tool, tools=tools)
    tl = np.zeros(n_pts, dtype=np.int64) if tool is None else np.asarray(tool, dtype=np.int64)
    T = steps.shape[0]
    busy = steps >= 0
    xs, ys = pos[:, 0::2], pos[:, 1::2]
    ty = _table_offsets(ys, busy, delta)
    cx = xs.copy() if geometry == "paper" else _centres(xs, busy, delta, s_min)
    d_step = np.where(busy, dw[np.where(busy, steps, 0)], 0.0)
    # tool changes: a head's tool differs from the last one it used
    change = np.zeros((T, k), dtype=bool)
    for r in range(k):
        rows = np.flatnonzero(busy[:, r])
        if rows.size > 1:
            tt = tl[steps[rows, r]]
            change[rows[1:], r] = tt[1:] != tt[:-1]
    tc = np.where(change, spec.tool_change, 0.0)

    heads = [_Track(0.0, float(cx[0, r])) for r in range(k)]
    table = _Track(0.0, float(ty[0]))
    phase_cache: dict[tuple[str, float], list] = {}

    def phases(axis: str, d: float):
        key = (axis, d)
        if key not in phase_cache:
            phase_cache[key] = _profile_phases(d, spec.x if axis == "x" else spec.y)
        return phase_cache[key]

    ms, arr, ds, de = (np.zeros((T, k)) for _ in range(4))
    start, end = np.zeros(T), np.zeros(T)
    free = np.zeros(k)  # when each head has finished its last activity
    arrived = np.zeros(k)  # when each head reached its latest centre
    table_ready = 0.0  # when the table has arrived and settled (no dwell before)
    tot = {"move": 0.0, "settle": 0.0, "tool_change": 0.0, "dwell": 0.0}

    def group_move(members, t0):
        """Move ``members`` proportionally from t0; returns the group's duration."""
        dxs = cx[t][members] - cx[t - 1][members]
        big = int(np.argmax(np.abs(dxs)))
        dmax = float(abs(dxs[big]))
        if dmax <= 0:
            return 0.0
        ph = phases("x", dmax)
        dur = sum(p[0] for p in ph)
        for r, dx in zip(members, dxs, strict=True):
            if dx != 0:
                heads[r].move(t0, ph, float(cx[t - 1][r]), float(dx) / dmax)
        return dur

    def barrier_step(t0, t):
        """A step whose moves all start at t0 (the synchronous pattern)."""
        dy = float(ty[t] - ty[t - 1]) if t > 0 else 0.0
        t_y = 0.0
        if dy != 0:
            ph = phases("y", abs(dy))
            t_y = sum(p[0] for p in ph)
            table.move(t0, ph, float(ty[t - 1]), math.copysign(1.0, dy))
        t_x = group_move(list(range(k)), t0) if t > 0 else 0.0
        m = max(t_x, t_y)
        settle = spec.settle if m > 0 else 0.0
        return t_x, m, settle

    for t in range(T):
        if policy == "synchronous":
            t0 = float(free.max())
            t_x, m, settle = barrier_step(t0, t)
            tchange = float(tc[t].max())
            go = t0 + m + tchange + settle
            ms[t], arr[t] = t0, t0 + t_x
            ds[t] = go
            de[t] = go + d_step[t]
            free[:] = go + d_step[t].max()
            arrived[:] = t0 + t_x
            tot["move"] += m
            tot["settle"] += settle
            tot["tool_change"] += tchange
            tot["dwell"] += float(d_step[t].max())
        else:
            table_moves = t == 0 or ty[t] != ty[t - 1]
            if table_moves:
                t0 = float(free.max())
                t_x, m, settle = barrier_step(t0, t)
                ms[t], arr[t] = t0, t0 + t_x
                ds[t] = t0 + m + tc[t] + settle
                arrived[:] = t0 + t_x
                table_ready = t0 + m + settle
            else:
                moved = cx[t] != cx[t - 1]
                lo = np.minimum(cx[t], cx[t - 1])
                hi = np.maximum(cx[t], cx[t - 1])
                groups: list[list[int]] = [[0]]
                for r in range(1, k):
                    coupled = (policy == "overlapped" and (moved[r] or moved[r - 1])
                               and lo[r] - hi[r - 1] < s_min - 1e-9)
                    if coupled:
                        groups[-1].append(r)
                    else:
                        groups.append([r])
                new_arrived = arrived.copy()
                for g in groups:
                    t0 = float(free[g].max())
                    if policy == "overlapped":
                        outer = [r for r in (g[0] - 1, g[-1] + 1) if 0 <= r < k]
                        if outer:
                            t0 = max(t0, float(arrived[outer].max()))
                    dur = group_move(g, t0)
                    for r in g:
                        ms[t, r] = t0
                        arr[t, r] = t0 + dur
                        new_arrived[r] = t0 + dur
                        ds[t, r] = max(t0 + dur + tc[t, r] + (spec.settle if moved[r] else 0.0), table_ready)
                arrived = new_arrived
            de[t] = ds[t] + d_step[t]
            free = np.where(busy[t], de[t], arr[t])
            de[t] = np.where(busy[t], de[t], ds[t])
        start[t] = ms[t].min()
        end[t] = de[t][busy[t]].max()

    makespan = float(free.max()) if policy != "synchronous" else float(free[0])
    if closed and T > 1:
        t0 = makespan
        dy = float(ty[0] - ty[-1])
        t_y = 0.0
        if dy != 0:
            ph = phases("y", abs(dy))
            t_y = sum(p[0] for p in ph)
            table.move(t0, ph, float(ty[-1]), math.copysign(1.0, dy))
        dxs = cx[0] - cx[-1]
        dmax = float(np.abs(dxs).max())
        t_x = 0.0
        if dmax > 0:
            ph = phases("x", dmax)
            t_x = sum(p[0] for p in ph)
            for r in range(k):
                if dxs[r] != 0:
                    heads[r].move(t0, ph, float(cx[-1][r]), float(dxs[r]) / dmax)
        makespan = t0 + max(t_x, t_y)
    if policy != "synchronous":
        tot = {"move": float((arr - ms).sum()), "settle": 0.0, "tool_change": float(tc.sum()),
               "dwell": float(d_step.sum())}
        tot["settle"] = float((ds - arr).sum() - tot["tool_change"])
    tot["table_travel"] = float(np.abs(np.diff(ty)).sum())
    tot["head_travel"] = float(np.abs(np.diff(cx, axis=0)).sum())
    util = d_step.sum(axis=0) / makespan if makespan > 0 else np.zeros(k)
    motion = Motion([h.done() for h in heads], table.done())
    return TimeReport(policy, start, end, ms, arr, ds, de, cx, ty, makespan, tot, util, motion)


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
    out = {"machine": spec.name, "synchronous": sync.makespan, "overlapped": over.makespan,
           "overlap_saving": 1.0 - over.makespan / sync.makespan if sync.makespan > 0 else 0.0,
           "utilisation": over.utilisation.tolist()}
    if single_plan is not None:
        one = time_plan(single_plan, spec, policy="synchronous", **kwargs).makespan
        out["single_head"] = one
        out["gain_synchronous"] = one / sync.makespan if sync.makespan > 0 else math.inf
        out["gain_overlapped"] = one / over.makespan if over.makespan > 0 else math.inf
    return out
