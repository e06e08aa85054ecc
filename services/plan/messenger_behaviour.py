"""The plan service's state machine on the messenger robot: emergency stop and state, never driving.

The package robot's counterpart is :class:`services.plan.behaviour.Behaviour`;
the two share the :class:`~services.plan.behaviour_params.Decision` a tick produces
and the :class:`~services.plan.behaviour_params.BehaviourParams` confidences.
"""

from __future__ import annotations

import collections

from shared.messages import BehaviourState, CmdVel, HumanCommand
from shared.vocabulary import SHAPE_FOR_COMMAND

from .behaviour_params import IDLE, STOPPED, BehaviourParams, Decision

APPROACH_PHASE = "approach:"  # GestureProgress phases the dance service sends before it draws
CLEARING_PHASE = "clearing the way"  # ...and after a square, while it steps out of the package robot's way


class MessengerBehaviour:
    """The plan service's part on the messenger robot: emergency stop and state, never driving.

    On the messenger the human's go_to / follow commands are the dance
    service's job (approach the package robot, draw the shape). This machine
    only mirrors what happens, with the messenger-side states of
    :attr:`~shared.messages.BehaviourState.STATES`: ``approaching`` after
    such a command, ``drawing`` while the dance service reports gesture
    progress, ``idle`` when it is done; and it enforces the emergency stop:
    ``stopped`` from any state, with an emergency CmdVel every tick, until a
    new human command (which the dance service then carries out).

    >>> from shared.messages import GestureProgress
    >>> m = MessengerBehaviour()
    >>> m.on_command(HumanCommand(command="follow_me", confidence=0.9), 0.0); m.state
    True
    'approaching'
    >>> m.on_progress(GestureProgress(shape="square", phase="approach: searching for the package robot"), 0.5)
    True
    >>> m.state, m.detail
    ('approaching', 'searching for the package robot')
    >>> m.on_progress(GestureProgress(shape="square", phase="side1"), 1.0); m.state
    True
    'drawing'
    >>> m.tick(1.1).in_control
    False
    """

    def __init__(self, params: BehaviourParams | None = None) -> None:
        self.params = params or BehaviourParams()
        self.state = IDLE
        self.detail = "waiting for a human command"
        self.notes: collections.deque[str] = collections.deque(maxlen=16)  # as Behaviour's (none yet)

    def on_command(self, command: HumanCommand, now: float) -> bool:
        p = self.params
        if command.command == "stop":
            if command.confidence < p.min_stop_confidence:
                return False
            self.state, self.detail = STOPPED, f"emergency stop by {command.human or 'a human'}"
            return True
        if command.command in SHAPE_FOR_COMMAND and command.confidence >= p.min_command_confidence:
            # a command that makes the messenger draw a shape: the dance service approaches, then draws
            self.state = "approaching"
            self.detail = f"{command.command}: the dance service approaches the package robot"
            return True
        return False

    def on_progress(self, progress, now: float) -> bool:
        """GestureProgress from the dance service (``approach: ...`` phases while it comes to the package robot)."""
        if self.state == STOPPED:
            return False
        if progress.phase.startswith(APPROACH_PHASE) and not (progress.done or progress.aborted):
            self.state = "approaching"
            self.detail = progress.phase[len(APPROACH_PHASE):].strip() or "approaching the package robot"
            return True
        if progress.done or progress.aborted:
            self.state = IDLE
            self.detail = f"{progress.shape} {'aborted' if progress.aborted else 'drawn'}"
            if progress.done and progress.phase.startswith(CLEARING_PHASE):  # after a square: stepping aside
                self.detail += f"; {progress.phase}"
        else:
            self.state = "drawing"
            self.detail = f"drawing a {progress.shape}: {progress.phase} ({100 * progress.fraction:.0f} %)"
        return True

    def tick(self, now: float) -> Decision:
        """The state; a command (an emergency stop) only while stopped."""
        stopped = self.state == STOPPED
        stamp = max(now, 0.0)
        return Decision(cmd=CmdVel(emergency=stopped, stamp=stamp),
                        state=BehaviourState(state=self.state, detail=self.detail[:200], stamp=stamp),
                        in_control=stopped)
