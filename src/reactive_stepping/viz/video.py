"""MP4 videos of a MuJoCo run, with the active pushes drawn as red arrows.

The default view of a pushed run follows the robot's CoM from the side of the (first) push:
the camera looks perpendicular to the push direction, from the robot's front half, so that the
arrow crosses the image instead of pointing at the camera with the body in front of it. A run
without pushes is filmed by the robot's MJCF camera ``track`` when it has one.

Usage::

    with VideoRecorder(sim, "run.mp4") as video:
        for _ in range(n_steps):
            sim.step(controller(sim.read_state()))
            video.capture()  # grabs a frame only when one is due (by sim time)

Rendering is offscreen through OSMesa by default (``MUJOCO_GL=osmesa``; set before MuJoCo is
first imported, which :mod:`reactive_stepping.sim` also does). About 0.1 s per 320×240 frame
on a plain CPU, so keep videos short or small.
"""

from __future__ import annotations

import importlib
import math
import os

os.environ.setdefault("MUJOCO_GL", "osmesa")

from pathlib import Path
from types import TracebackType
from typing import Any

import mujoco
import numpy as np

from ..errors import InvalidInputError, ReactiveSteppingError, UnknownNameError
from ..sim.mujoco_backend import MujocoSimulation

#: Arrow length per newton of push force (m/N): 170 N makes a 0.6 m connector. (MuJoCo 4.1's
#: renderer draws an arrow geom about half its connector's length, measured: ~0.3 m on screen.)
ARROW_LENGTH_M_PER_N = 0.6 / 170.0
ARROW_WIDTH_M = 0.025
#: The arrow's tip stops this far short of the CoM, so that the body does not hide its head.
ARROW_GAP_M = 0.12
ARROW_RGBA = np.array([0.9, 0.05, 0.05, 1.0], dtype=np.float32)
#: The side view of a pushed run: distance from the robot's CoM (m) and elevation (deg; negative
#: looks down on it).
SIDE_CAMERA_DISTANCE_M = 2.6
SIDE_CAMERA_ELEVATION_DEG = -12.0
#: The MJCF camera a run without pushes is filmed with, if the robot has it.
DEFAULT_MJCF_CAMERA = "track"


def side_view_azimuth_deg(push_direction_deg: float) -> float:
    """MuJoCo camera azimuth (the direction it looks, deg) perpendicular to a push direction,
    of the two choosing the one whose camera stands on the robot's front side (+x), the first on
    a tie (a push straight forward or backward: the camera on the robot's right)."""
    candidates = (push_direction_deg + 90.0, push_direction_deg - 90.0)
    # the camera stands at azimuth + 180°: in front of the robot when cos(azimuth) < 0
    best = min(candidates, key=lambda az: round(math.cos(math.radians(az)), 9))
    return best % 360.0


def side_camera(sim: MujocoSimulation, push_direction_deg: float) -> mujoco.MjvCamera:
    """A camera tracking the robot's CoM, looking across ``push_direction_deg``."""
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = int(
        mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, sim.description.pelvis_body)
    )
    camera.distance = SIDE_CAMERA_DISTANCE_M
    camera.azimuth = side_view_azimuth_deg(push_direction_deg)
    camera.elevation = SIDE_CAMERA_ELEVATION_DEG
    return camera


def _sync_gl_backend() -> None:
    """Make MuJoCo's GL backend follow ``MUJOCO_GL`` even if ``mujoco`` was imported first.

    MuJoCo reads ``MUJOCO_GL`` once, when its GL-context module is first imported (by
    ``import mujoco``). If something imported ``mujoco`` before this module set the default,
    that choice is stale (GLFW, which needs a display); re-reading the module fixes it. A no-op
    when the choice already matches or MuJoCo's layout differs from the one this knows.
    """
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:  # pragma: no cover - other MuJoCo layouts
        return
    wanted = os.environ.get("MUJOCO_GL", "").lower().strip()
    chosen = getattr(gl_context, "_MUJOCO_GL", wanted)
    if chosen != wanted:
        importlib.reload(gl_context)


class RenderingUnavailableError(ReactiveSteppingError):
    """Offscreen rendering cannot start (no OpenGL backend); the message says how to fix it."""


