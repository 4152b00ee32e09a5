"""Animations of the hexapod along a motion: frame instants, the mechanism, captions, files.

`frame_times` picks the instants of the frames (true speed, unless that leaves fewer than
`MIN_FRAMES`); `scene` computes the mechanism at those instants (numpy, base frame, m) with
how close each crank and each spherical joint is to its limit; a `Renderer` draws one frame of
a `Scene` as an RGB image (`hexjax.viz.render_mujoco` from the MJCF model where MuJoCo has an
OpenGL backend, `hexjax.viz.render_mpl` with matplotlib otherwise); `caption` writes the time on
it and `write` saves the frames as a GIF (Pillow) or an MP4 (PyAV).
"""

import math
from collections.abc import Iterable, Iterator
from fractions import Fraction
from pathlib import Path
from typing import NamedTuple, Protocol

import jax
import jax.numpy as jnp
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from hexjax.errors import InputError
from hexjax.mechanism.geometry import Geometry, base_joints, crank_axes
from hexjax.mechanism.kinematics import angle_between, legs, platform_position, rod_in_joint_frames
from hexjax.mechanism.rotations import matvec
from hexjax.mechanism.workspace import PoseLimits
from hexjax.runtime.limits import check_count

MIN_FRAMES = 30
MAX_FRAMES = 10_000  # 6.7 min at 25 fps; checked before any frame is computed
DEFAULT_FPS, FAST_FPS = 25.0, 50.0  # the default, and the default of short motions
# A crank or a joint is drawn as binding from this fraction of its limit on.
BINDING = 0.9
FORMATS = (".gif", ".mp4")


class Timing(NamedTuple):
    """The frames of an animation: instants (n,) s, frames per second of the file, and the
    playback speed (1: true speed)."""

    times: np.ndarray
    fps: float
    speed: float


def playable_fps(fps: float, suffix: str) -> float:
    """The nearest rate a file of type `suffix` plays: a GIF's frame delay is whole
    centiseconds (and browsers slow down delays under 2 cs)."""
    return 100.0 / max(2, round(100.0 / fps)) if suffix == ".gif" else float(fps)


def frame_times(
    start: float, end: float, suffix: str, fps: float | None = None, speed: float = 1.0
) -> Timing:
    """Instants of the frames of a motion over `[start, end]` s played at `speed`.

    Frames are `speed / fps` s of motion apart, the last one at `end`. Where that gives fewer
    than `MIN_FRAMES` frames, the default rate goes up to `FAST_FPS`, and if still short (or
    `fps` was given) the playback slows down so that `MIN_FRAMES` frames span the motion.

    Args:
      start, end: the motion's first and last instants, s.
      suffix: the file type, ".gif" or ".mp4" (see `playable_fps`).
      fps: frames per second of the file; None: `DEFAULT_FPS` (or `FAST_FPS`, see above).
      speed: seconds of motion per second of playback.

    Raises:
      InputError: more than `MAX_FRAMES` frames (named, with how to make fewer).
    """
    duration = max(end - start, 0.0)
    rates = [DEFAULT_FPS, FAST_FPS] if fps is None else [fps]
    for rate in rates:
        rate = playable_fps(rate, suffix)
        count = math.floor(round(duration * rate / speed, 9)) + 1
        check_count(
            count,
            MAX_FRAMES,
            f"a {duration:g} s motion at --speed {speed:g} and {rate:g} fps: frames",
            "a higher --speed or a lower --fps",
        )
        if count >= MIN_FRAMES:
            times = start + np.arange(count) * speed / rate
            return Timing(np.append(times, end) if times[-1] < end else times, rate, speed)
    slower = duration * rate / (MIN_FRAMES - 1) if duration > 0 else speed
    return Timing(np.linspace(start, end, MIN_FRAMES), rate, slower)


class Placement(NamedTuple):
    """Where the plate is at N frames: its origin (N, 3) m and rotation (N, 3, 3), base frame."""

    position: np.ndarray
    rotation: np.ndarray


