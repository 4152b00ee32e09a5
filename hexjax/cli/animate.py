"""`hexjax animate`: the motion of a plan or simulate run folder, as a GIF or an MP4
(`hexjax.jobs.animate`); `animate_run` also serves `plan --animate` and `simulate --animate`."""

from pathlib import Path

from hexjax.cli.common import console
from hexjax.cli.options import add_parser, debug_option, positive


def add_parsers(sub) -> None:
    help = "Animate the motion of a plan or simulate run folder (GIF or MP4)."
    p = add_parser(sub, "animate", run, help)
    p.add_argument("run_dir", metavar="RUN_DIR", type=Path, help="a plan or simulate run folder")
    p.add_argument(
        "--out",
        default=None,
        type=Path,
        help="FILE.gif or FILE.mp4 (default RUN_DIR/animation.gif)",
    )
    p.add_argument(
        "--fps", type=positive, default=None, help="frames per second (default 25; 50 if short)"
    )
    p.add_argument(
        "--speed", type=positive, default=1.0, help="playback speed (default 1: true speed)"
    )
    p.add_argument(
        "--renderer",
        choices=["auto", "mujoco", "matplotlib"],
        default="auto",
        help="MuJoCo offscreen (EGL or OSMesa) or matplotlib; auto: MuJoCo where it renders",
    )
    debug_option(p)


def run(args) -> int:
    from hexjax.runtime import platforms

    platforms.start()  # a JAX_PLATFORMS that cannot start here: exit 2, before any work
    animate_run(args.run_dir, args.out, args.fps, args.speed, args.renderer)
    return 0


def animate_run(run_dir, out=None, fps=None, speed=1.0, renderer="auto") -> None:
    """Animate the run in `run_dir` (`hexjax.jobs.animate`) and say what was written."""
    from hexjax.jobs import animate

    result = animate.run(run_dir, out, fps=fps, speed=speed, renderer=renderer)
    if result.fallback is not None:
        console.print(f"{result.fallback}; drawn with matplotlib", style="yellow")
    pace = "true speed" if result.speed == 1 else f"{result.speed:.3g}× speed"
    console.print(
        f"wrote {result.path} ({result.frames} frames, {result.fps:.3g} fps, {pace}, "
        f"{result.renderer})"
    )
