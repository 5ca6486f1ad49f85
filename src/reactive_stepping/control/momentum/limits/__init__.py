"""Stage-2 constraints, one per file: each ``constraint(context)`` returns a
:class:`~..problem.Constraint` or :class:`~..problem.Bounds` (or None when it does not apply).

To add a limit: write ``limits/<name>.py`` with ``constraint(context)`` and its math in the
docstring, and list it in :data:`HARD` or :data:`RELAXABLE` (docs/tasks-and-limits.md).
``RELAXABLE`` limits are dropped, in reverse order, if the QP has no solution with them.
"""

from __future__ import annotations

from collections.abc import Callable

from ..context import TickContext
from ..problem import Bounds, Constraint
from . import contact_forces, floating_base, joint_position, joint_velocity, support_feet, torque

Limit = Callable[[TickContext], Constraint | Bounds | None]

#: Always enforced: physics (the floating base is unactuated), contacts.
HARD: tuple[Limit, ...] = (floating_base.constraint, support_feet.constraint, contact_forces.bounds)
#: Enforced unless the problem has no solution with them (dropped from the last).
RELAXABLE: tuple[Limit, ...] = (torque.constraint, joint_position.bounds, joint_velocity.bounds)
