"""Trajectory-free reactive stepping of humanoid robots on momentum control.

Layers (see ``docs/architecture.md``): ``model`` (robot description and rigid-body dynamics),
``control`` (momentum controller, indicators, postural and stepping input generators,
supervisor), ``sim`` (physics backends), ``experiments`` (scenarios, closed loop, metrics),
``viz`` and ``cli`` (faces).
"""

__version__ = "0.1.0"
