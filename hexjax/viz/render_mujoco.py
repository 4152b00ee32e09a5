"""Frames of a `hexjax.viz.animation.Scene` rendered by MuJoCo offscreen from the MJCF model.

MuJoCo picks its OpenGL backend once, from the `MUJOCO_GL` environment variable, when
`mujoco` is first imported: `choose_gl_backend` sets it (EGL where `libEGL` is found, else
OSMesa where `libOSMesa` is) unless it is set already, and must run before that import;
`hexjax animate` and the `--animate` of `plan` and `simulate` call it first thing.

Each frame poses the model kinematically: every hinge at its crank angle, the plate's free
joint at the plate's pose, each rod's ball joint turned so that the rod points from its crank
tip to its platform joint; then `mj_kinematics`. No dynamics runs. On top of the model's
geoms the scene gets the desired plate of a tracking run (translucent green) and the cones of
the spherical joints near their limit (red lines); cranks near the servo's angle limit turn red.
"""

import ctypes.util
import os

import numpy as np

from hexjax.viz.animation import Scene, binding_cone_segments

GL_LIBRARIES = (("egl", "EGL"), ("osmesa", "OSMesa"))  # MUJOCO_GL value, library name
DESIRED_RGBA = (0.2, 0.75, 0.3, 0.35)
BINDING_RGBA = (0.85, 0.1, 0.1, 1.0)


def choose_gl_backend() -> str | None:
    """The OpenGL backend MuJoCo will render offscreen with, set in `MUJOCO_GL` if unset.

    Returns:
      `MUJOCO_GL` as it was set, else "egl" or "osmesa" (whichever library is found first,
      now set), else None (no offscreen OpenGL: render with matplotlib).
    """
    chosen = os.environ.get("MUJOCO_GL")
    if chosen:
        return chosen.lower()
    for backend, library in GL_LIBRARIES:
        if ctypes.util.find_library(library):
            os.environ["MUJOCO_GL"] = backend
            return backend
    return None


