"""The two-rate form: look-ahead plans made beside the loop, tracked every tick.

- :mod:`.controller`: :class:`~controllers.online.two_rate.controller.LocalAvoidance`;
- :mod:`.planners`: where its plans are made (in line, a thread, a worker process).
"""
