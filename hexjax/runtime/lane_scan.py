"""`lax.scan` of a lanes-last step as one GPU kernel: the whole loop in registers.

A step written component-first with the batch as every array's last axis (the lanes) does
the same scalar arithmetic for every lane. XLA cuts such a step into tens of kernels that
hand their intermediates to each other through memory; `scan` instead runs the whole loop
— every step — in one Pallas kernel, each program of its grid owning a block of lanes whose
state stays in registers from the first step to the last. Memory then sees only what a
step reads (its per-lane and shared inputs) and writes (its outputs).

Triton's tensors hold a power of 2 of elements, so the kernel cannot hold a (3, 6, lanes)
array: the step is first unrolled over its component axes
(`hexjax.runtime.component_unroll`), into a function of (lanes,) vectors.

Conventions, as `hexjax.control.batched_loop` keeps them: every array of the step that
varies over the lanes has them as its **last** axis, of the full lane count; a shared array
has no lane axis (or a trailing 1). Nothing here knows of hexapods.
"""

import math
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from hexjax.runtime.component_unroll import lanes_jaxpr

__all__ = ["DEFAULT_BLOCK", "scan"]

# Lanes a program of the kernel owns: one warp's 32 threads, a lane each, so that a batch of
# a few thousand lanes spreads over every streaming multiprocessor of the card.
DEFAULT_BLOCK = 32
WARP = 32


def _pad_lanes(tree: Any, lanes: int, padded: int) -> Any:
    """Leaves with ``lanes`` lanes (last) padded to ``padded`` by repeating their first lane."""

    def pad(x):
        if jnp.ndim(x) == 0 or jnp.shape(x)[-1] != lanes or padded == lanes:
            return x
        extra = jnp.broadcast_to(x[..., :1], (*x.shape[:-1], padded - lanes))
        return jnp.concatenate([x, extra], axis=-1)

    return jax.tree.map(pad, tree)


def _components(aval, block: int) -> tuple[int, ...]:
    """The component shape of an array of a block's step: all but its lanes."""
    return aval.shape[:-1] if aval.shape and aval.shape[-1] == block else aval.shape


def _from_rows(rows: list, avals: list, block: int) -> list[np.ndarray]:
    """Component arrays of the given avals from their rows in order, each cast to its type."""
    out, start = [], 0
    for aval in avals:
        shape = _components(aval, block)
        part = np.empty(shape, object)
        for i, index in enumerate(np.ndindex(shape)):
            part[index] = rows[start + i].astype(aval.dtype)
        out.append(part)
        start += part.size
    return out


def _to_rows(parts: list[np.ndarray], dtype, block: int) -> list[jax.Array]:
    """The (block,) rows of component arrays, in order, as ``dtype``."""
    return [
        jnp.broadcast_to(jnp.asarray(part[index], dtype), (block,))
        for part in parts
        for index in np.ndindex(part.shape)
    ]


