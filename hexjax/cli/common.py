"""What every verb of the command line shares: the console, the exit statuses, the run
directory and the progress bars."""

import os
import sys
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from hexjax.errors import InputError
from hexjax.files import runs

EXIT_BAD_INPUT, EXIT_UNMET, EXIT_SIGINT = 2, 3, 130
# Printed text is printed as it is: no rich markup (an error's "[x, y, z mm, …]" would vanish
# as an unknown tag) and no emoji codes (a grid's "-100:100:9" would print "-100💯9"). Into a
# log or a pipe, 160 columns (rich's 80 cut a bench table's values), unless COLUMNS says.
_WIDTH = None if sys.stdout.isatty() or os.environ.get("COLUMNS") else 160
console = Console(markup=False, emoji=False, width=_WIDTH)


def run_directory(args, out, config, *, seed: int | None, resume: bool = False):
    """`hexjax.files.runs.run_directory` for this command; its folder kept for the resume hint."""
    if out is not None and not str(out).strip():  # Path("") is ".": the working directory
        raise InputError(f"run folder {str(out)!r}: an empty path; name a folder for the run")
    args.out_dir = Path(out) if out is not None else runs.default_run_dir(args.verb)
    return runs.run_directory(
        args.verb,
        args.out_dir,
        config,
        seed=seed,
        argv=args.command,
        force=args.force,
        resume=resume,
    )


def say_base_config(args, case: str | Path) -> None:
    """With ``--config`` given beside a case that names another `base:`, say which is used
    (``--config``'s: it replaces the case's base)."""
    from hexjax.config import case_base
    from hexjax.jobs.simulate import case_path

    path = case_path(case)
    if args.config is None or not path.is_file():  # a missing case: the job says so
        return
    base = case_base(path)
    if base is not None and Path(base).resolve() != Path(args.config).resolve():
        console.print(
            f"--config {args.config} in place of {base}, the base: of case {case}",
            style="yellow",
            soft_wrap=True,
        )


def progress_bar() -> Progress:
    """A rich progress bar with elapsed and remaining time."""
    return Progress(
        TextColumn("{task.description}", style="bold", markup=False),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
    )


def track(bar: Progress, description: str):
    """A `progress(done, total)` callback that drives a task of the bar, added at its first
    call: the bar never shows a task whose total is not yet known."""
    tasks = []

    def progress(done: int, total: int) -> None:
        if not tasks:
            tasks.append(bar.add_task(description, total=total))
        bar.update(tasks[0], completed=done, total=total)

    return progress
