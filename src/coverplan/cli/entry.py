"""The ``coverplan`` script: SIGINT / SIGTERM are caught before anything heavy is imported.

Until the command line takes them over (:mod:`coverplan.cli.app`), either signal
ends the run with exit code 130 and one line on stderr, never a traceback,
and nothing is written.
"""

import os
import signal
import sys


def _early(signum, frame):  # pragma: no cover - exercised through subprocesses
    os.write(2, b"coverplan: interrupted\n")
    os._exit(130)


def main() -> None:
    """Run the command line; exit without the interpreter's teardown (every output is committed by then).

    Python restores the default signal actions while it shuts down, so a signal in those last moments would
    kill a run whose work is done; ``os._exit`` after flushing ends it first.
    """
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _early)
    # lazy: the command line starts without numba and the planner
    from coverplan.cli.app import main as cli_main

    code = 0
    try:
        cli_main(prog_name="coverplan")
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        if not isinstance(e.code, (int, type(None))):
            print(e.code, file=sys.stderr)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
