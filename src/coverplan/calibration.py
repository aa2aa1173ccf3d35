"""``coverplan calibrate``: a machine's time constants fitted to its controller's fire logs, written as a TOML.

A user with a real machine runs one job with the sample configuration's logger
(:mod:`coverplan.io.read.firelog`), then fits the spec the plan was timed with
to what the controller did (:func:`coverplan.kinematics.calibrate.calibrate`)
and plans the next jobs on the machine's true times.
"""

from __future__ import annotations

from pathlib import Path

from coverplan.io.read.firelog import read_fire_log
from coverplan.io.write.files import check_target, commit_files, distinct_targets
from coverplan.kinematics import resolve_machine_spec
from coverplan.kinematics.calibrate import Calibration, calibrate, spec_toml

__all__ = ["calibrate_logs"]


def calibrate_logs(logs, kinematics, output, *, hold_out: float = 0.3, force: bool = False) -> Calibration:
    """Fit ``kinematics`` (a preset name, a TOML path or a spec) to the fire ``logs``; write the fitted TOML.

    With several logs the last is held out, with one its last ``hold_out`` share of steps; the
    :class:`~coverplan.kinematics.calibrate.Calibration` says how the fitted model predicts it.  The
    output is checked before any work (never one of the logs or the machine TOML read) and written
    atomically.
    """
    output = Path(output)
    check_target(output, "machine TOML", force=force)
    inputs = [*logs, *([kinematics] if isinstance(kinematics, (str, Path)) and Path(kinematics).is_file() else [])]
    distinct_targets({"machine TOML": output}, inputs)
    spec = resolve_machine_spec(kinematics)
    cal = calibrate([read_fire_log(p) for p in logs], spec, hold_out=hold_out)
    note = f"fitted by coverplan calibrate to {', '.join(map(str, logs))} on {kinematics}\n" + cal.summary()
    commit_files([(output, spec_toml(cal.spec, note).encode(), None)], force=force)
    return cal
