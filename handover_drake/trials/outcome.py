"""A handover trial's outcome: one ``Status`` and one ``classify`` for the env, the
evaluation and the scripted handover.

Precedence, first match wins: the simulation failed (FAILURE_SOLVER); the receiver's grasp
was uncertain, so no handover was attempted (UNCERTAIN_GRASP); the robot or the
object touched the receiver's hand (FAILURE_HUMAN_CONTACT, it stays); the object is not
within the tolerances (IN_PROGRESS while the trial runs, FAILURE_TIMEOUT once it has
ended: a hand closing on an object short of its target is no test of the hold); the
closing check ran and the object fell (FAILURE_OBJECT_DROP); else SUCCESS.
"""

from __future__ import annotations

import enum

STEP_LIMIT = 100  # control steps of 0.1 s: a trial (and an env episode) lasts at most 10 s
SETTLE_STEPS = 20  # at most 2 s more, once within the tolerances, to come within the closing gate


class Status(enum.StrEnum):
    """What a trial came to (a str: it compares and serialises as its name)."""

    IN_PROGRESS = "IN_PROGRESS"
    SUCCESS = "SUCCESS"
    FAILURE_HUMAN_CONTACT = "FAILURE_HUMAN_CONTACT"
    FAILURE_OBJECT_DROP = "FAILURE_OBJECT_DROP"
    FAILURE_TIMEOUT = "FAILURE_TIMEOUT"
    FAILURE_SOLVER = "FAILURE_SOLVER"
    UNCERTAIN_GRASP = "UNCERTAIN_GRASP"


def classify(*, within_tolerances: bool, touched: bool, solver_failure: bool = False, ended: bool = False,
             held: bool | None = None, grasp_uncertain: bool = False) -> Status:
    """The Status of a trial (module docstring): ``within_tolerances`` of the object's pose
    now (or at closing), ``touched`` the hand so far, ``ended`` (the step limit or the
    closing reached), ``held`` by the closing check (None where it did not run),
    ``grasp_uncertain`` (the classifier would not say which grasp the receiver waits with)."""
    if solver_failure:
        return Status.FAILURE_SOLVER
    if grasp_uncertain:
        return Status.UNCERTAIN_GRASP
    if touched:
        return Status.FAILURE_HUMAN_CONTACT
    if not within_tolerances:
        return Status.FAILURE_TIMEOUT if ended else Status.IN_PROGRESS
    if held is False:
        return Status.FAILURE_OBJECT_DROP
    return Status.SUCCESS
