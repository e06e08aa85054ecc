"""The plan service: costmaps, A* + DWA, following, and the behaviour state machine.

The algorithms are pure functions (and small state-holding objects driven by
the caller's clock) in :mod:`.costmap`, :mod:`.astar`, :mod:`.dwa`,
:mod:`.follow`, :mod:`.navigate` and :mod:`.behaviour`; :mod:`.service` is
the thin zenoh shell and the ``waggle plan`` command; :mod:`.bench` measures
the planners (``waggle bench plan``).
"""
