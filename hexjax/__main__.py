"""The `hexjax` command (and `python -m hexjax`): the command line, with Ctrl-C heard from its
first moment.

Importing the command line takes seconds (JAX, its jobs). A Ctrl-C then ends the process at
once, status 130 and one line: nothing is written yet, and a `KeyboardInterrupt` raised
inside an import would leave modules half made (and print their tracebacks) or be lost in a
garbage-collector callback. A Ctrl-C during a run is the command line's own
(`hexjax.cli.main`: the run folder says `status: interrupted`, the resume is printed); one
before or after it ends the process with the same status and line.
"""

import os
import signal
import sys

EXIT_SIGINT = 130  # as `hexjax.cli.common.EXIT_SIGINT`, which this module cannot import yet


def _exit_interrupted(signum, frame) -> None:
    os.write(sys.stderr.fileno(), b"interrupted\n")
    os._exit(EXIT_SIGINT)


def main() -> int:
    """Entry point of the `hexjax` console script; returns the exit status."""
    previous = signal.getsignal(signal.SIGINT)
    if previous is signal.default_int_handler:  # not where Ctrl-C is ignored (a background job)
        signal.signal(signal.SIGINT, _exit_interrupted)
    try:
        from hexjax.cli import main as run_command_line
    finally:
        if previous is signal.default_int_handler:
            signal.signal(signal.SIGINT, previous)
    try:
        return run_command_line()
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_SIGINT


if __name__ == "__main__":
    sys.exit(main())
