"""The fire log: what the controller did, as its sample configuration's HAL logger writes it.

The logger (``logger.hal`` beside the G-code program, :func:`coverplan.io.write.gcode.linuxcnc_config`)
is LinuxCNC's real-time ``sampler`` component read by ``halsampler``: one row, taken in the servo
thread, whenever one of the heads' handshake signals changes (a fire, an acknowledge, a bit change
or its acknowledge, rising or falling).  The file is text:

* a first line ``# coverplan fire log 1: sample t tool fire0 drilled0 bit0 bitok0 dx0 dy0 ... j<A> ...``
  naming the columns;
* one line a row, numbers separated by spaces, in that order: ``sample`` (halsampler's row
  number), ``t`` the controller's clock in seconds (servo periods times the period: the
  controller's own time, whatever the wall clock does), ``tool`` the tool in the spindles; per
  head r its ``fire``, ``drilled`` (acknowledge), ``bit`` (bit change asked) and ``bitok`` (fresh
  bit in) bits (0/1) and its ``dx``, ``dy`` offset outputs (program units); then every joint's
  position (program units) named ``j`` + its axis letter, in LinuxCNC's joint order (the axes
  of ``XYZABCUVW`` in use).

:func:`read_fire_log` reads it; :func:`fire_events` turns rows into per-head firings (rising
``fire``) and acknowledges (rising ``drilled``), each with its time, and the joint positions at
the firing; :func:`step_events` groups firings of one servo period into the steps of the
machine.  ``coverplan calibrate`` (:mod:`coverplan.kinematics.calibrate`) fits the machine's
time constants to them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coverplan.exceptions import InputError

__all__ = ["LogColumn", "FireLog", "log_columns", "read_fire_log", "fire_events", "step_events", "HEADER"]

#: The first line's prefix, with the format's version.
HEADER = "# coverplan fire log 1:"
_AXES = "XYZABCUVW"


@dataclass(frozen=True)
class LogColumn:
    """One column: its name, HAL type, the signal sampled and (when the logger makes the signal) the pin."""

    name: str
    kind: str
    signal: str
    pin: str | None = None


#: The handshake signals of head r, in the order of their bits in the ``flags`` columns.
FLAG_SIGNALS = ("fire", "drilled", "bit", "bitok")
#: The sampler's most columns: the logger takes at most this many heads.
MAX_LOG_HEADS = 5


def flag_signals(k: int) -> list[tuple[str, str]]:
    """(log name, HAL signal) of every handshake bit, bit ``4r + j`` of the flags."""
    hal = {"fire": "fire", "drilled": "drilled", "bit": "bit-change", "bitok": "bit-changed"}
    return [(f"{n}{r}", f"head{r}-{hal[n]}") for r in range(k) for n in FLAG_SIGNALS]


def log_columns(k: int, letters, table_axis: str = "Y") -> list[LogColumn]:
    """The sampler's columns for K heads on the axes ``letters`` (halsampler's ``sample`` not included).

    ``flags<g>`` packs 16 handshake bits (:func:`flag_signals`: bit ``4r + j`` is head r's
    fire, drilled, bit, bitok for j = 0..3, from 16 g on), so that a row fits the sampler's 20 columns.
    """
    cols = [
        LogColumn("t", "float", "log-clock", "log-clock.out"),
        LogColumn("tool", "s32", "log-tool", "iocontrol.0.tool-number"),
    ]
    cols += [LogColumn(f"flags{g}", "s32", f"log-flags{g}", f"wsum.{g}.sum") for g in range((4 * k + 15) // 16)]
    for r in range(k):
        cols += [LogColumn(f"dx{r}", "float", f"head{r}-dx"), LogColumn(f"dy{r}", "float", f"head{r}-dy")]
    coords = [a for a in _AXES if a in (table_axis, *letters)]
    cols += [LogColumn(f"j{a}", "float", f"log-j{j}", f"joint.{j}.pos-fb") for j, a in enumerate(coords)]
    return cols


@dataclass
class FireLog:
    """A read fire log: ``names`` of the columns and ``rows`` (R, C) float64, ``sample`` first."""

    names: list[str]
    rows: np.ndarray

    @property
    def heads(self) -> int:
        return sum(1 for n in self.names if n.startswith("fire"))

    def col(self, name: str) -> np.ndarray:
        try:
            return self.rows[:, self.names.index(name)]
        except ValueError:
            raise InputError(f"the fire log has no column {name!r}") from None

    @property
    def joint_axes(self) -> list[str]:
        return [n[1:] for n in self.names if n.startswith("j") and len(n) == 2]


def read_fire_log(path) -> FireLog:
    """Read a fire log (format: the module notes).

    Raises
    ------
    InputError
        A missing or unreadable file, a first line that is not the header, a row with another number
        of columns or a word that is not a number (naming the line), a log without rows.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except FileNotFoundError:
        raise InputError(f"{path}: no such fire log") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read the fire log: {getattr(e, 'strerror', None) or e}") from None
    lines = text.splitlines()
    if not lines or not lines[0].startswith(HEADER):
        raise InputError(f"{path}: not a coverplan fire log (the first line must start with {HEADER!r})")
    names = lines[0][len(HEADER) :].split()
    if len(names) < 4 or names[:3] != ["sample", "t", "tool"]:
        raise InputError(f"{path}: line 1: the columns must start with sample t tool, got {' '.join(names[:3])!r}")
    rows = []
    for i, ln in enumerate(lines[1:], start=2):
        words = ln.split()
        if not words or ln.lstrip().startswith("#"):
            continue
        if words[0] == "overrun":  # halsampler: samples were lost
            raise InputError(f"{path}: line {i}: the logger lost samples (halsampler overrun); log again")
        if len(words) != len(names):
            raise InputError(f"{path}: line {i}: {len(words)} numbers, the header names {len(names)} columns")
        try:
            rows.append([float(w) for w in words])
        except ValueError:
            raise InputError(f"{path}: line {i}: not a number in {ln.strip()[:80]!r}") from None
    if not rows:
        raise InputError(f"{path}: the fire log has no rows")
    arr = np.asarray(rows, dtype=np.float64)
    if not np.isfinite(arr).all():
        raise InputError(f"{path}: the fire log holds a value that is not finite")
    groups = [n for n in names if n.startswith("flags")]
    k = len([n for n in names if n.startswith("dx")])
    if not groups or len(groups) != (4 * k + 15) // 16:
        raise InputError(f"{path}: line 1: {k} heads need {(4 * k + 15) // 16} flags columns, got {len(groups)}")
    flags = arr[:, [names.index(g) for g in groups]].astype(np.int64)
    bits = []
    for i, (name, _) in enumerate(flag_signals(k)):
        bits.append((flags[:, i // 16] >> (i % 16)) & 1)
        names = names + [name]
    return FireLog(names, np.column_stack([arr, *bits]).astype(np.float64))


@dataclass
class FireEvents:
    """Per head: firing times ``fire[r]`` (F_r,), acknowledge times ``ack[r]``, and at each firing the
    offsets ``dx[r]``, ``dy[r]``, the tool and the joints' positions ``joints[r]`` (F_r, J)."""

    fire: list[np.ndarray]
    ack: list[np.ndarray]
    dx: list[np.ndarray]
    dy: list[np.ndarray]
    tool: list[np.ndarray]
    joints: list[np.ndarray]
    bit: list[np.ndarray]
    bit_ok: list[np.ndarray]
    joint_axes: list[str]


def _rises(v: np.ndarray) -> np.ndarray:
    """Rows where a 0/1 column becomes 1 (the first row counts when it is 1)."""
    on = v > 0.5
    return np.flatnonzero(on & ~np.concatenate([[False], on[:-1]]))


def fire_events(log: FireLog) -> FireEvents:
    """The per-head firings and acknowledges of a log (rising edges of ``fire``/``drilled``)."""
    k = log.heads
    t = log.col("t")
    jcols = [log.names.index(f"j{a}") for a in log.joint_axes]
    out = FireEvents([], [], [], [], [], [], [], [], log.joint_axes)
    for r in range(k):
        f = _rises(log.col(f"fire{r}"))
        out.fire.append(t[f])
        out.ack.append(t[_rises(log.col(f"drilled{r}"))])
        out.dx.append(log.col(f"dx{r}")[f])
        out.dy.append(log.col(f"dy{r}")[f])
        out.tool.append(log.col("tool")[f])
        out.joints.append(log.rows[np.ix_(f, jcols)])
        out.bit.append(t[_rises(log.col(f"bit{r}"))])
        out.bit_ok.append(t[_rises(log.col(f"bitok{r}"))])
    return out


@dataclass
class Steps:
    """The machine's steps in a log: per step its firing time ``t`` (S,), the latest acknowledge
    ``done`` (S,), the heads that fired ``heads`` (S, K) bool, the joints at the firing (S, J), the
    tool, the spread of the heads' firing times (``spread``, s) and whether a bit change came before."""

    t: np.ndarray
    done: np.ndarray
    heads: np.ndarray
    joints: np.ndarray
    tool: np.ndarray
    spread: np.ndarray
    bit_stop: np.ndarray
    joint_axes: list[str]


def step_events(log: FireLog, *, window: float | None = None) -> Steps:
    """Group the firings of a log into steps: firings within ``window`` seconds of a step's first one
    (default: half the shortest gap between firings of one head) are one step.

    Raises
    ------
    InputError
        A log without firings, or a firing without its acknowledge.
    """
    ev = fire_events(log)
    k = log.heads
    allf = np.concatenate(
        [np.c_[ev.fire[r], np.full(len(ev.fire[r]), r), np.arange(len(ev.fire[r]))] for r in range(k)]
    )
    if allf.size == 0:
        raise InputError("the fire log has no firings")
    allf = allf[np.argsort(allf[:, 0], kind="stable")]
    if window is None:
        gaps = [np.diff(ev.fire[r]) for r in range(k) if len(ev.fire[r]) > 1]
        g = np.concatenate(gaps) if gaps else np.array([1.0])
        window = 0.5 * float(g[g > 0].min()) if (g > 0).any() else 0.5
    groups: list[list[tuple[float, int, int]]] = []
    for tf, r, i in allf:
        if groups and tf - groups[-1][0][0] <= window and all(int(r) != q for _, q, _ in groups[-1]):
            groups[-1].append((tf, int(r), int(i)))
        else:
            groups.append([(tf, int(r), int(i))])
    s = len(groups)
    t = np.empty(s)
    done = np.empty(s)
    heads = np.zeros((s, k), dtype=bool)
    joints = np.empty((s, len(ev.joint_axes)))
    tool = np.empty(s)
    spread = np.empty(s)
    for j, g in enumerate(groups):
        times = [tf for tf, _, _ in g]
        t[j], spread[j] = min(times), max(times) - min(times)
        acks = []
        for tf, r, _ in g:
            heads[j, r] = True
            later = ev.ack[r][ev.ack[r] >= tf - 1e-9]
            if later.size == 0:
                raise InputError(f"the fire log has head {r}'s firing at {tf:.6f} s without its acknowledge")
            acks.append(float(later[0]))
        done[j] = max(acks)
        _, r0, i0 = g[0]
        joints[j] = ev.joints[r0][i0]
        tool[j] = ev.tool[r0][i0]
    bit_times = np.sort(np.concatenate(ev.bit)) if any(len(b) for b in ev.bit) else np.zeros(0)
    prev_done = np.concatenate([[-np.inf], done[:-1]])
    bit_stop = np.array([bool(((bit_times > a) & (bit_times < b)).any()) for a, b in zip(prev_done, t, strict=True)])
    return Steps(t, done, heads, joints, tool, spread, bit_stop, ev.joint_axes)
