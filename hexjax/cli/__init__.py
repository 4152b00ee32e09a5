"""The `hexjax` command line: parse, run a job, write the run directory. Nothing else.

Exit statuses: 0 done; 2 bad input (one message naming the field, argument or file, no
traceback unless `--debug`); 3 finished, but the plan has no feasible pick or the simulation
diverged (its summary written); 130 interrupted by SIGINT, 143 by SIGTERM (the run directory
says `status: interrupted`, and the command that resumes it is printed).

A module a verb group declares its arguments (``add_parsers``) and calls its job in
`hexjax.jobs`: `workspace`, `export` (``export-mjcf``), `plan`, `simulate`, `tune`, `identify`,
`bench`, `animate`, `sweep` (``gains``, ``plan``). `options` holds the argument types and the
options the verbs share; `common` the console, the exit statuses, the run directory and progress
bars.
"""

import argparse
import contextlib
import io
import itertools
import sys

import jax

from hexjax.cli import animate, bench, export, identify, plan, simulate, sweep, tune, workspace
from hexjax.cli.common import EXIT_BAD_INPUT, EXIT_SIGINT, console
from hexjax.errors import InputError
from hexjax.files.runs import Terminated, read_manifest, resume_command
from hexjax.runtime import platforms
from hexjax.runtime.compilation_cache import cache_compilations

VERB_GROUPS = (workspace, export, plan, simulate, tune, identify, bench, animate, sweep)  # help
RESUMABLE = ("plan", "tune", "sweep-gains", "sweep-plan")  # and `simulate --all`


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hexjax",
        description="Model, plan and control a 6-RSS rotary Stewart platform, in JAX.",
    )
    sub = parser.add_subparsers(dest="verb", required=True)
    for group in VERB_GROUPS:
        group.add_parsers(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `hexjax` console script; returns the exit status (module docstring)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    jax.config.update("jax_enable_x64", True)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:  # argparse printed the usage and the bad argument
        return int(exit_.code or 0)
    if args.verb != "bench":  # a benchmark measures compilation: no cache
        cache_compilations()
    platforms.memory_on_demand()  # before the first transfer to a device
    args.command, args.out_dir = ["hexjax", *argv], None
    if args.verb == "animate" or getattr(args, "animate", False):
        from hexjax.viz.render_mujoco import choose_gl_backend

        choose_gl_backend()  # before anything imports mujoco, which fixes its OpenGL then
    try:
        _check_resumed_options(parser, args, argv)
        return args.func(args)
    except InputError as err:
        if args.debug:
            raise
        # One line, which the terminal wraps: a path in it can be copied whole.
        console.print(str(err), style="red", soft_wrap=True)
        return EXIT_BAD_INPUT
    except (KeyboardInterrupt, Terminated) as err:
        how = "terminated" if isinstance(err, Terminated) else "interrupted"
        console.print(how, style="yellow")
        _print_resume_hint(args)
        return err.exit_status if isinstance(err, Terminated) else EXIT_SIGINT


# What a resume may give besides the run's own options: where the run is, and how to run it.
_RESUME_FREE = {"resume", "out", "force", "debug", "coordinator", "processes", "process_id"}
_RESUME_FREE |= {"coordinator_timeout"}
_RESUME_FREE |= {"command", "out_dir"}  # set by `main`, not by the command line


def _check_resumed_options(parser, args, argv: list[str]) -> None:
    """With ``--resume DIR``, refuse an option whose value differs from the run's recorded
    command: the run continues as it was started (its ``config.yaml``), so such an option
    would be ignored. The recorded options themselves (the printed resume command) pass."""
    resume = getattr(args, "resume", None)
    manifest = read_manifest(resume) if resume is not None else None
    if manifest is None or not manifest.get("command"):
        return  # the verb says there is no run to continue
    verb = list(itertools.takewhile(lambda token: not token.startswith("-"), argv))
    recorded_verb = itertools.takewhile(
        lambda token: not token.startswith("-"), manifest["command"][1:]
    )
    if list(recorded_verb) != verb:
        return  # another command's run: the verb says there is none of its own to continue
    try:
        with contextlib.redirect_stderr(io.StringIO()):  # argparse's usage, if it fails
            recorded = vars(parser.parse_args(list(map(str, manifest["command"][1:]))))
            plain = vars(parser.parse_args([*verb, "--resume", str(resume)]))
    except SystemExit:  # a command this version does not parse: nothing to compare
        return
    changed = [
        "--" + name.replace("_", "-")
        for name, value in vars(args).items()
        if name not in _RESUME_FREE and value not in (plain.get(name), recorded.get(name))
    ]
    if changed:
        raise InputError(
            f"--resume {resume} continues the run as it was started "
            f"({' '.join(map(str, manifest['command']))}); {', '.join(changed)} would change it: "
            "leave them out, or start a new run with --out"
        )


def _print_resume_hint(args) -> None:
    command = resume_command(args.out_dir) if args.out_dir is not None else None
    resumable = args.verb in RESUMABLE or getattr(args, "all", False)
    if command is not None and resumable:
        console.print(f"resume with: {command}", soft_wrap=True)  # one line, to copy
    elif args.out_dir is not None:
        console.print(f"the partial run is in {args.out_dir}")
