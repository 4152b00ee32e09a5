"""How many kernels a compiled program launches, read from its optimised HLO.

After XLA's fusion each remaining instruction of a computation is one kernel (a fusion, a
library call such as a matrix product or a solve, a sort, a copy), except those that only
name or regroup buffers (parameters, constants, tuples, their elements, bitcasts). A ``while``
runs its condition and body once a trip, ``known_trip_count`` times where XLA knows it (once
where it does not: a lower bound); a ``call`` runs its computation; a ``conditional`` one of
its branches (the largest counted). On a GPU these are the kernels the profiler shows; on a
CPU the same count says how finely the program is cut, so the CPU can show a step's fusion
without a GPU.

`count` gives the kernels of the whole program and of one trip of its main loop: the while of
the entry computation with the most kernels a trip (a closed loop's step, a MOPSO iteration).

Nothing here knows of hexapods.
"""

import functools
import re
from typing import NamedTuple

__all__ = ["Kernels", "count"]

_NO_KERNEL = frozenset(
    {"parameter", "constant", "get-tuple-element", "tuple", "bitcast", "after-all"}
)
_HEADER = re.compile(r"^(ENTRY\s+)?%?([\w.\-]+)\s*\(.*\{\s*$")
_INSTRUCTION = re.compile(r"^\s*(?:ROOT\s+)?%?[\w.\-]+\s*=\s*(.*)$")
_TRIPS = re.compile(r'"known_trip_count":\{"n":"(\d+)"\}')


class Kernels(NamedTuple):
    """Kernels of one run of a compiled program."""

    in_all: int  # the whole program, loops by their trip counts
    a_loop_trip: int | None  # one trip of the main loop (condition and body); None: no loop


def count(hlo_text: str) -> Kernels:
    """The `Kernels` of an optimised HLO module's text (``Compiled.as_text()``)."""
    computations, entry = _computations(hlo_text)

    @functools.cache
    def kernels(name: str) -> int:
        return sum(_instruction_kernels(line, kernels) for line in computations[name])

    trips = [
        _trip_kernels(line, kernels) for line in computations[entry] if _opcode(line) == "while"
    ]
    return Kernels(kernels(entry), max(trips) if trips else None)


def _computations(hlo_text: str) -> tuple[dict[str, list[str]], str]:
    """Each computation's instruction lines by name, and the entry computation's name."""
    computations: dict[str, list[str]] = {}
    entry, lines = None, None
    for line in hlo_text.splitlines():
        if lines is None:
            header = _HEADER.match(line)
            if header:
                lines = computations.setdefault(header[2], [])
                entry = header[2] if header[1] else entry
        elif line.strip() == "}":
            lines = None
        elif _INSTRUCTION.match(line):
            lines.append(line)
    if entry is None:
        raise ValueError("no ENTRY computation in the HLO text")
    return computations, entry


def _opcode(line: str) -> str:
    """The opcode of an instruction line: the name before its operands, after its type (a
    tuple type in balanced parentheses, or one token)."""
    rest = _INSTRUCTION.match(line)[1]
    if rest.startswith("("):
        depth = 0
        for i, char in enumerate(rest):
            depth += {"(": 1, ")": -1}.get(char, 0)
            if depth == 0:
                rest = rest[i + 1 :]
                break
    else:
        rest = rest.split(" ", 1)[1] if " " in rest else ""
    opcode = re.match(r"\s*([\w\-]+)\(", rest)
    return opcode[1] if opcode else ""


def _called(line: str, attribute: str) -> list[str]:
    """The computations an instruction names in ``attribute=%a`` or ``attribute={%a, %b}``."""
    found = re.search(rf"\b{attribute}=(\{{[^}}]*\}}|%?[\w.\-]+)", line)
    return re.findall(r"%?([\w.\-]+)", found[1]) if found else []


def _trip_kernels(line: str, kernels) -> int:
    """Kernels of one trip of a while instruction: its condition and its body."""
    return sum(kernels(name) for name in _called(line, "condition") + _called(line, "body"))


def _instruction_kernels(line: str, kernels) -> int:
    """Kernels one instruction launches (module docstring)."""
    opcode = _opcode(line)
    if opcode in _NO_KERNEL:
        return 0
    if opcode == "while":
        trips = _TRIPS.search(line)
        return (int(trips[1]) if trips else 1) * _trip_kernels(line, kernels)
    if opcode == "call":
        return sum(kernels(name) for name in _called(line, "to_apply"))
    if opcode == "conditional":
        return max((kernels(name) for name in _called(line, "branch_computations")), default=1)
    return 1