class VideoRecorder:
    """Record frames of a :class:`MujocoSimulation` into an H.264 MP4 (yuv420p).

    Args:
        sim: the simulation to film.
        path: the MP4 file to write (parent directories are created).
        fps: frames per second of sim time.
        width, height: frame size in pixels (even numbers; the model's offscreen buffer is
            enlarged if needed).
        camera: name of an MJCF camera; None (default): the side view of the first push
            (:func:`side_camera`), or the MJCF camera ``track`` in a run without pushes.

    Use as a context manager; :meth:`capture` after every physics step. On an exception the
    partial file is removed.
    """

    def __init__(
        self,
        sim: MujocoSimulation,
        path: str | os.PathLike[str],
        fps: int = 30,
        width: int = 640,
        height: int = 480,
        camera: str | None = None,
    ) -> None:
        if not (isinstance(fps, int | float) and np.isfinite(fps) and 1 <= fps <= 240):
            raise InvalidInputError(f"fps must be a number in [1, 240], got {fps!r}")
        for label, value in (("width", width), ("height", height)):
            if not isinstance(value, int) or value < 16 or value % 2:
                raise InvalidInputError(f"{label} must be an even integer >= 16, got {value!r}")
        view: int | mujoco.MjvCamera
        if camera is None and not sim.pushes:
            camera_id = int(
                mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_CAMERA, DEFAULT_MJCF_CAMERA)
            )
            view = camera_id if camera_id >= 0 else side_camera(sim, 0.0)
        elif camera is None:
            view = side_camera(sim, sim.pushes[0].direction_deg)
        else:
            view = int(mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_CAMERA, camera))
            if view < 0:
                cameras = [sim.model.camera(i).name for i in range(sim.model.ncam)]
                raise UnknownNameError("camera", camera, cameras)
        self._sim = sim
        self._path = Path(path)
        self._fps = float(fps)
        self._width = width
        self._height = height
        self._camera = view
        self._renderer: mujoco.Renderer | None = None
        self._writer: Any = None
        self._frames = 0
        self._first_time_s = 0.0

    @property
    def path(self) -> Path:
        return self._path

    @property
    def frames_written(self) -> int:
        return self._frames

    # ------------------------------------------------------------------ lifecycle
    def open(self) -> VideoRecorder:
        """Start the renderer and the MP4 writer (done by ``with``)."""
        if self._renderer is not None:
            return self
        import imageio.v2 as imageio

        model = self._sim.model
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), self._width)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), self._height)
        _sync_gl_backend()
        try:
            self._renderer = mujoco.Renderer(model, height=self._height, width=self._width)
        except Exception as exc:  # the GL backends raise assorted error types
            raise RenderingUnavailableError(
                f"offscreen rendering failed ({type(exc).__name__}: {exc}); set MUJOCO_GL=osmesa "
                "(needs libosmesa6) or MUJOCO_GL=egl before importing mujoco"
            ) from exc
        self._path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._writer = imageio.get_writer(
                str(self._path),
                format="FFMPEG",
                mode="I",
                fps=self._fps,
                codec="libx264",
                pixelformat="yuv420p",
                macro_block_size=2,
                ffmpeg_log_level="error",
            )
        except Exception:
            self._close_renderer()
            raise
        self._frames = 0
        self._first_time_s = self._sim.time_s
        return self

    def close(self) -> None:
        """Finish the MP4 and free the renderer."""
        try:
            if self._writer is not None:
                writer, self._writer = self._writer, None
                writer.close()
        finally:
            self._close_renderer()

    def _close_renderer(self) -> None:
        if self._renderer is not None:
            renderer, self._renderer = self._renderer, None
            renderer.close()

    def __enter__(self) -> VideoRecorder:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        try:
            self.close()
        finally:
            if exc_type is not None:
                self._path.unlink(missing_ok=True)

    # ------------------------------------------------------------------ frames
    def capture(self) -> bool:
        """Grab a frame if one is due at the current sim time; returns whether it did."""
        if self._renderer is None:
            raise ReactiveSteppingError("VideoRecorder.capture() before open() / 'with'")
        due_s = self._first_time_s + self._frames / self._fps
        if self._sim.time_s < due_s - 1e-9:
            return False
        self._writer.append_data(self.render())
        self._frames += 1
        return True

    def render(self, draw_pushes: bool = True) -> np.ndarray:
        """The current view (height, width, 3) uint8, with the active pushes' arrows."""
        renderer = self._renderer
        if renderer is None:
            raise ReactiveSteppingError("VideoRecorder.render() before open() / 'with'")
        renderer.update_scene(self._sim.data, camera=self._camera)
        if draw_pushes:
            self._draw_pushes(renderer.scene)
        return np.asarray(renderer.render())

    def _draw_pushes(self, scene: mujoco.MjvScene) -> None:
        """Add one red arrow per active push, pointing at the body's CoM along the force."""
        for push, point in self._sim.active_pushes():
            if push.force_n <= 0.0 or scene.ngeom >= scene.maxgeom:
                continue
            tip = point - ARROW_GAP_M * push.direction_in_world
            tail = tip - ARROW_LENGTH_M_PER_N * push.force_in_world_n
            geom = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(
                geom,
                mujoco.mjtGeom.mjGEOM_ARROW,
                np.zeros(3),
                np.zeros(3),
                np.eye(3).ravel(),
                ARROW_RGBA,
            )
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, ARROW_WIDTH_M, tail, tip)
            scene.ngeom += 1
