"""Animations: frame instants, the mechanism per frame, both renderers' frames against the
trajectory (the plate's pixels where its pose projects), and `hexjax animate`."""

import ctypes.util
import os

import jax
import numpy as np
import pytest
from numpy.testing import assert_allclose
from PIL import Image

from hexjax import cli
from hexjax.config import convert
from hexjax.jobs import animate
from hexjax.mechanism.kinematics import (
    angle_between,
    crank_tips,
    inverse_kinematics,
    platform_joints,
)
from hexjax.mjx import mjcf
from hexjax.viz import animation, render_mujoco
from hexjax.viz.render_mpl import MatplotlibRenderer
from tests.animation_runs import (
    DESIRED_OFFSET,
    DURATION,
    motion,
    write_plan_run,
    write_simulate_run,
)
from tests.helpers import default_config, printed

POSITION_ATOL = 1e-9  # m: the scene's and MuJoCo's joints against the kinematics
ANGLE_ATOL = 1e-9  # rad
PIXEL_ATOL = 6.0  # px: plate pixels' centroid against the projected plate centre (480 × 360)


@pytest.fixture(scope="module")
def parts():
    config = default_config()
    return convert.geometry(config), convert.pose_limits(config), convert.model(config)


@pytest.fixture(scope="module")
def ends(parts):
    """The scene at both ends of the synthetic motion, with a desired plate."""
    geom, limits, _ = parts
    t, pose = motion()
    idx = [0, -1]
    return animation.scene(geom, limits, t[idx], pose[idx], pose[idx] + DESIRED_OFFSET)


def test_frame_times_true_speed_and_at_least_thirty():
    long = animation.frame_times(0.0, 2.0, ".gif")
    assert long.speed == 1 and long.fps == animation.DEFAULT_FPS
    assert_allclose(np.diff(long.times), 1 / long.fps, err_msg="frames 1/fps of motion apart")
    assert long.times[-1] == 2.0 and long.times.size == 51
    short = animation.frame_times(0.0, DURATION, ".gif")
    assert short.speed == 1 and short.fps == animation.FAST_FPS, "a short motion: faster rate"
    assert short.times.size >= animation.MIN_FRAMES and short.times[-1] == DURATION
    slow = animation.frame_times(0.0, 0.3, ".gif", fps=25)
    assert slow.times.size == animation.MIN_FRAMES
    playback = (slow.times.size - 1) / slow.fps
    assert_allclose(slow.speed, 0.3 / playback, err_msg="slowed so that 30 frames span it")
    assert animation.frame_times(0.0, 2.0, ".gif", fps=30).fps == 100 / 3, "GIF delays: cs"
    assert animation.frame_times(0.0, 2.0, ".mp4", fps=30).fps == 30
    double = animation.frame_times(0.0, 4.0, ".mp4", fps=25, speed=2.0)
    assert_allclose(np.diff(double.times), 2 / 25)


def test_scene_is_the_mechanism_of_each_pose(parts, ends):
    geom, limits, _ = parts
    _, pose = motion()
    pose = pose[[0, -1]]

    @jax.jit
    @jax.vmap
    def mechanism(p):
        q = inverse_kinematics(geom, p)
        return q, crank_tips(geom, q), platform_joints(geom, p)

    q, tips, joints = mechanism(pose)
    assert_allclose(ends.crank_angles, q, atol=ANGLE_ATOL)
    assert_allclose(ends.tips, tips, atol=POSITION_ATOL)
    assert_allclose(ends.joints, joints, atol=POSITION_ATOL)
    assert_allclose(ends.plate.position[:, 2] - float(geom.home_height), pose[:, 2], atol=1e-12)
    rods = (ends.joints - ends.tips) / float(geom.rod_length)
    # Each cone's axis is where its joint's deflection is measured from.
    deflection = ends.cone_use * ends.cone_limit
    assert_allclose(angle_between(rods, ends.cone_axes[:, :, 0]), deflection[..., 0], atol=1e-9)
    assert_allclose(angle_between(-rods, ends.cone_axes[:, :, 1]), deflection[..., 1], atol=1e-9)
    assert_allclose(ends.angle_use, np.abs(q) / float(limits.angle_limit))
    assert not ends.binding_cones(0).any() and ends.binding_cones(1).any(), "binds at the end"


def plate_pixels(image: np.ndarray) -> np.ndarray:
    """(n, 2) column, row of the plate's blue pixels."""
    r, g, b = (image[..., i].astype(int) for i in range(3))
    rows, columns = np.nonzero((b > r + 60) & (b > g + 20))
    return np.stack([columns, rows], axis=1)


def red_pixels(image: np.ndarray) -> int:
    r, g, b = (image[..., i].astype(int) for i in range(3))
    return int(np.sum((r > 150) & (g < 90) & (b < 90)))


