"""The momentum controller: tasks and limits of one whole-body QP over x = [v̇; ρ], a maintained
QP solver behind a thin layer, and stage-3 inverse dynamics (see :mod:`.controller`)."""

from .controller import ContactSolution, MomentumController, MomentumControlResult

__all__ = ["ContactSolution", "MomentumControlResult", "MomentumController"]
