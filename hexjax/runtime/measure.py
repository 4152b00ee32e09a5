"""Measuring compiled JAX programs: compile time apart from run time, XLA's cost, device peaks.

`measure` lowers and compiles a function once (`jax.jit(fn).lower(*args).compile()`, timed
alone), runs the executable once to warm up, then times ``repeats`` runs, each to
`jax.block_until_ready`: the best and the median are the run time. `Cost` is XLA's own count
of the compiled program (`Compiled.cost_analysis()`): floating-point operations,
transcendentals (sin, exp, sqrt, ... — each counted once, apart from ``flops``) and bytes
accessed in device memory. XLA counts the body of a loop (`lax.scan`, `fori_loop`,
`while_loop`) once, whatever its trip count: divide a looped program's cost by what one trip
does, or measure a program of one trip.

`peaks` measures what the device allows, as the lent machines' notes prescribe: a large
device-to-device copy (bytes read plus bytes written per second), a large matrix product
(FLOP/s of the library's matrix routine, tensor cores where there are any) and a fused chain
of elementwise multiply-adds (the vector units' FLOP/s, no matrix units). Achieved rates of a
program are its `Cost` over its run time against those.

`Measurement.kernels` is how many kernels one run launches and one trip of its main loop
(`hexjax.runtime.hlo_kernels`, from the optimised HLO: the same count on a CPU and a GPU).

Nothing here knows of hexapods or configs.
"""

import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.runtime import hlo_kernels

__all__ = [
    "Cost",
    "Measurement",
    "copy_bandwidth",
    "cost_of",
    "format_si",
    "fma_chain_rate",
    "matmul_rate",
    "measure",
    "peaks",
    "relative_difference",
]


class Cost(NamedTuple):
    """XLA's count of one run of a compiled program (loop bodies once: module docstring)."""

    flops: float  # floating-point operations, transcendentals apart
    transcendentals: float  # sin, cos, exp, log, sqrt, ... one each
    bytes_accessed: float  # bytes read and written in device memory

    def per(self, count: float) -> "Cost":
        """The cost of one of ``count`` equal parts (a sample, a step, a pose)."""
        return Cost(*(value / count for value in self))

    def rates(self, seconds: float) -> dict[str, float]:
        """Achieved FLOP/s (transcendentals apart), transcendentals/s and bytes/s over
        ``seconds``."""
        return {
            "flop_per_s": self.flops / seconds,
            "transcendentals_per_s": self.transcendentals / seconds,
            "bytes_per_s": self.bytes_accessed / seconds,
        }


class Measurement(NamedTuple):
    """Timing and cost of one compiled program.

    Attributes:
      compile_s: seconds of `lower` + `compile`.
      first_s: seconds of the first run (warm-up: buffers, kernels loaded), not in the runs.
      runs_s: seconds of each timed run, to `block_until_ready`.
      cost: XLA's `Cost` of one run.
      memory_bytes: arguments + outputs + temporaries of the compiled program, if XLA says.
      kernels: the kernels of one run and of one trip of its main loop (`hlo_kernels.count`).
    """

    compile_s: float
    first_s: float
    runs_s: tuple[float, ...]
    cost: Cost
    memory_bytes: int | None
    kernels: hlo_kernels.Kernels

    @property
    def best_s(self) -> float:
        return min(self.runs_s)

    @property
    def median_s(self) -> float:
        return statistics.median(self.runs_s)

    def summary(
        self, count: float | None = None, unit: str | None = None, cost_per_unit="xla"
    ) -> dict[str, Any]:
        """A JSON-ready dict: times, XLA's cost, and, when one run does ``count`` ``unit``s
        (samples, steps, poses), their rate per second, the cost of one and the achieved
        rates at the median run time.

        ``cost_per_unit``: "xla" divides XLA's cost of the program by ``count`` (right for
        a program without loops); a `Cost` gives it from elsewhere (a looped program's body,
        measured apart); None leaves it out (no achieved rates)."""
        out: dict[str, Any] = {
            "compile_s": self.compile_s,
            "first_run_s": self.first_s,
            "run_s_median": self.median_s,
            "run_s_best": self.best_s,
            "runs_s": list(self.runs_s),
            "xla_cost": self.cost._asdict(),
            "memory_bytes": self.memory_bytes,
            "kernels": self.kernels._asdict(),
        }
        if count is None:
            return out | {"achieved": self.cost.rates(self.median_s)}
        out |= {"unit": unit, "count": count, "per_s": count / self.median_s}
        per = self.cost.per(count) if cost_per_unit == "xla" else cost_per_unit
        if per is not None:
            total = Cost(*(value * count for value in per))
            out |= {"cost_per_unit": per._asdict(), "achieved": total.rates(self.median_s)}
        return out


def cost_of(compiled: jax.stages.Compiled) -> Cost:
    """XLA's `Cost` of a compiled program (0 for what the backend does not count)."""
    analysis = compiled.cost_analysis()
    if isinstance(analysis, (list, tuple)):  # older jax: one dict per computation
        analysis = analysis[0] if analysis else {}
    analysis = analysis or {}
    return Cost(
        float(analysis.get("flops", 0.0)),
        float(analysis.get("transcendentals", 0.0)),
        float(analysis.get("bytes accessed", 0.0)),
    )


def _memory_bytes(compiled: jax.stages.Compiled) -> int | None:
    try:
        memory = compiled.memory_analysis()
    except (NotImplementedError, RuntimeError):
        return None
    if memory is None:
        return None
    kinds = ("argument", "output", "temp")
    return int(sum(getattr(memory, f"{kind}_size_in_bytes", 0) for kind in kinds))


