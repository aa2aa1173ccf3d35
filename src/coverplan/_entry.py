"""The ``coverplan`` script: SIGINT / SIGTERM are caught before anything heavy is imported.

Until the command line takes them over (:mod:`coverplan.cli`), either signal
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
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _early)
    from coverplan.cli import main as cli_main

    cli_main(prog_name="coverplan")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
