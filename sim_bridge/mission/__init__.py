"""The simulated mission that ``waggle demo`` (:mod:`sim_bridge.demo`) plays and judges.

- :mod:`~sim_bridge.mission.scenario`: the scenario's ``mission:`` section (``Mission``), the run's
  scenario file and the robots' config files.
- :mod:`~sim_bridge.mission.judge`: the judge's zenoh I/O, one session per domain (``Judge``), and the
  isolation check.
- :mod:`~sim_bridge.mission.walks`: where the human can stand and walk and what a robot can see of her (pure).
- :mod:`~sim_bridge.mission.phases`: the phases, played and judged by ``MissionRunner``.
- :mod:`~sim_bridge.mission.report`: ``report.json``, ``topview.png`` and ``gestures.json``.
"""
