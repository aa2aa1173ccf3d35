#!/usr/bin/python3
"""A headless LinuxCNC "display": runs one program on the controller to its end, then exits.

LinuxCNC starts it as ``[DISPLAY] DISPLAY`` (``linuxcnc`` runs ``DISPLAY -ini INI``) with Debian's
/usr/bin/python3, which has LinuxCNC's ``linuxcnc`` module; when it exits, LinuxCNC shuts down.
It takes the machine out of E-stop, turns it on, homes every joint, opens the program named by
``COVERPLAN_SIM_PROGRAM`` and runs it in AUTO mode until the interpreter is idle again, and writes
what happened as JSON to ``COVERPLAN_SIM_RESULT``: ``stage`` (the last stage reached: "started",
"on", "homed", "auto", "done"), ``errors`` (the controller's error messages), ``error`` (why it
stopped early), ``seconds``, ``task_state``.
"""

import json
import os
import time

out = {"stage": "started", "errors": [], "error": None}


def main():
    import linuxcnc

    s, c, e = linuxcnc.stat(), linuxcnc.command(), linuxcnc.error_channel()
    t0 = time.time()

    def until(cond, what, timeout=30.0, act=None):
        t = time.time()
        while time.time() - t < timeout:
            if act is not None:
                act()
            time.sleep(0.1)
            s.poll()
            m = e.poll()
            if m:
                out["errors"].append(str(m[1]))
            if cond():
                return
        raise RuntimeError(f"timed out after {timeout:g} s waiting for {what}")

    until(lambda: True, "the status channel")
    until(
        lambda: s.task_state in (linuxcnc.STATE_ESTOP_RESET, linuxcnc.STATE_ON),
        "E-stop reset",
        act=lambda: c.state(linuxcnc.STATE_ESTOP_RESET),
    )
    until(lambda: s.task_state == linuxcnc.STATE_ON, "machine on", act=lambda: c.state(linuxcnc.STATE_ON))
    out["stage"] = "on"
    until(lambda: s.task_mode == linuxcnc.MODE_MANUAL, "manual mode", act=lambda: c.mode(linuxcnc.MODE_MANUAL))
    c.teleop_enable(False)
    c.wait_complete()
    c.home(-1)
    c.wait_complete()
    until(lambda: all(s.homed[j] for j in range(s.joints)), "homing", timeout=60)
    out["stage"] = "homed"
    until(lambda: s.task_mode == linuxcnc.MODE_AUTO, "auto mode", act=lambda: c.mode(linuxcnc.MODE_AUTO))
    c.program_open(os.environ["COVERPLAN_SIM_PROGRAM"])
    c.wait_complete()
    out["stage"] = "auto"
    c.auto(linuxcnc.AUTO_RUN, 0)
    c.wait_complete()
    limit = float(os.environ.get("COVERPLAN_SIM_TIMEOUT", "900"))
    until(
        lambda: s.interp_state == linuxcnc.INTERP_IDLE and s.queue == 0 and s.exec_state == linuxcnc.EXEC_DONE,
        "the program's end",
        timeout=limit,
    )
    out["stage"] = "done"
    out["seconds"] = time.time() - t0
    time.sleep(1.0)  # the fire log's last rows reach halsampler
    m = e.poll()  # the last error message
    if m:
        out["errors"].append(str(m[1]))
    out["task_state"] = int(s.task_state)


if __name__ == "__main__":
    try:
        main()
    except Exception as ex:  # everything goes into the result file; LinuxCNC shuts down when this exits
        out["error"] = f"{type(ex).__name__}: {ex}"
    with open(os.environ["COVERPLAN_SIM_RESULT"], "w") as fh:
        json.dump(out, fh)
