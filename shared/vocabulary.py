"""The gesture vocabulary: the shapes the messenger draws, what each tells the package robot, and the human commands.

One table (:data:`VOCABULARY`) says, per shape, what it means to the package
robot and which human command makes the messenger draw it; every stage that
handles shapes (dance draws them, classify recognises them, decode reads the
triangle, plan acts on them, the evaluation scores them) takes them from
here, so a shape cannot be added to one stage and forgotten in another
without ``tests/test_vocabulary.py`` failing. Adding a shape takes its
drawing (``services.dance.shapes.plan_shape``), its class model
(``services.classify``: the calibrated ``classifier_config.json``, the
fallback models and the paper's bands in ``shared.equations.PAPER_BANDS``),
its meaning's action in ``services.plan.behaviour`` (for a new meaning) and
a pose for its command (``services.pose.vocabulary``).

=========  =========================  ==========================================  ========================
shape      meaning (package robot)    what the package robot does                 drawn for the command
=========  =========================  ==========================================  ========================
triangle   ``go_to_goal``             goes to the goal decoded from it            ``go_to``
square     ``follow_human``           follows the human                           ``follow_me``
circle     ``follow_messenger``       follows the messenger                       ``follow_messenger``
=========  =========================  ==========================================  ========================

Examples
--------
>>> SHAPES
('triangle', 'square', 'circle')
>>> CLASSIFIER_OUTPUTS[-1], MEANING_OF_SHAPE["circle"], SHAPE_FOR_COMMAND["follow_me"]
('unknown', 'follow_messenger', 'square')
"""

from __future__ import annotations

from dataclasses import dataclass

#: What a shape tells the package robot (:data:`MEANING_OF_SHAPE`).
MEANS_GO_TO_GOAL = "go_to_goal"  # go to the goal decoded from the gesture (its direction and duration)
MEANS_FOLLOW_MESSENGER = "follow_messenger"  # follow the robot that drew it
MEANS_FOLLOW_HUMAN = "follow_human"  # follow the human who gave the command
MEANINGS: tuple[str, ...] = (MEANS_GO_TO_GOAL, MEANS_FOLLOW_MESSENGER, MEANS_FOLLOW_HUMAN)

#: What the classifier answers when a trace is none of the shapes (or too poor to tell).
UNKNOWN = "unknown"


@dataclass(frozen=True)
class ShapeWord:
    """One shape of the gesture language."""

    shape: str  # its name, as the classifier answers it
    meaning: str  # one of MEANINGS: what the package robot does when it reads it
    command: str  # the human command (one of HUMAN_COMMANDS) that makes the messenger draw it


#: The gesture language (paper §3.1), in the order the stages list shapes.
VOCABULARY: tuple[ShapeWord, ...] = (
    ShapeWord("triangle", MEANS_GO_TO_GOAL, "go_to"),
    ShapeWord("square", MEANS_FOLLOW_HUMAN, "follow_me"),
    ShapeWord("circle", MEANS_FOLLOW_MESSENGER, "follow_messenger"),
)

#: The shapes the messenger can draw.
SHAPES: tuple[str, ...] = tuple(word.shape for word in VOCABULARY)
#: What the classifier may answer: a shape, or ``unknown``.
CLASSIFIER_OUTPUTS: tuple[str, ...] = SHAPES + (UNKNOWN,)
#: shape -> what it tells the package robot.
MEANING_OF_SHAPE: dict[str, str] = {word.shape: word.meaning for word in VOCABULARY}
#: human command -> the shape the messenger draws for it.
SHAPE_FOR_COMMAND: dict[str, str] = {word.command: word.shape for word in VOCABULARY}

#: The commands a human gives with her body (services/pose/vocabulary.py reads them; HumanCommand carries them):
#: none, the three that make the messenger draw a shape, package 1-3, and the emergency stop.
HUMAN_COMMANDS: tuple[str, ...] = ("none", "go_to", "follow_messenger", "follow_me", "package", "stop")
