"""Physics engines by name: ``make_simulation("mujoco" | "bullet", ...)``.

The closed loop, the CLI and the sweeps choose an engine by name; the Bullet backend (and PyBullet)
is imported only when asked for.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..errors import UnknownNameError
from ..model.description import RobotDescription
from .backend import SimulationBackend
from .disturbances import BoxThrow, Push
from .mismatch import NO_MISMATCH, PlantMismatch

#: The engines, the default first.
ENGINES = ("mujoco", "bullet")
DEFAULT_ENGINE = "mujoco"


def check_engine(engine: str) -> str:
    """``engine`` if it names an engine; :class:`UnknownNameError` otherwise."""
    if engine not in ENGINES:
        raise UnknownNameError("engine", str(engine), ENGINES)
    return engine


def make_simulation(
    engine: str,
    description: RobotDescription,
    pushes: Sequence[Push] = (),
    boxes: Sequence[BoxThrow] = (),
    mismatch: PlantMismatch = NO_MISMATCH,
) -> SimulationBackend:
    """A fresh, reset simulation of ``description`` in ``engine``, 1 ms step; ``mismatch``: how
    the simulated robot departs from the description (:mod:`.mismatch`)."""
    check_engine(engine)
    if engine == "bullet":
        from .bullet_backend import BulletSimulation

        return BulletSimulation(description, pushes=pushes, boxes=boxes, mismatch=mismatch)
    from .mujoco_backend import MujocoSimulation

    return MujocoSimulation(description, pushes=pushes, boxes=boxes, mismatch=mismatch)
