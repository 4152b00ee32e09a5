"""The pictures: figures, animations and the static report page. Arrays in, files out.

Figures of workspaces, paths, tracking and fronts (`plots`) and of sweeps: gain maps,
overlaid fronts, fastest times (`sweep_plots`); the mechanism at each frame of a motion,
frame instants, GIF/MP4 (`animation`); its frames rendered by matplotlib (`render_mpl`) or
by MuJoCo offscreen (`render_mujoco`); the static report page (`report_html`). Each module
is imported by name; this package imports none of them: the figures import matplotlib, and
MuJoCo fixes its OpenGL backend when first imported, so `render_mujoco.choose_gl_backend`
must run before it.
"""
