"""Frames of a `hexjax.viz.animation.Scene` drawn by matplotlib's 3-D axes: no system dependency.

The base disc, six cranks (grey; red within `animation.BINDING` of the servo's angle limit),
six rods (orange), the plate (blue), the desired plate of a tracking run (translucent green),
and the cone of each spherical joint near its limit (red wireframe).
"""

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d import proj3d
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from hexjax.viz.animation import Scene, binding_cone_segments, plate_outline

PLATE_RGB = (0.2, 0.5, 0.8)
DESIRED_RGBA = (0.2, 0.75, 0.3, 0.35)
CRANK_RGB, BINDING_RGB, ROD_RGB = (0.45, 0.45, 0.5), (0.85, 0.1, 0.1), (0.8, 0.5, 0.2)


class MatplotlibRenderer:
    """Draws the frames of `scene` at `width` × `height` pixels, seen from a fixed viewpoint
    (`elevation`, `azimuth` in degrees, as `Axes3D.view_init` takes them)."""

    name = "matplotlib"

    def __init__(
        self,
        scene: Scene,
        width: int = 480,
        height: int = 360,
        elevation: float = 20.0,
        azimuth: float = -60.0,
    ):
        self._scene = scene
        dpi = 100
        self._figure = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        self._canvas = FigureCanvasAgg(self._figure)
        ax = self._figure.add_axes((0, 0, 1, 1), projection="3d")
        sizes = scene.sizes
        reach = 0.95 * max(sizes["base_radius"], sizes["platform_radius"])
        top = sizes["home_height"] + reach / 2
        ax.set(xlim=(-reach, reach), ylim=(-reach, reach), zlim=(top - 2 * reach, top))
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=elevation, azim=azimuth)
        ax.set_axis_off()
        base = np.linspace(0, 2 * np.pi, 48, endpoint=False)
        rim = 1.2 * sizes["base_radius"] * np.stack([np.cos(base), np.sin(base), 0 * base], 1)
        ax.add_collection3d(Poly3DCollection([rim], facecolor="0.35", alpha=0.6), autolim=False)
        ax.scatter(*scene.shafts.T, color="0.2", s=12)
        self._cranks = [ax.plot([], [], [], lw=4, solid_capstyle="round")[0] for _ in range(6)]
        self._rods = [ax.plot([], [], [], lw=2, color=ROD_RGB)[0] for _ in range(6)]
        self._plate = Poly3DCollection([rim], facecolor=PLATE_RGB, edgecolor="k", lw=0.5)
        ax.add_collection3d(self._plate, autolim=False)
        self._desired = None
        if scene.desired is not None:
            self._desired = Poly3DCollection([rim], facecolor=DESIRED_RGBA, edgecolor="g")
            ax.add_collection3d(self._desired, autolim=False)
        self._cones = Line3DCollection([], colors=[BINDING_RGB], lw=1)
        ax.add_collection3d(self._cones, autolim=False)
        self._axes = ax

    def render(self, k: int) -> np.ndarray:
        """(H, W, 3) uint8 image of frame k."""
        scene = self._scene
        binding = scene.binding_cranks(k)
        for i in range(6):
            shaft, tip, joint = scene.shafts[i], scene.tips[k, i], scene.joints[k, i]
            self._cranks[i].set_data_3d(*np.stack([shaft, tip]).T)
            self._cranks[i].set_color(BINDING_RGB if binding[i] else CRANK_RGB)
            self._rods[i].set_data_3d(*np.stack([tip, joint]).T)
        radius = scene.sizes["platform_radius"]
        self._plate.set_verts([plate_outline(scene.plate, k, radius)])
        if self._desired is not None:
            self._desired.set_verts([plate_outline(scene.desired, k, radius)])
        self._cones.set_segments(binding_cone_segments(scene, k))
        self._canvas.draw()
        return np.asarray(self._canvas.buffer_rgba())[..., :3].copy()

    def project(self, points: np.ndarray) -> np.ndarray:
        """(n, 2) pixel (column, row) of base-frame points (n, 3) m in the last frame drawn."""
        x, y, _ = proj3d.proj_transform(*np.asarray(points, float).T, self._axes.get_proj())
        pixels = self._axes.transData.transform(np.stack([x, y], axis=1))
        height = self._canvas.get_width_height()[1]
        return np.stack([pixels[:, 0], height - pixels[:, 1]], axis=1)

    def close(self) -> None:
        """Frees the figure."""
        self._figure.clear()
