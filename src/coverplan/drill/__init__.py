"""The shop's drills: the bits it stocks, how a drill file's tools map onto them, and bit life.

- :mod:`~coverplan.drill.toolmap`: :class:`Bit`, :class:`ToolMap` (read from ``--drills`` or a tool map file),
  the mapping of file tools onto bits (:class:`ToolMapping`) and the points it gives;
- :mod:`~coverplan.drill.bits`: hit limits and where a head gets a fresh bit (numpy only), counted by the
  ordering, the kinematics and the report alike.

Below :mod:`coverplan.order` and :mod:`coverplan.kinematics`, so both may use it and the plan records its blocks
typed.
"""
