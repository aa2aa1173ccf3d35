"""Ordering: a tour through the tuples, then the partial tuples inserted.

The stage itself is :func:`coverplan.order.tuples.order_tuples` (re-exported
here); its parts live in their own modules: :mod:`.idle` (idle head
placement), :mod:`.insert` (cheapest insertion), :mod:`.repair` (partner
exchange), :mod:`.search` (joint search of partners and order) and
:mod:`.timed` (machine-time 2-opt).
"""

from coverplan.order.tuples import FIXED_S_PER_STEP, SETUP_S_PER_STEP, STRATEGIES, order_tuples

__all__ = ["order_tuples", "STRATEGIES", "FIXED_S_PER_STEP", "SETUP_S_PER_STEP"]
