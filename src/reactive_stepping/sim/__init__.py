"""Physics backends behind one small interface (:class:`SimulationBackend`), and disturbances.

MuJoCo chooses its OpenGL backend when it is first imported, so the offscreen default
(``MUJOCO_GL=osmesa``) is set here, before anything imports ``mujoco``, unless the user chose one.
Physics never uses OpenGL; this only matters to :mod:`reactive_stepping.viz.video`.
"""

import os

os.environ.setdefault("MUJOCO_GL", "osmesa")

from .backend import SimulationBackend
from .disturbances import BoxThrow, Push

__all__ = ["BoxThrow", "Push", "SimulationBackend"]