def scan(
    fn: Callable,
    consts: Any,
    init: Any,
    xs: Any,
    *,
    lanes: int,
    block: int | None = None,
    interpret: bool | None = None,
) -> tuple[Any, Any]:
    """``lax.scan(lambda c, x: fn(consts, c, x), init, xs)`` as one Pallas kernel.

    Args:
      fn: ``fn(consts, carry, x) -> (carry, y)``, lanes last in every array that varies over
        them; it must take every such array as an argument (no closure over one).
      consts: its per-run constants, a pytree; leaves (..., lanes) or without lanes.
      init: the initial carry; every leaf (..., lanes).
      xs: the inputs, the steps leading; leaves (N, ..., lanes) or shared (N, ...).
      lanes: the lane count.
      block: lanes a program owns (a power of 2; default `DEFAULT_BLOCK`); the lanes are
        padded to a multiple of it.
      interpret: run the kernel in Pallas's interpreter (default: on a CPU).

    Returns:
      ``(carry, ys)`` as `lax.scan`'s: the final carry, and the outputs stacked (N, ...),
      every output leaf with the lanes last.
    """
    # Imported here: Pallas takes ~0.7 s to import, which no other command should pay.
    from jax.experimental import pallas as pl
    from jax.experimental.pallas import triton as pl_triton

    if interpret is None:
        interpret = jax.default_backend() == "cpu"
    block = block or DEFAULT_BLOCK
    num_steps = jax.tree.leaves(xs)[0].shape[0]
    padded = block * math.ceil(lanes / block)
    consts, init, xs = (_pad_lanes(tree, lanes, padded) for tree in (consts, init, xs))
    has_lanes = lambda x: jnp.ndim(x) > 0 and jnp.shape(x)[-1] == padded

    def block_aval(x, steps_first=False):  # x as the step sees it: its lanes a block's
        shape = jnp.shape(x)[1:] if steps_first else jnp.shape(x)
        shape = (*shape[:-1], block) if has_lanes(x) else shape
        return jax.ShapeDtypeStruct(shape, jnp.result_type(x))

    avals = (
        jax.tree.map(block_aval, consts),
        jax.tree.map(block_aval, init),
        jax.tree.map(lambda x: block_aval(x, steps_first=True), xs),
    )
    step = lanes_jaxpr(fn, block, *avals)
    const_leaves, init_leaves, x_leaves = (jax.tree.leaves(tree) for tree in (consts, init, xs))
    n_const, n_carry = len(const_leaves), len(init_leaves)
    const_avals = step.in_avals[:n_const]
    carry_avals = step.in_avals[n_const : n_const + n_carry]
    x_avals = step.in_avals[n_const + n_carry :]
    y_avals = step.out_avals[n_carry:]
    dtype = jnp.result_type(*init_leaves)

    # The operands as rows of one float type: every lane (padded,), a shared step input ().
    def lane_rows(x, steps_first=False):
        lead = x.shape[:1] if steps_first else ()
        rows = x.reshape(*lead, -1, padded if has_lanes(x) else 1).astype(dtype)
        return jnp.broadcast_to(rows, (*rows.shape[:-1], padded))

    def stacked(rows, axis, empty_shape):
        return jnp.concatenate(rows, axis=axis) if rows else jnp.zeros(empty_shape, dtype)

    packed_consts = stacked([lane_rows(c) for c in const_leaves], 0, (1, padded))
    packed_init = stacked([lane_rows(c) for c in init_leaves], 0, (1, padded))
    lane_xs = [x for x in x_leaves if has_lanes(x)]
    shared_xs = [x.reshape(num_steps, -1).astype(dtype) for x in x_leaves if not has_lanes(x)]
    packed_lane_xs = stacked([lane_rows(x, True) for x in lane_xs], 1, (num_steps, 1, padded))
    packed_shared_xs = stacked(shared_xs, 1, (num_steps, 1))
    y_rows = sum(math.prod(_components(a, block)) for a in y_avals)

    def kernel(consts_ref, init_ref, lane_xs_ref, shared_xs_ref, ys_ref, carry_ref):
        const_rows = [consts_ref[r] for r in range(packed_consts.shape[0])]
        const_values = _from_rows(const_rows, const_avals, block)

        def body(k, carry):
            lane_row, shared_row, x_values = 0, 0, []
            for x, aval in zip(x_leaves, x_avals, strict=True):
                size = math.prod(_components(aval, block))
                if has_lanes(x):
                    rows = [lane_xs_ref[k, lane_row + i] for i in range(size)]
                    lane_row += size
                else:
                    rows = [shared_xs_ref[k, shared_row + i] for i in range(size)]
                    shared_row += size
                x_values += _from_rows(rows, [aval], block)
            carry_values = _from_rows(list(carry), carry_avals, block)
            outs = step(*const_values, *carry_values, *x_values)
            for row, value in enumerate(_to_rows(outs[n_carry:], dtype, block)):
                ys_ref[k, row] = value
            return tuple(_to_rows(outs[:n_carry], dtype, block))

        first = tuple(init_ref[r] for r in range(packed_init.shape[0]))
        for row, value in enumerate(lax.fori_loop(0, num_steps, body, first)):
            carry_ref[row] = value

    params = pl_triton.CompilerParams(num_warps=max(1, block // WARP), num_stages=1)
    ys_packed, carry_packed = pl.pallas_call(
        kernel,
        out_shape=(
            jax.ShapeDtypeStruct((num_steps, y_rows, padded), dtype),
            jax.ShapeDtypeStruct(packed_init.shape, dtype),
        ),
        grid=(padded // block,),
        in_specs=[
            pl.BlockSpec((packed_consts.shape[0], block), lambda i: (0, i)),
            pl.BlockSpec((packed_init.shape[0], block), lambda i: (0, i)),
            pl.BlockSpec((num_steps, packed_lane_xs.shape[1], block), lambda i: (0, 0, i)),
            pl.BlockSpec(packed_shared_xs.shape, lambda i: (0, 0)),
        ],
        out_specs=[
            pl.BlockSpec((num_steps, y_rows, block), lambda i: (0, 0, i)),
            pl.BlockSpec((packed_init.shape[0], block), lambda i: (0, i)),
        ],
        interpret=interpret,
        compiler_params=None if interpret else params,
    )(packed_consts, packed_init, packed_lane_xs, packed_shared_xs)

    def unpack(packed, leaf_avals, lead):  # rows back to leaves, the padding dropped
        out, start = [], 0
        for aval in leaf_avals:
            shape = _components(aval, block)
            part = packed[..., start : start + math.prod(shape), :lanes]
            out.append(part.reshape(*lead, *shape, lanes).astype(aval.dtype))
            start += math.prod(shape)
        return out

    carry = unpack(carry_packed, step.out_avals[:n_carry], ())
    ys = unpack(ys_packed, y_avals, (num_steps,))
    return jax.tree.unflatten(step.out_tree.children()[0], carry), jax.tree.unflatten(
        step.out_tree.children()[1], ys
    )