class Scene(NamedTuple):
    """The mechanism at N frames, numpy, base frame, m.

    Attributes:
      t: (N,) instants, s.
      plate: the plate's `Placement`.
      desired: the desired plate's `Placement` (a tracking run), or None (a plan).
      shafts: (6, 3) servo shaft centres A_i.
      tips: (N, 6, 3) crank tips D_i.
      joints: (N, 6, 3) platform joints B_i.
      crank_angles: (N, 6) λ_i, rad.
      angle_use: (N, 6) |λ_i| / λ_max.
      cone_axes: (N, 6, 2, 3) unit axes of the spherical joints' cones, each pointing into
        its cone along the rod at home: [:, :, 0] at the crank tip (towards the plate),
        [:, :, 1] at the plate (towards the crank).
      cone_use: (N, 6, 2) each joint's deflection over its cone limit.
      cone_limit: (2,) the cone half-angles, rad: crank-tip joints, platform joints.
      sizes: base radius, platform radius, crank length, rod length, home height, m.
    """

    t: np.ndarray
    plate: Placement
    desired: Placement | None
    shafts: np.ndarray
    tips: np.ndarray
    joints: np.ndarray
    crank_angles: np.ndarray
    angle_use: np.ndarray
    cone_axes: np.ndarray
    cone_use: np.ndarray
    cone_limit: np.ndarray
    sizes: dict[str, float]

    def binding_cranks(self, k: int) -> np.ndarray:
        """(6,) bool: cranks within `BINDING` of the servo's angle limit at frame k."""
        return self.angle_use[k] >= BINDING

    def binding_cones(self, k: int) -> np.ndarray:
        """(6, 2) bool: spherical joints within `BINDING` of their cone at frame k."""
        return self.cone_use[k] >= BINDING


@jax.jit
def _mechanism(geom: Geometry, pose: jax.Array) -> dict[str, jax.Array]:
    """The mechanism at one pose (6,): the fields of a `Scene` frame (see there), and each
    joint's deflection (6, 2) rad. One compiled program for every frame and every motion."""
    state = legs(geom, pose)  # vectors (3, 6): no sample axis
    crank_home, plate_home = rod_in_joint_frames(geom, legs(geom, jnp.zeros_like(pose)))
    crank_now, plate_now = rod_in_joint_frames(geom, state)
    frame = jnp.stack([state.crank_arm, crank_axes(geom).T, state.crank_normal])  # (3, 3, 6)
    tip_axis = jnp.einsum("al,acl->cl", crank_home, frame)  # home rod, in today's crank frame
    plate_axis = -matvec(state.rotation, plate_home)
    position = platform_position(geom, pose)
    return {
        "position": position,
        "rotation": state.rotation[:, :, 0],
        "tips": (base_joints(geom).T + geom.crank_length * state.crank_arm).T,
        "joints": (position[:, None] + state.arms).T,
        "crank_angles": state.crank_angles,
        "cone_axes": jnp.stack([tip_axis.T, plate_axis.T], axis=1),
        "deflection": jnp.stack(
            [angle_between(crank_now, crank_home, 0), angle_between(plate_now, plate_home, 0)],
            axis=-1,
        ),
    }


def _mechanisms(geom: Geometry, poses: np.ndarray) -> dict[str, np.ndarray]:
    """`_mechanism` of each pose (N, 6), stacked (a loop: one compilation for any N)."""
    frames = [_mechanism(geom, jnp.asarray(pose)) for pose in poses]
    return jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *frames)


def scene(
    geom: Geometry,
    limits: PoseLimits,
    t: np.ndarray,
    pose: np.ndarray,
    desired: np.ndarray | None = None,
) -> Scene:
    """The mechanism at poses (N, 6) (SI) at instants t (N,) s; desired poses (N, 6) or None.

    The cone of each spherical joint is its housing's, mounted along the rod at home, as
    `hexjax.mechanism.kinematics.joint_cone_angles` has it.
    """
    now = _mechanisms(geom, np.asarray(pose, float))
    if desired is not None:
        wanted = _mechanisms(geom, np.asarray(desired, float))
        desired = Placement(wanted["position"], wanted["rotation"])
    cone_limit = np.asarray(limits.cone_limit, float)
    return Scene(
        t=np.asarray(t, float),
        plate=Placement(now["position"], now["rotation"]),
        desired=desired,
        shafts=np.asarray(base_joints(geom)),
        tips=now["tips"],
        joints=now["joints"],
        crank_angles=now["crank_angles"],
        angle_use=np.abs(now["crank_angles"]) / float(limits.angle_limit),
        cone_axes=now["cone_axes"],
        cone_use=now["deflection"] / cone_limit,
        cone_limit=cone_limit,
        sizes={
            name: float(getattr(geom, name))
            for name in ("base_radius", "platform_radius", "crank_length", "rod_length")
        }
        | {"home_height": float(geom.home_height)},
    )


def plate_outline(placement: Placement, k: int, radius: float, n: int = 48) -> np.ndarray:
    """(n, 3) points of the plate's rim (a circle of `radius` m) at frame k, base frame."""
    angle = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    rim = radius * np.stack([np.cos(angle), np.sin(angle), np.zeros(n)])
    return placement.position[k] + (placement.rotation[k] @ rim).T


