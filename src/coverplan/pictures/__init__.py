"""Pictures of a plan, as output formats beside the other writers of :mod:`coverplan.io.write.outputs`.

:mod:`coverplan.pictures.plotting` draws the plan (matplotlib: png, svg, pdf);
:mod:`coverplan.pictures.html` writes a self-contained page that plays it step
by step.  Both read a :class:`~coverplan.plan.Plan` and its points; neither
plans nor reads input.
"""
