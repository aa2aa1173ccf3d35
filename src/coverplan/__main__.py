"""``python -m coverplan``: the same command line as the ``coverplan`` script."""

from ._entry import main

main()
