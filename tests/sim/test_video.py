"""The MP4 writer: a short pushed run becomes a non-empty video; failures leave no file."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from reactive_stepping.errors import UnknownNameError
from reactive_stepping.model import RobotDescription
from reactive_stepping.sim.disturbances import Push
from reactive_stepping.sim.mujoco_backend import MujocoSimulation
from reactive_stepping.viz.video import (
    RenderingUnavailableError,
    VideoRecorder,
    side_view_azimuth_deg,
)

WIDTH, HEIGHT = 240, 180


def _red_pixels(frame: np.ndarray) -> int:
    rgb = frame.astype(int)
    return int(np.sum((rgb[..., 0] > 150) & (rgb[..., 1] < 70) & (rgb[..., 2] < 70)))


def _renderer_or_skip(sim: MujocoSimulation, path: Path) -> VideoRecorder:
    recorder = VideoRecorder(sim, path, fps=20, width=WIDTH, height=HEIGHT)
    try:
        recorder.open()
    except RenderingUnavailableError as exc:
        pytest.skip(f"offscreen rendering unavailable: {exc}")
    return recorder


def test_writes_an_mp4_of_a_pushed_run(
    robot: RobotDescription, pd_hold: Callable, tmp_path: Path
) -> None:
    push = Push(force_n=120.0, duration_s=0.2, direction_deg=90.0, start_s=0.05)
    sim = MujocoSimulation(robot, pushes=[push])
    path = tmp_path / "videos" / "push.mp4"
    controller = pd_hold(sim)
    with _renderer_or_skip(sim, path) as video:
        state = sim.read_state()
        for k in range(300):
            sim.step(controller(state))
            state = sim.read_state()
            video.capture()
            if k == 100:  # the push is active: its arrow adds red pixels to the view
                frame = video.render()
                plain = video.render(draw_pushes=False)
                assert frame.shape == (HEIGHT, WIDTH, 3)
                assert _red_pixels(frame) > _red_pixels(plain) + 15
    assert video.frames_written == 7  # frames due at 0, 0.05, ..., 0.30 s (20 fps)
    assert path.is_file()
    assert path.stat().st_size > 1000
    assert path.read_bytes()[4:8] == b"ftyp"  # an MP4 container

    import imageio.v2 as imageio

    reader = imageio.get_reader(str(path), format="FFMPEG")
    frames = [np.asarray(f) for f in reader.iter_data()]
    reader.close()
    assert len(frames) == 7
    assert frames[0].shape == (HEIGHT, WIDTH, 3)


def test_an_exception_removes_the_partial_file(robot: RobotDescription, tmp_path: Path) -> None:
    sim = MujocoSimulation(robot)
    path = tmp_path / "broken.mp4"
    recorder = _renderer_or_skip(sim, path)
    with pytest.raises(RuntimeError, match="boom"), recorder:
        sim.step(np.zeros(len(robot.joint_names)))
        recorder.capture()
        raise RuntimeError("boom")
    assert not path.exists()


def test_unknown_camera_lists_the_cameras(robot: RobotDescription, tmp_path: Path) -> None:
    sim = MujocoSimulation(robot)
    with pytest.raises(UnknownNameError, match=r"unknown camera 'nope'.*track"):
        VideoRecorder(sim, tmp_path / "x.mp4", camera="nope")


@pytest.mark.parametrize("direction_deg", [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0])
def test_side_view_is_across_the_push_from_the_front(direction_deg: float) -> None:
    azimuth = side_view_azimuth_deg(direction_deg)
    # perpendicular to the push (the camera looks along its azimuth) ...
    assert math.cos(math.radians(azimuth - direction_deg)) == pytest.approx(0.0, abs=1e-12)
    # ... from the robot's front half (the camera stands at azimuth + 180°)
    assert math.cos(math.radians(azimuth + 180.0)) >= -1e-12


def _arrow_pixels(
    robot: RobotDescription, direction_deg: float, camera: str | None, path: Path
) -> int:
    """Red pixels the arrow of a 120 N push toward ``direction_deg`` adds to the view."""
    sim = MujocoSimulation(robot, pushes=[Push(120.0, 0.5, direction_deg, start_s=0.0)])
    sim.reset()
    sim.step(np.zeros(len(robot.joint_names)))  # the push is active
    recorder = VideoRecorder(sim, path, width=WIDTH, height=HEIGHT, camera=camera)
    try:
        recorder.open()
    except RenderingUnavailableError as exc:
        pytest.skip(f"offscreen rendering unavailable: {exc}")
    try:
        return _red_pixels(recorder.render()) - _red_pixels(recorder.render(draw_pushes=False))
    finally:
        recorder.close()


@pytest.mark.parametrize("direction_deg", [0.0, 45.0, 90.0, 225.0])
def test_the_push_arrow_is_in_view(
    robot: RobotDescription, direction_deg: float, tmp_path: Path
) -> None:
    """The default view shows the arrow whatever the direction; the robot's fixed camera looked
    straight down the demo's 45° push, the body hiding the arrow."""
    shown = _arrow_pixels(robot, direction_deg, None, tmp_path / "side.mp4")
    assert shown > 40, shown
    if direction_deg == 45.0:
        assert _arrow_pixels(robot, direction_deg, "track", tmp_path / "track.mp4") < shown / 4