def measure(
    fn: Callable, *args, repeats: int = 3, profile_dir: str | Path | None = None
) -> tuple[Measurement, Any]:
    """Compile ``jax.jit(fn)`` for ``args``, warm it up, time ``repeats`` runs.

    Args:
      fn: the function; its array arguments are ``args`` (close over static ones).
      args: its arguments (pytrees of arrays).
      repeats: timed runs after the warm-up, >= 1.
      profile_dir: if given, one more run under `jax.profiler.trace` writes its profile
        there (TensorBoard's or Perfetto's trace viewer reads it), apart from the timings.

    Returns:
      The `Measurement` and the output of the last run.
    """
    start = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    compile_s = time.perf_counter() - start
    start = time.perf_counter()
    out = jax.block_until_ready(compiled(*args))
    first_s = time.perf_counter() - start
    runs = []
    for _ in range(max(repeats, 1)):
        start = time.perf_counter()
        out = jax.block_until_ready(compiled(*args))
        runs.append(time.perf_counter() - start)
    if profile_dir is not None:
        with jax.profiler.trace(str(profile_dir)):
            jax.block_until_ready(compiled(*args))
    kernels = hlo_kernels.count(compiled.as_text())
    measurement = Measurement(
        compile_s, first_s, tuple(runs), cost_of(compiled), _memory_bytes(compiled), kernels
    )
    return measurement, out


def copy_bandwidth(n_bytes: int, repeats: int = 10) -> dict[str, float]:
    """Bytes read plus bytes written per second of a device-to-device copy of ``n_bytes``.

    The copy is ``x + 0`` of float32 data (one read and one write per element; XLA cannot
    elide it, since the input stays alive), on random data.
    """
    n = max(n_bytes // 4, 1)
    x = jax.random.uniform(jax.random.key(0), (n,), jnp.float32)
    measurement, _ = measure(lambda x: x + jnp.float32(0.5), x, repeats=repeats)
    moved = 2 * 4 * n
    return {
        "bytes": 4 * n,
        "seconds": measurement.best_s,
        "bytes_per_s": moved / measurement.best_s,
    }


def matmul_rate(n: int, dtype=jnp.float64, repeats: int = 5) -> dict[str, float]:
    """FLOP/s (2 n³ a product) of an ``n × n`` matrix product in ``dtype`` on random data."""
    a, b = (jax.random.normal(k, (n, n), dtype) for k in jax.random.split(jax.random.key(1)))
    measurement, _ = measure(jnp.matmul, a, b, repeats=repeats)
    flops = 2.0 * n**3
    return {"n": n, "seconds": measurement.best_s, "flop_per_s": flops / measurement.best_s}


def fma_chain_rate(
    n: int, depth: int = 256, dtype=jnp.float64, repeats: int = 5
) -> dict[str, float]:
    """FLOP/s (2 a multiply-add) of ``depth`` dependent multiply-adds on each of ``n`` numbers.

    One fused elementwise kernel: ``x ← a x + b`` ``depth`` times, ``a`` and ``b`` run-time
    scalars (nothing folds), so memory traffic is one read and one write of ``x`` against
    ``2·depth`` operations an element: the vector units' rate, no matrix units.
    """
    x = jax.random.uniform(jax.random.key(2), (n,), dtype)
    a, b = jnp.asarray(0.999, dtype), jnp.asarray(1e-3, dtype)

    def chain(x, a, b):
        for _ in range(depth):
            x = a * x + b
        return x

    measurement, _ = measure(chain, x, a, b, repeats=repeats)
    flops = 2.0 * depth * n
    return {
        "n": n,
        "depth": depth,
        "seconds": measurement.best_s,
        "flop_per_s": flops / measurement.best_s,
        "xla_flops": measurement.cost.flops,
    }


def peaks(
    copy_bytes: int, matmul_n: int, fma_n: int, fma_depth: int = 256
) -> dict[str, dict[str, float]]:
    """The device's measured ceilings: copy bandwidth, float64 (and float32) matrix product
    and elementwise multiply-add rates. float64 needs `jax_enable_x64` on."""
    out = {"copy": copy_bandwidth(copy_bytes)}
    for dtype in (jnp.float64, jnp.float32):
        name = jnp.dtype(dtype).name
        out[f"matmul_{name}"] = matmul_rate(matmul_n, dtype)
        out[f"fma_chain_{name}"] = fma_chain_rate(fma_n, fma_depth, dtype)
    return out


def relative_difference(value, reference) -> float:
    """``‖value − reference‖ / ‖reference‖`` over every element (2-norms, float64 on the host);
    inf where they differ and the reference is 0, NaN where either has a NaN."""
    value, reference = (np.asarray(v, np.float64).ravel() for v in (value, reference))
    scale = np.linalg.norm(reference)
    difference = np.linalg.norm(value - reference)
    if scale == 0:
        return 0.0 if difference == 0 else float("inf")
    return float(difference / scale)


def format_si(value: float | None, unit: str = "") -> str:
    """``value`` with an SI prefix (k, M, G, T), e.g. ``format_si(1.2e9, "B/s")`` is
    "1.2 GB/s"; "–" for None or a non-finite value."""
    if value is None or not np.isfinite(value):
        return "–"
    for factor, prefix in ((1e12, "T"), (1e9, "G"), (1e6, "M"), (1e3, "k")):
        if abs(value) >= factor:
            return f"{value / factor:.3g} {prefix}{unit}"
    return f"{value:.3g} {unit}"