def cone_lines(
    apex: np.ndarray, axis: np.ndarray, half_angle: float, length: float, n: int = 12
) -> tuple[np.ndarray, np.ndarray]:
    """A wireframe cone: (n, 2, 3) segments from `apex` (3,) m along the cone of unit `axis`
    (3,) and `half_angle` rad, and the (n, 2, 3) segments of its rim, `length` m out."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    angle = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ring = apex + length * (
        np.cos(half_angle) * axis
        + np.sin(half_angle) * (np.cos(angle)[:, None] * u + np.sin(angle)[:, None] * v)
    )
    spokes = np.stack([np.broadcast_to(apex, ring.shape), ring], axis=1)
    rim = np.stack([ring, np.roll(ring, -1, axis=0)], axis=1)
    return spokes, rim


def binding_cone_segments(scene: Scene, k: int) -> np.ndarray:
    """(m, 2, 3) wireframe segments of the cones of the joints near their limit at frame k
    (`Scene.binding_cones`), each a quarter of the rod long."""
    segments = [np.zeros((0, 2, 3))]
    length = 0.25 * scene.sizes["rod_length"]
    for i, side in zip(*np.nonzero(scene.binding_cones(k)), strict=True):
        apex = (scene.tips if side == 0 else scene.joints)[k, i]
        segments += cone_lines(apex, scene.cone_axes[k, i, side], scene.cone_limit[side], length)
    return np.concatenate(segments)


class Renderer(Protocol):
    """Draws frames of a `Scene` (`hexjax.viz.render_mujoco`, `hexjax.viz.render_mpl`)."""

    name: str  # what renders, e.g. "mujoco (egl)", "matplotlib"

    def render(self, k: int) -> np.ndarray:
        """(H, W, 3) uint8 image of frame k."""
        ...

    def project(self, points: np.ndarray) -> np.ndarray:
        """(n, 2) pixel (column, row) of base-frame points (n, 3) m in the last frame drawn."""
        ...

    def close(self) -> None:
        """Frees what the renderer holds."""
        ...


def caption_text(scene: Scene, k: int, speed: float) -> str:
    """`t = … s`, the playback speed where not 1×, and the plate's position error (mm) from
    the desired plate where there is one."""
    text = f"t = {scene.t[k]:.2f} s" + ("" if speed == 1 else f"  ({speed:.2g}x speed)")
    if scene.desired is not None:
        error = np.linalg.norm(scene.plate.position[k] - scene.desired.position[k]) * 1e3
        text += f"  |plate - desired| = {error:.3g} mm (desired: green)"
    binding = scene.binding_cranks(k).any() or scene.binding_cones(k).any()
    return text + ("  limit near: red" if binding else "")


def caption(image: np.ndarray, text: str) -> np.ndarray:
    """`image` (H, W, 3) uint8 with `text` on a band along its top."""
    picture = Image.fromarray(image)
    draw = ImageDraw.Draw(picture)
    font = ImageFont.load_default(size=max(10, image.shape[0] // 28))
    draw.rectangle([0, 0, image.shape[1], font.size + 8], fill=(255, 255, 255))
    draw.text((6, 4), text, fill=(0, 0, 0), font=font)
    return np.asarray(picture)


def frames(renderer: Renderer, scene: Scene, speed: float) -> Iterator[np.ndarray]:
    """The captioned frames of every instant of `scene`."""
    for k in range(len(scene.t)):
        yield caption(renderer.render(k), caption_text(scene, k, speed))


def check_format(path: str | Path) -> str:
    """The suffix of an animation file, ".gif" or ".mp4".

    Raises:
      InputError: any other suffix (named), or ".mp4" without PyAV installed.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise InputError(f"--out {path}: an animation is a .gif or an .mp4 file")
    if suffix == ".mp4":
        try:
            import av  # noqa: F401
        except ImportError:
            raise InputError(f"--out {path}: an MP4 needs PyAV (pip install av)") from None
    return suffix


def write(images: Iterable[np.ndarray], path: str | Path, fps: float) -> int:
    """Write RGB frames (H, W, 3) uint8 as a looping GIF or an H.264 MP4; returns the count.

    Args:
      images: the frames, all of one size (an MP4 crops them to even sizes).
      path: ".gif" or ".mp4" file.
      fps: frames per second (a GIF's, rounded as `playable_fps` does).
    """
    path = Path(path)
    if check_format(path) == ".gif":
        pictures = [Image.fromarray(image).quantize(colors=255) for image in images]
        delay_ms = 1000.0 / playable_fps(fps, ".gif")
        pictures[0].save(path, save_all=True, append_images=pictures[1:], duration=delay_ms, loop=0)
        return len(pictures)
    import av

    count = 0
    with av.open(str(path), "w") as container:
        stream = None
        for image in images:
            image = image[: image.shape[0] // 2 * 2, : image.shape[1] // 2 * 2]
            if stream is None:
                stream = container.add_stream("h264", rate=Fraction(fps).limit_denominator(1001))
                codec = stream.codec_context
                codec.height, codec.width = image.shape[:2]
                codec.pix_fmt = "yuv420p"
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")
            container.mux(stream.encode(frame))
            count += 1
        container.mux(stream.encode())
    return count
