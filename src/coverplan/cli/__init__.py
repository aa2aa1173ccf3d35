"""The command line, a thin face over :func:`coverplan.solve` and the readers and writers.

- :mod:`~coverplan.cli.entry`: the ``coverplan`` script (signals caught before anything heavy is imported);
- :mod:`~coverplan.cli.app`: the click group and its commands (``plan``, ``verify``, ``demo``, ``tsp``,
  ``sweep``);
- :mod:`~coverplan.cli.inputs`, :mod:`~coverplan.cli.drills`: the options of several files and registration, and
  of the shop's drills;
- :mod:`~coverplan.cli.console`: the progress display and the summary; :mod:`~coverplan.cli.signals`: SIGINT and
  SIGTERM during a run.

Only click code lives here: every option maps onto a field of :class:`coverplan.SolveParams`, a read option or an
output of :func:`coverplan.write_outputs`.
"""
