"""The animate job: a plan or simulate run directory in, an animation of its motion out.

The run's `config.yaml` gives the hexapod (and its MJCF model), its `trajectory.csv` the plate's
pose over time (and, for a simulation, the desired pose). The frames are the poses at the
instants of `hexjax.viz.animation.frame_times`, interpolated linearly between the CSV's samples
(1 ms apart), drawn by MuJoCo where it has an OpenGL backend and by matplotlib otherwise, and
written as a GIF or an MP4. An animation written into the run directory joins its
`report.html`.
"""

import os
from pathlib import Path
from typing import NamedTuple

import numpy as np

from hexjax.config import convert, load_config
from hexjax.errors import InputError
from hexjax.files.csv_reader import read_table
from hexjax.files.pose_csv import pose_table
from hexjax.jobs import report_page
from hexjax.mjx import mjcf
from hexjax.viz import animation
from hexjax.viz.render_mpl import MatplotlibRenderer
from hexjax.viz.render_mujoco import MujocoRenderer, choose_gl_backend

ANIMATION = "animation.gif"
RENDERERS = ("auto", "mujoco", "matplotlib")
# What a file can play (a GIF's frame delay: whole centiseconds, 2 cs or more; under 1 fps a
# frame is a slide) and the playback speeds that make a watchable animation.
FPS_RANGE = (1.0, 100.0)
SPEED_RANGE = (0.001, 1000.0)


class Animation(NamedTuple):
    """What `run` wrote: the file, its frame count and rate, the playback speed (1: true
    speed), the renderer's name, and why MuJoCo did not render it (None where it did or
    was not asked)."""

    path: Path
    frames: int
    fps: float
    speed: float
    renderer: str
    fallback: str | None


def read_motion(run_dir: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Times (M,) s, plate poses (M, 6) SI and desired poses (M, 6) (a simulation; else None)
    of a run's `trajectory.csv`.

    Raises:
      InputError: no `trajectory.csv`, or one without the pose columns, cut short or
        otherwise unreadable (file, line and column named).
    """
    path = run_dir / "trajectory.csv"
    if not path.exists():
        raise InputError(f"{run_dir}: no trajectory.csv; animate a plan or a simulate run folder")
    header, rows = read_table(path, "trajectory")
    t, pose = pose_table(path, header, rows)
    desired = pose_table(path, header, rows, suffix="_des")[1] if "x_des" in header else None
    return t, pose, desired


def _at(times: np.ndarray, t: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(n, 6) poses (M, 6) sampled at t (M,), linearly interpolated at times (n,)."""
    return np.stack([np.interp(times, t, column) for column in poses.T], axis=1)


def open_renderer(
    kind: str, mjcf_text: str, scene: animation.Scene, size: tuple[int, int]
) -> tuple[animation.Renderer, str | None]:
    """The renderer of `kind` ("auto", "mujoco", "matplotlib") for `scene`, and why "auto" fell
    back to matplotlib (None where it did not).

    Raises:
      InputError: "mujoco" where MuJoCo cannot render offscreen here.
    """
    if kind == "matplotlib":
        return MatplotlibRenderer(scene, *size), None
    backend = choose_gl_backend()
    why = "no OpenGL for offscreen rendering (install libegl1 or libosmesa6)"
    if backend is not None:
        try:
            return MujocoRenderer(mjcf_text, scene, *size), None
        except Exception as err:  # what fails varies with the GL backend: keep it to show
            why = f"MuJoCo could not render with MUJOCO_GL={backend}: {type(err).__name__}: {err}"
    if kind == "mujoco":
        raise InputError(f"--renderer mujoco: {why}")
    return MatplotlibRenderer(scene, *size), why


def _check_writable(out: Path) -> None:
    """Refuse an animation file whose folder is missing or cannot be written, before rendering.

    Raises:
      InputError: naming the folder.
    """
    folder = out.parent
    if not folder.is_dir():
        raise InputError(
            f"--out {out}: there is no folder {folder}; make it first, or name an existing one"
        )
    if not os.access(folder, os.W_OK | os.X_OK) or (out.exists() and not os.access(out, os.W_OK)):
        raise InputError(f"--out {out}: cannot write into the folder {folder} (permission)")


def run(
    run_dir: str | Path,
    out: str | Path | None = None,
    *,
    fps: float | None = None,
    speed: float = 1.0,
    renderer: str = "auto",
    size: tuple[int, int] = (480, 360),
) -> Animation:
    """Animate the motion of the run in `run_dir`.

    Args:
      run_dir: a plan or simulate run directory (`config.yaml`, `trajectory.csv`).
      out: the ".gif" or ".mp4" to write; default `run_dir/animation.gif`.
      fps: frames per second; default see `hexjax.viz.animation.frame_times`.
      speed: seconds of motion per second of playback (1: true speed).
      renderer: "auto" (MuJoCo where it renders offscreen, else matplotlib), "mujoco" or
        "matplotlib".
      size: (width, height) of the frames, pixels.

    Raises:
      InputError: a folder that is no such run, a bad `out` (its suffix, or a folder that is
        missing or not writable: before any frame is rendered), `fps`, `speed` or `renderer`.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():  # else the default --out, inside it, is "a missing folder"
        raise InputError(f"{run_dir}: no such folder; animate a plan or a simulate run folder")
    out = run_dir / ANIMATION if out is None else Path(out)
    suffix = animation.check_format(out)
    _check_writable(out)
    if renderer not in RENDERERS:
        raise InputError(f"--renderer {renderer}: expected one of {', '.join(RENDERERS)}")
    for name, value, (lo, hi) in (("--fps", fps, FPS_RANGE), ("--speed", speed, SPEED_RANGE)):
        if value is not None and not lo <= value <= hi:
            raise InputError(f"{name} {value:g}: expected a number from {lo:g} to {hi:g}")
    if not (run_dir / "config.yaml").exists():
        raise InputError(f"{run_dir}: no config.yaml; animate a plan or a simulate run folder")
    config = load_config(run_dir / "config.yaml")
    t, pose, desired = read_motion(run_dir)
    timing = animation.frame_times(float(t[0]), float(t[-1]), suffix, fps, speed)
    scene = animation.scene(
        convert.geometry(config),
        convert.pose_limits(config),
        timing.times,
        _at(timing.times, t, pose),
        None if desired is None else _at(timing.times, t, desired),
    )
    text = mjcf.build(convert.model(config), config.servo.torque_limit)
    drawer, fallback = open_renderer(renderer, text, scene, size)
    try:
        count = animation.write(animation.frames(drawer, scene, timing.speed), out, timing.fps)
    finally:
        drawer.close()
    if out.resolve().parent == run_dir.resolve() and (run_dir / "summary.json").exists():
        report_page.write(run_dir)
    return Animation(out, count, timing.fps, timing.speed, drawer.name, fallback)
