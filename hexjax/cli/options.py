"""The argument types of the command line and the options its verbs share, each declared once."""

import argparse
import math
from collections.abc import Callable
from pathlib import Path

from hexjax.config import DEFAULT_CONFIG
from hexjax.errors import InputError, quoted

RUN_DIR = "runs/<verb>-<time>"  # a verb's default run directory, as its help shows it


def _checked(convert: Callable[[str], float], allowed: Callable, expected: str) -> Callable:
    """An argument type: ``convert(text)`` if that parses and is ``allowed``, else argparse's
    error ``'TEXT': expected EXPECTED``."""

    def parse(text: str):
        try:
            value = convert(text)
        except ValueError:
            value = None
        if value is None or not allowed(value):
            raise argparse.ArgumentTypeError(f"{quoted(text)}: expected {expected}")
        return value

    return parse


SEED_END = 2**63  # a PRNG seed is an int64 (jax.random.PRNGKey): 0 … 2**63 − 1 here

count = _checked(int, lambda v: v >= 1, "a whole number >= 1")  # an argument's count
seed = _checked(int, lambda v: 0 <= v < SEED_END, f"a whole number from 0 to {SEED_END - 1}")
positive = _checked(float, lambda v: math.isfinite(v) and v > 0, "a number > 0")  # a rate


def check_seeds(first: int, count: int, what: str) -> None:
    """Refuse seeds ``first … first + count − 1`` (``what`` uses them) past the PRNG's range,
    before any is used.

    Raises:
      InputError: naming the last seed and the largest ``--seed`` that fits.
    """
    if first + count > SEED_END:
        raise InputError(
            f"--seed {first}: {what} use the seeds {first} … {first + count - 1}, past "
            f"{SEED_END - 1}, the largest the PRNG takes; give --seed {SEED_END - count} or less"
        )


def pose_mm_deg(text: str) -> list[float]:
    """Six comma-separated numbers: x, y, z mm and roll, pitch, yaw deg."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 6 or not all(map(math.isfinite, values)):
        raise argparse.ArgumentTypeError(
            f"{quoted(text)}: expected six finite numbers x,y,z,roll,pitch,yaw (mm, deg)"
        )
    return values


def add_parser(sub, name: str, run: Callable, help: str, **kwargs) -> argparse.ArgumentParser:
    """A subcommand ``name`` of ``sub`` that calls ``run(args)``; ``help`` is its description."""
    p = sub.add_parser(name, help=help, description=help, **kwargs)
    p.set_defaults(func=run)
    return p


def add_verb(sub, name: str, run: Callable, help: str) -> argparse.ArgumentParser:
    """`add_parser` of a verb that writes a run directory: its `run_options` first."""
    p = add_parser(sub, name, run, help)
    run_options(p, RUN_DIR)
    return p


def run_options(p: argparse.ArgumentParser, default_out: str) -> None:
    """The options of every command that writes a run directory."""
    p.add_argument(
        "--config",
        default=None,
        help=f"YAML config (default {DEFAULT_CONFIG}, or a --case's own base:)",
    )
    p.add_argument("--out", default=None, help=f"run directory (default {default_out})")
    p.add_argument("--seed", type=seed, default=0, help="PRNG seed (default %(default)s)")
    p.add_argument("--force", action="store_true", help="write over a finished run in --out")
    debug_option(p)


def config_file(args) -> str | Path:
    """The config file a command runs on: ``--config``'s, or `DEFAULT_CONFIG`."""
    return DEFAULT_CONFIG if args.config is None else args.config


def debug_option(p: argparse.ArgumentParser) -> None:
    """``--debug``: tracebacks of errors instead of their one-line message."""
    p.add_argument("--debug", action="store_true", help="show tracebacks of errors")


def resume_option(p: argparse.ArgumentParser, help: str) -> None:
    """``--resume DIR``: continue (``help`` says how) the run in DIR."""
    p.add_argument("--resume", default=None, metavar="DIR", help=help)


def case_option(p) -> None:
    """``--case``: a closed-loop case by name, or a case file (``p`` a parser or a group)."""
    p.add_argument("--case", default=None, help="case name in configs/cases/, or a case file")


def planner_options(p: argparse.ArgumentParser) -> None:
    """The planner's swarm size, iterations and search float type, the config's by default."""
    p.add_argument("--particles", type=count, default=None, help="swarm size (default: config)")
    p.add_argument("--iterations", type=count, default=None, help="iterations (default: config)")
    p.add_argument(
        "--dtype",
        choices=["float64", "float32"],
        default=None,
        help="the swarm's float type; the front is checked, polished and picked in float64 "
        "(default: config, planner.search_dtype)",
    )