def check_frames(renderer, scene):
    """Each end's frame: not blank, the plate's pixels where its centre projects (and far from
    where the other end's projects), red where a limit binds."""
    images, centres = [], []
    for k in range(2):
        image = renderer.render(k)
        images.append(image)
        assert image.shape == (360, 480, 3) and image.dtype == np.uint8
        assert image.std() > 20 and len(np.unique(image.reshape(-1, 3), axis=0)) > 50, "blank"
        centres.append(renderer.project(scene.plate.position[k : k + 1])[0])
        found = plate_pixels(image)
        assert len(found) > 2000, f"frame {k}: {len(found)} plate pixels"
        offset = np.linalg.norm(found.mean(axis=0) - centres[k])
        assert offset < PIXEL_ATOL, f"frame {k}: plate centroid {offset:.1f} px from its pose"
    apart = np.linalg.norm(centres[1] - centres[0])
    assert apart > 4 * PIXEL_ATOL, f"the ends project only {apart:.1f} px apart"
    assert red_pixels(images[0]) < 20 and red_pixels(images[1]) > 200, "binding cones in red"
    return images


def test_matplotlib_frames_match_the_trajectory(ends):
    renderer = MatplotlibRenderer(ends)
    check_frames(renderer, ends)
    renderer.close()


@pytest.fixture(scope="module")
def mujoco_renderer(parts, ends):
    backend = render_mujoco.choose_gl_backend()  # conftest sets it before mujoco's import
    if backend is None:
        pytest.skip("no libEGL or libOSMesa here (.ci/run installs libosmesa6)")
    renderer = render_mujoco.MujocoRenderer(mjcf.build(parts[2], 8.4), ends)
    yield renderer
    renderer.close()


def test_mujoco_frames_match_the_trajectory(mujoco_renderer, ends, parts):
    check_frames(mujoco_renderer, ends)
    data, geom = mujoco_renderer.data, parts[0]
    for k in range(2):
        mujoco_renderer.render(k)
        joints = np.array([data.geom(f"platform_joint{i}").xpos for i in range(1, 7)])
        assert_allclose(joints, ends.joints[k], atol=1e-7, err_msg="MJCF platform joints")
        tips = np.array([data.body(f"rod{i}").xpos for i in range(1, 7)])
        assert_allclose(tips, ends.tips[k], atol=1e-7, err_msg="MJCF crank tips")
        rod_ends = tips + float(geom.rod_length) * np.array(
            [data.body(f"rod{i}").xmat.reshape(3, 3)[:, 2] for i in range(1, 7)]
        )
        assert_allclose(rod_ends, ends.joints[k], atol=1e-7, err_msg="loops closed")


def test_choose_gl_backend(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "OSMesa")
    assert render_mujoco.choose_gl_backend() == "osmesa", "a set MUJOCO_GL is kept"
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)
    assert render_mujoco.choose_gl_backend() is None
    assert "MUJOCO_GL" not in os.environ


def test_animate_command_writes_a_true_speed_gif_and_the_report(tmp_path):
    run = write_simulate_run(tmp_path / "run")
    assert cli.main(["animate", str(run)]) == 0
    gif = Image.open(run / "animation.gif")
    assert gif.n_frames >= animation.MIN_FRAMES
    delays = []
    for k in range(gif.n_frames):
        gif.seek(k)
        delays.append(gif.info["duration"])
    played = sum(delays[:-1]) / 1e3  # the last frame is the end pose held
    assert_allclose(played, DURATION, rtol=0.03, err_msg="true speed")
    assert 'src="animation.gif"' in (run / "report.html").read_text()


def test_animate_mp4_with_matplotlib(tmp_path):
    av = pytest.importorskip("av", reason="MP4s need PyAV (pip install av)")
    run = write_plan_run(tmp_path / "run")
    out = tmp_path / "motion.mp4"
    result = animate.run(run, out, renderer="matplotlib", size=(160, 120), fps=40)
    assert result.renderer == "matplotlib" and result.fallback is None
    with av.open(str(out)) as video:
        stream = video.streams.video[0]
        count = sum(1 for _ in video.decode(stream))
        assert (stream.codec_context.width, stream.codec_context.height) == (160, 120)
        assert float(stream.average_rate) == pytest.approx(40)
    assert count == result.frames >= animation.MIN_FRAMES
    assert not (run / "report.html").exists(), "an animation outside the folder: no report"


@pytest.mark.parametrize(
    "args",
    [
        ["--out", "motion.avi"],
        ["--speed", "0"],
        ["--fps", "nan"],
        ["--renderer", "povray"],
    ],
)
def test_animate_bad_arguments(tmp_path, args):
    run = write_plan_run(tmp_path / "run")
    assert cli.main(["animate", str(run), *args]) == 2


def test_animate_needs_a_run_folder(tmp_path, capsys):
    assert cli.main(["animate", str(tmp_path)]) == 2
    assert "animate a plan or a simulate run folder" in printed(capsys)
