"""``python -m coverplan.jit``: the warm-up's process (see :mod:`coverplan.jit.warmup`).

It plans the machine and the choices pickled on its standard input with
:func:`~coverplan.jit.warmup.warm_plan`, so that numba compiles and caches
the kernels they use; it writes nothing else and its exit code is all it says.
"""

import pickle
import sys

from coverplan.jit.warmup import warm_plan
from coverplan.planner import solve


def main() -> int:
    try:
        machine, params = pickle.loads(sys.stdin.buffer.read())
        warm_plan(solve, machine, params)
    except BaseException:
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
