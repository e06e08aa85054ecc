"""The plan service: costmaps, A* + DWA, following, and the behaviour state machine.

The algorithms are pure functions in :mod:`.costmap`, :mod:`.astar`,
:mod:`.dwa`, :mod:`.follow` and :mod:`.behaviour`; :mod:`.service` is the
thin zenoh shell and the ``waggle plan`` command.
"""
