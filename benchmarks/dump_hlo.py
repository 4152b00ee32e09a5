"""The optimised HLO of `hexjax bench simulate`'s rollouts program, for reading its kernels.

    PYTHONPATH=. python benchmarks/dump_hlo.py OUT.txt [--batch B] [--loop lanes|vmap]
        [--duration S]

Writes ``Compiled.as_text()`` of the config's closed loops (`hexjax.jobs.bench._rollouts`)
and prints the kernels of a loop trip (`hexjax.runtime.hlo_kernels`) and the opcodes of the
loop body's instructions, most common first.
"""

import argparse
import collections
import re

import jax

jax.config.update("jax_enable_x64", True)

from hexjax.config import load_config, with_overlay  # noqa: E402
from hexjax.jobs import bench  # noqa: E402
from hexjax.runtime import hlo_kernels  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("--config", default="configs/thesis.yaml")
    parser.add_argument("--batch", type=int, default=4096)
    parser.add_argument("--loop", choices=["lanes", "vmap"], default="lanes")
    parser.add_argument("--duration", type=float, default=1.0, help="s")
    args = parser.parse_args()
    config = with_overlay(load_config(args.config), {"simulation": {"duration_s": args.duration}})
    fn, params, desired = bench._rollouts(config, args.batch, "analytic", args.loop)
    text = jax.jit(fn).lower(params, desired).compile().as_text()
    with open(args.out, "w") as file:
        file.write(text)
    print("kernels", hlo_kernels.count(text))
    blocks = re.split(r"\n(?=\S)", text)
    unfused = [b for b in blocks if not re.match(r"%?(fused|wrapped|ENTRY|HloModule)", b)]
    body = max(unfused, key=lambda b: b.count("\n")).splitlines()  # the loop's body
    opcodes = collections.Counter(
        match.group(1)
        for line in body[1:]
        if (match := re.search(r"=\s*(?:\([^=]*?\)|\S+)\s+([a-z][\w\-]*)\(", line))
    )
    print(body[0][:120])
    print(opcodes.most_common())


if __name__ == "__main__":
    main()