class MujocoRenderer:
    """Renders the frames of `scene` from the MJCF text `mjcf` (`hexjax.mjx.mjcf.build`) at
    `width` × `height` pixels, seen from a fixed free camera.

    Raises:
      RuntimeError: (or another error of MuJoCo or OpenGL) where no OpenGL context can be
        made offscreen.
    """

    def __init__(self, mjcf: str, scene: Scene, width: int = 480, height: int = 360):
        import mujoco

        spec = mujoco.MjSpec.from_string(mjcf)
        spec.add_texture(
            name="sky",
            type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
            rgb1=[1.0, 1.0, 1.0],
            rgb2=[0.75, 0.8, 0.85],
            width=64,
            height=64,
        )
        model = spec.compile()
        model.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
        model.vis.global_.offheight = max(height, model.vis.global_.offheight)
        model.vis.headlight.ambient[:] = 0.45
        model.vis.headlight.diffuse[:] = 0.55
        model.vis.quality.offsamples = 0  # no multisampling, no shadows: in software
        self._mujoco, self._model, self._scene = mujoco, model, scene  # OpenGL, 9× faster
        self._data = mujoco.MjData(model)
        self._renderer = mujoco.Renderer(model, height, width)
        self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self.name = f"mujoco ({os.environ.get('MUJOCO_GL', 'default GL')})"

        def address(name: str) -> int:
            return int(model.jnt_qposadr[model.joint(name).id])

        legs = range(1, 7)
        self._crank_qpos = np.array([address(f"crank{i}") for i in legs])
        self._ball_qpos = np.array([address(f"tip{i}") for i in legs])
        self._plate_qpos = address("plate")
        self._rods = np.array([model.body(f"rod{i}").id for i in legs])
        cranks = [model.body(f"crank{i}").id for i in legs]
        self._crank_geoms = [np.flatnonzero(model.geom_bodyid == body) for body in cranks]
        self._crank_rgba = model.geom_rgba.copy()
        plate = model.body("plate").id
        plate_geoms = np.flatnonzero(
            (model.geom_bodyid == plate) & (model.geom_type == mujoco.mjtGeom.mjGEOM_CYLINDER)
        )
        self._plate_size = model.geom_size[plate_geoms[0]].copy()
        self._camera = mujoco.MjvCamera()
        sizes = scene.sizes
        self._camera.lookat[:] = (0.0, 0.0, 0.4 * sizes["home_height"])
        self._camera.distance = 2.7 * max(sizes["base_radius"], sizes["home_height"])
        self._camera.azimuth, self._camera.elevation = 30.0, -22.0

    @property
    def data(self):
        """The `mujoco.MjData` of the last frame drawn (its kinematics only)."""
        return self._data

    def _pose(self, k: int) -> None:
        """Sets the model's joints to the mechanism of frame k, and its kinematics."""
        mujoco, model, data, scene = self._mujoco, self._model, self._data, self._scene
        data.qpos[:] = model.qpos0  # every ball joint at its identity
        data.qpos[self._crank_qpos] = scene.crank_angles[k]
        data.qpos[self._plate_qpos : self._plate_qpos + 3] = scene.plate.position[k]
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, scene.plate.rotation[k].ravel())
        data.qpos[self._plate_qpos + 3 : self._plate_qpos + 7] = quat
        mujoco.mj_kinematics(model, data)
        for i, (rod, address) in enumerate(zip(self._rods, self._ball_qpos, strict=True)):
            frame = data.xmat[rod].reshape(3, 3)  # the rod's frame with its ball at identity
            v = frame.T @ (scene.joints[k, i] - scene.tips[k, i])
            v /= np.linalg.norm(v)
            # The least rotation taking the rod's axis z onto v: (1 + z·v, z × v), normalised.
            turn = np.array([1.0 + v[2], -v[1], v[0], 0.0])
            data.qpos[address : address + 4] = turn / np.linalg.norm(turn)
        mujoco.mj_kinematics(model, data)

    def render(self, k: int) -> np.ndarray:
        """(H, W, 3) uint8 image of frame k."""
        mujoco, scene = self._mujoco, self._scene
        self._pose(k)
        self._model.geom_rgba[:] = self._crank_rgba
        for i in np.flatnonzero(scene.binding_cranks(k)):
            self._model.geom_rgba[self._crank_geoms[i]] = BINDING_RGBA
        self._renderer.update_scene(self._data, self._camera)
        view = self._renderer.scene
        if scene.desired is not None:
            geom = view.geoms[view.ngeom]
            mujoco.mjv_initGeom(
                geom,
                mujoco.mjtGeom.mjGEOM_CYLINDER,
                self._plate_size,
                scene.desired.position[k],
                scene.desired.rotation[k].ravel(),
                np.asarray(DESIRED_RGBA, np.float32),
            )
            view.ngeom += 1
        for start, end in binding_cone_segments(scene, k):
            if view.ngeom >= view.maxgeom:
                break
            geom = view.geoms[view.ngeom]
            mujoco.mjv_initGeom(
                geom,
                mujoco.mjtGeom.mjGEOM_LINE,
                np.zeros(3),
                np.zeros(3),
                np.eye(3).ravel(),
                np.asarray(BINDING_RGBA, np.float32),
            )
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, 2.0, start, end)
            view.ngeom += 1
        return self._renderer.render().copy()

    def project(self, points: np.ndarray) -> np.ndarray:
        """(n, 2) pixel (column, row) of base-frame points (n, 3) m in the last frame drawn.

        A pinhole through the scene's camera, the average of its two eyes: its frustum's
        vertical extent at the near plane, its horizontal one from the image's aspect (as
        `mjr_render` makes them).
        """
        eyes = self._renderer.scene.camera  # mono rendering looks from between the two eyes
        camera = self._mujoco.mjv_averageCamera(eyes[0], eyes[1])
        forward, up = np.asarray(camera.forward), np.asarray(camera.up)
        right = np.cross(forward, up)
        offset = np.asarray(points, float) - np.asarray(camera.pos)
        depth = offset @ forward
        x, y = (offset @ right) / depth, (offset @ up) / depth  # at unit distance
        near = camera.frustum_near
        bottom, top = camera.frustum_bottom / near, camera.frustum_top / near
        height, width = self._renderer.height, self._renderer.width
        half_width = (top - bottom) / 2 * width / height
        center = camera.frustum_center / near
        column = (x - center + half_width) / (2 * half_width) * width
        row = (top - y) / (top - bottom) * height
        return np.stack([column, row], axis=1)

    def close(self) -> None:
        """Frees the OpenGL context."""
        self._renderer.close()
