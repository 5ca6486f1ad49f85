"""Stage-2 objectives, one per file: each ``objective(context)`` returns an
:class:`~..problem.Objective` (or None when it does not apply this tick).

To add a task: write ``tasks/<name>.py`` with ``objective(context) -> Objective | None`` and its
math in the docstring, and list it in :data:`TASKS` (docs/tasks-and-limits.md).
"""

from __future__ import annotations

from collections.abc import Callable

from ..context import TickContext
from ..problem import Objective
from . import (
    contact_force_regularization,
    momentum,
    pelvis_orientation,
    posture,
    swing_foot,
    torque_regularization,
    upper_body,
)

TASKS: tuple[Callable[[TickContext], Objective | None], ...] = (
    momentum.objective,
    contact_force_regularization.objective,
    swing_foot.objective,
    pelvis_orientation.objective,
    upper_body.objective,
    posture.objective,
    torque_regularization.objective,
)
