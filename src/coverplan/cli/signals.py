"""Signals and the committing of outputs, for the ``coverplan`` command: the one place that handles them.

SIGINT and SIGTERM are caught from the first moment (:func:`early_signals`,
before numpy and numba are imported).  Until a plan exists they end the run
with exit 130 and nothing written; while the planner optimises
(:func:`graceful_stop`), the first one asks it to stop and keep its best
valid plan and a second one aborts at once; while the outputs are committed
(:func:`committing`) a signal aborts them (their temporaries are removed on
the way out), and once they are in place the run is over and it is let be.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager

import click

__all__ = ["EXIT_INTERRUPTED", "committing", "early_signals", "exit_interrupted", "graceful_stop", "new_run"]

EXIT_INTERRUPTED = 130

_COMMITTING = {"now": False, "done": False}


def new_run() -> None:
    """A new run of the command (in-process callers run several)."""
    _COMMITTING.update(now=False, done=False)


def _interrupted(signum=None, frame=None):
    """Outside the planner's own handling: while outputs are committed, abort them; once they are in place
    let the signal be; at any other moment nothing is being written, so end at once (a library that is being
    imported could otherwise turn the interruption into an error of its own)."""
    if _COMMITTING["done"]:
        return
    if _COMMITTING["now"]:
        raise KeyboardInterrupt
    exit_interrupted()


def exit_interrupted() -> None:
    """Exit 130 with one line, at once: the outputs are committed together or not at all, so nothing is pending.

    (``os._exit``: an interpreter that saw a KeyboardInterrupt inside an import may otherwise end by SIGINT.)
    """
    import os

    click.echo("coverplan: interrupted", err=True)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(EXIT_INTERRUPTED)


def early_signals() -> None:
    """SIGINT / SIGTERM end the run cleanly (exit 130, nothing written) until the planner takes them over."""
    import signal

    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.signal(sig, _interrupted)
        except (ValueError, OSError):  # not the main thread: leave the handlers alone
            return


@contextmanager
def graceful_stop():
    """Yield ``stop() -> bool``: SIGINT / SIGTERM ask the planner to stop and keep its best plan; a second one aborts."""
    import signal
    import threading

    event = threading.Event()

    def handler(signum, frame):
        if event.is_set():
            raise KeyboardInterrupt
        event.set()

    old = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield event.is_set
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def _committed() -> None:
    _COMMITTING["done"] = True


@contextmanager
def committing():
    """Within this block outputs are committed: a signal aborts them; yields the ``on_committed`` callback."""
    _COMMITTING["now"] = True
    try:
        yield _committed
    finally:
        _COMMITTING["now"] = False
