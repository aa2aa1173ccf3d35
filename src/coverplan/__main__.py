"""``python -m coverplan``: the same command line as the ``coverplan`` script."""

from coverplan.cli.entry import main

main()
