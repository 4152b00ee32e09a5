"""A step of lanes-last arrays unrolled over their component axes: a function of lane vectors.

A step written component-first with the batch as every array's last axis (the lanes) does
the same scalar arithmetic for every lane. `UnrolledStep` interprets the step's jaxpr with
every array as a NumPy object array over its components (every axis but the last) whose
elements are (lanes,) vectors — or scalars where the array has no lane axis (a constant, a
shared input) — so that every primitive becomes a few elementwise ones: a reduction over
components a chain of adds, a concatenation a regrouping of elements, a scan without outputs
a loop. What comes out holds no array of more than one axis, which a Triton kernel needs
(its tensors hold a power of 2 of elements): `hexjax.runtime.lane_scan` runs it so.

Conventions: every array of the step that varies over the lanes has them as its **last**
axis, of the full lane count; a shared array has no lane axis (or a trailing 1). A primitive
it cannot interpret, or a lane axis out of place, is named in a `NotImplementedError`.
Nothing here knows of hexapods.
"""

import functools
import math
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax
from jax.extend import core as jex_core

__all__ = ["UnrolledStep", "lanes_jaxpr"]


def _rint(x):
    """Round half to even (`lax.round` to nearest even), from `floor`: exact for every x."""
    low = jnp.floor(x)
    frac = x - low
    odd = jnp.floor(low / 2) * 2 != low
    up = (frac > 0.5) | ((frac == 0.5) & odd)
    return jnp.where(up, low + 1, low)


# Primitives applied element by element (their params do not involve shapes).
_ELEMENTWISE = {
    p.name
    for p in (
        lax.add_p,
        lax.sub_p,
        lax.mul_p,
        lax.div_p,
        lax.neg_p,
        lax.max_p,
        lax.min_p,
        lax.abs_p,
        lax.sign_p,
        lax.floor_p,
        lax.ceil_p,
        lax.sqrt_p,
        lax.rsqrt_p,
        lax.exp_p,
        lax.expm1_p,
        lax.log_p,
        lax.log1p_p,
        lax.sin_p,
        lax.cos_p,
        lax.tan_p,
        lax.tanh_p,
        lax.atan2_p,
        lax.asin_p,
        lax.acos_p,
        lax.atan_p,
        lax.pow_p,
        lax.integer_pow_p,
        lax.eq_p,
        lax.ne_p,
        lax.lt_p,
        lax.le_p,
        lax.gt_p,
        lax.ge_p,
        lax.and_p,
        lax.or_p,
        lax.not_p,
        lax.xor_p,
        lax.select_n_p,
        lax.clamp_p,
        lax.is_finite_p,
        lax.convert_element_type_p,
        lax.nextafter_p,
        lax.rem_p,
        lax.round_p,
        jax._src.ad_util.add_jaxvals_p,  # a sum of tangents, from a jvp in the step
    )
}
_REDUCTIONS = {
    lax.reduce_sum_p.name: jnp.add,
    lax.reduce_max_p.name: jnp.maximum,
    lax.reduce_min_p.name: jnp.minimum,
    lax.reduce_and_p.name: jnp.logical_and,
    lax.reduce_or_p.name: jnp.logical_or,
}


class _Unroller:
    """Interprets a jaxpr on component arrays: NumPy object arrays over every axis but the
    lanes (the last axis where it has ``lanes`` elements), of (block,) vectors or scalars."""

    def __init__(self, lanes: int):
        self.lanes = lanes

    def has_lanes(self, aval) -> bool:
        shape = aval.shape
        if self.lanes in shape[:-1]:
            raise NotImplementedError(f"lane_scan: an array {shape} with its lanes not last")
        return bool(shape) and shape[-1] == self.lanes

    def components(self, aval) -> tuple[int, ...]:
        return aval.shape[:-1] if self.has_lanes(aval) else aval.shape

    def constant(self, value, aval) -> np.ndarray:
        """A value without lanes (a literal, a closed-over constant) as component scalars."""
        value = np.asarray(value)
        if self.has_lanes(aval):
            raise NotImplementedError("lane_scan: a constant that varies over the lanes")
        out = np.empty(value.shape, object)
        for index in np.ndindex(value.shape):
            out[index] = value[index]
        return out

    def run(self, jaxpr, consts, args) -> list[np.ndarray]:
        env = {}

        def read(var):
            if isinstance(var, jex_core.Literal):
                return self.constant(var.val, var.aval)
            return env[var]

        for var, value in zip(jaxpr.constvars, consts, strict=True):
            env[var] = value
        for var, value in zip(jaxpr.invars, args, strict=True):
            env[var] = value
        for eqn in jaxpr.eqns:
            outs = self.equation(eqn, [read(v) for v in eqn.invars])
            for var, value in zip(eqn.outvars, outs, strict=True):
                if value.shape != self.components(var.aval):  # a handler's own error
                    raise AssertionError(f"lane_scan: {eqn} gave components {value.shape}")
                env[var] = value
        return [read(v) for v in jaxpr.outvars]

    def closed(self, jaxpr, args) -> list[np.ndarray]:
        """A `ClosedJaxpr` (or a `Jaxpr` without constants) of component arrays."""
        if not hasattr(jaxpr, "consts"):
            return self.run(jaxpr, [], args)
        consts = [
            self.constant(c, jax.ShapeDtypeStruct(np.shape(c), jnp.result_type(c)))
            for c in jaxpr.consts
        ]
        return self.run(jaxpr.jaxpr, consts, args)

    def handles(self, name: str) -> bool:
        """Whether a primitive of this name can be interpreted."""
        return (
            name in _ELEMENTWISE
            or name in _REDUCTIONS
            or hasattr(self, "_" + name.replace("-", "_"))
        )

    def equation(self, eqn, args) -> list[np.ndarray]:
        name, params = eqn.primitive.name, eqn.params
        if name in _ELEMENTWISE:
            return [self.elementwise(eqn, args)]
        if name in _REDUCTIONS:
            (x,) = args
            axes = tuple(params["axes"])
            if self.has_lanes(eqn.invars[0].aval) and len(eqn.invars[0].aval.shape) - 1 in axes:
                raise NotImplementedError("lane_scan: a reduction over the lanes")
            combine = _REDUCTIONS[name]
            kept = [d for d in range(x.ndim) if d not in axes]
            moved = np.transpose(x, kept + list(axes))
            flat = moved.reshape(*moved.shape[: len(kept)], -1)
            out = np.empty(flat.shape[:-1], object)
            for index in np.ndindex(out.shape):
                out[index] = functools.reduce(combine, flat[index])
            return [out]
        handler = getattr(self, "_" + name.replace("-", "_"), None)
        if handler is None:
            raise NotImplementedError(f"lane_scan: primitive {name}")
        return handler(eqn, args, **params)

    def elementwise(self, eqn, args) -> np.ndarray:
        out_aval = eqn.outvars[0].aval
        shape = self.components(out_aval)
        if self.has_lanes(out_aval):  # a shared operand's trailing 1 broadcasts over the lanes
            args = [
                a.reshape(a.shape[:-1])
                if len(v.aval.shape) == len(out_aval.shape) and not self.has_lanes(v.aval)
                else a
                for a, v in zip(args, eqn.invars, strict=True)
            ]
        args = [np.broadcast_to(a, shape) if a.shape != shape else a for a in args]
        out = np.empty(shape, object)
        prim = eqn.primitive
        for index in np.ndindex(shape):
            values = [a[index] for a in args]
            out[index] = _bind(prim, values, eqn.params)
        return out

    # Structural primitives: regroup component elements, no arithmetic.
    def _broadcast_in_dim(self, eqn, args, shape, broadcast_dimensions, sharding=None):
        (x,) = args
        in_lanes = self.has_lanes(eqn.invars[0].aval)
        out_aval = eqn.outvars[0].aval
        out_shape = self.components(out_aval)
        dims = broadcast_dimensions[:-1] if in_lanes else broadcast_dimensions
        out = np.empty(out_shape, object)
        for index in np.ndindex(out_shape):
            source = tuple(0 if x.shape[d] == 1 else index[o] for d, o in enumerate(dims))
            out[index] = x[source]
        return [out]

    def _reshape(self, eqn, args, new_sizes, dimensions=None, sharding=None):
        (x,) = args
        return [x.reshape(self.components(eqn.outvars[0].aval))]

    def _squeeze(self, eqn, args, dimensions):
        (x,) = args
        return [x.reshape(self.components(eqn.outvars[0].aval))]

    def _expand_dims(self, eqn, args, dimensions):
        (x,) = args
        return [x.reshape(self.components(eqn.outvars[0].aval))]

    def _transpose(self, eqn, args, permutation):
        (x,) = args
        if self.has_lanes(eqn.invars[0].aval):
            if permutation[-1] != len(permutation) - 1:
                raise NotImplementedError(f"lane_scan: a transpose that moves the lanes: {eqn}")
            permutation = permutation[:-1]
        return [np.transpose(x, permutation)]

    def _slice(self, eqn, args, start_indices, limit_indices, strides):
        (x,) = args
        rank = x.ndim
        strides = strides or (1,) * len(start_indices)
        index = tuple(
            slice(s, e, st)
            for s, e, st in zip(
                start_indices[:rank], limit_indices[:rank], strides[:rank], strict=True
            )
        )
        if self.has_lanes(eqn.invars[0].aval) and (
            start_indices[-1] != 0 or limit_indices[-1] != self.lanes or strides[-1] != 1
        ):
            raise NotImplementedError("lane_scan: a slice of the lanes")
        return [x[index]]

    def _concatenate(self, eqn, args, dimension):
        shape = self.components(eqn.outvars[0].aval)
        if dimension >= len(shape):
            raise NotImplementedError("lane_scan: a concatenation along the lanes")
        parts = []
        for a, var in zip(args, eqn.invars, strict=True):
            part_shape = list(shape)
            part_shape[dimension] = self.components(var.aval)[dimension]
            parts.append(np.broadcast_to(a, part_shape))
        return [np.concatenate(parts, axis=dimension)]

    def _rolled(self, jaxpr, length, reverse, consts, carry, carry_avals, xs):
        """A scan without outputs as a `lax.fori_loop` over its steps: its body once in the
        kernel, not ``length`` times (Triton compiles a smaller kernel)."""
        shapes = [c.shape for c in carry]
        element = [((self.lanes,) if self.has_lanes(a) else (), a.dtype) for a in carry_avals]

        def flat(parts):  # the loop's carry: every element of a lane array (lanes,)
            return tuple(
                jnp.broadcast_to(jnp.asarray(e, dtype), shape)
                for part, (shape, dtype) in zip(parts, element, strict=True)
                for e in part.ravel()
            )

        def body(i, values):
            k = length - 1 - i if reverse else i
            x_k = [_at(x, k) for x in xs]
            return flat(self.closed(jaxpr, [*consts, *_regroup(values, shapes), *x_k]))

        return _regroup(lax.fori_loop(0, length, body, flat(carry)), shapes)

    def _stack(self, eqn, args, axis, **params):
        if axis >= len(self.components(eqn.outvars[0].aval)):
            raise NotImplementedError("lane_scan: a stack along the lanes")
        return [np.stack(args, axis=axis)]

    def _unstack(self, eqn, args, axis, **params):
        (x,) = args
        if axis >= x.ndim:
            raise NotImplementedError("lane_scan: an unstack along the lanes")
        return [_objects(np.take(x, i, axis=axis)) for i in range(x.shape[axis])]

    def _split(self, eqn, args, sizes, axis, **params):
        (x,) = args
        if axis >= x.ndim:
            raise NotImplementedError("lane_scan: a split along the lanes")
        return np.split(x, np.cumsum(sizes)[:-1], axis=axis)

    def _iota(self, eqn, args, dtype, shape, dimension, sharding=None):
        value = np.broadcast_to(
            np.arange(shape[dimension], dtype=dtype).reshape(
                [-1 if d == dimension else 1 for d in range(len(shape))]
            ),
            shape,
        )
        return [self.constant(value, eqn.outvars[0].aval)]

    def _copy(self, eqn, args, **params):
        return list(args)

    _copy_p = _copy

    def _pjit(self, eqn, args, jaxpr, **params):
        return self.closed(jaxpr, args)

    _closed_call = _jit = _pjit

    def _custom_jvp_call(self, eqn, args, call_jaxpr, **params):
        return self.closed(call_jaxpr, args)

    def _custom_vjp_call(self, eqn, args, call_jaxpr=None, fun_jaxpr=None, **params):
        return self.closed(call_jaxpr or fun_jaxpr, args)

    def _scan(self, eqn, args, jaxpr, length, reverse, **params):
        # The operands' grouping (consts, carry, xs) read from the shapes, which every JAX
        # version keeps: a carry has its body's shape, an input or output one more axis.
        body = jaxpr.jaxpr if hasattr(jaxpr, "jaxpr") else jaxpr
        same = lambda outer, inner: outer.aval.shape == inner.aval.shape
        num_carry = sum(map(same, eqn.outvars, body.outvars))
        num_xs = 0
        while num_xs < len(eqn.invars) and not same(
            eqn.invars[-1 - num_xs], body.invars[-1 - num_xs]
        ):
            num_xs += 1
        num_consts = len(eqn.invars) - num_carry - num_xs
        consts, carry, xs = (
            args[:num_consts],
            args[num_consts : num_consts + num_carry],
            args[num_consts + num_carry :],
        )
        unroll = params.get("unroll", 1)
        if unroll is not True and unroll < length and len(eqn.outvars) == num_carry:
            carry_avals = [v.aval for v in body.invars[num_consts : num_consts + num_carry]]
            return self._rolled(jaxpr, length, reverse, consts, carry, carry_avals, xs)
        steps = range(length - 1, -1, -1) if reverse else range(length)
        ys = []
        for k in steps:
            outs = self.closed(jaxpr, [*consts, *carry, *(x[k] for x in xs)])
            carry, y = outs[:num_carry], outs[num_carry:]
            ys.append(y)
        if reverse:
            ys.reverse()
        stacked = [np.stack([y[i] for y in ys]) for i in range(len(eqn.outvars) - num_carry)]
        return [*carry, *stacked]


def _primitives(jaxpr) -> set[str]:
    """The names of the primitives of a jaxpr and of the jaxprs in its equations' params."""
    names = set()
    for eqn in jaxpr.eqns:
        names.add(eqn.primitive.name)
        for param in eqn.params.values():
            inner = getattr(param, "jaxpr", param)
            if hasattr(inner, "eqns"):
                names |= _primitives(inner)
    return names


def _at(x: np.ndarray, k) -> np.ndarray:
    """A component array (length, ...) at a traced step k, (...): a chain of selects over the
    steps (a kernel's tensors cannot be stacked and gathered from)."""
    out = np.empty(x.shape[1:], object)
    for index in np.ndindex(out.shape):
        steps = x[(slice(None), *index)]
        value = jnp.asarray(steps[0])
        for i in range(1, len(steps)):
            value = jnp.where(k == i, steps[i], value)
        out[index] = value
    return out


def _regroup(values, shapes) -> list[np.ndarray]:
    """Flat elements as component arrays of the given shapes."""
    out, start = [], 0
    for shape in shapes:
        size = math.prod(shape)
        part = np.empty(size, object)
        for i in range(size):
            part[i] = values[start + i]
        out.append(part.reshape(shape))
        start += size
    return out


def _objects(value) -> np.ndarray:
    """``value`` (a component array, or one element of one) as a component array."""
    if isinstance(value, np.ndarray) and value.dtype == object:
        return value
    out = np.empty((), object)
    out[()] = value
    return out


def _bind(prim, values, params):
    """``prim`` on one component's values: (block,) vectors and scalars, broadcast."""
    arrays = [jnp.asarray(v) for v in values]
    shape = jnp.broadcast_shapes(*(a.shape for a in arrays))
    arrays = [jnp.broadcast_to(a, shape) if a.shape != shape else a for a in arrays]
    if prim is lax.round_p:
        return _rint(arrays[0])
    return prim.bind(*arrays, **params)


class UnrolledStep:
    """A function of lanes-last pytrees as one of component arrays (`lanes_jaxpr`).

    Attributes:
      in_avals, out_avals: the shapes and types of its flat arguments and results, as traced.
      out_tree: its result's tree structure.
    """

    def __init__(self, fn: Callable, lanes: int, *avals: Any):
        closed, out_shape = jax.make_jaxpr(fn, return_shape=True)(*avals)
        self._jaxpr = closed
        self._unroller = _Unroller(lanes)
        missing = {name for name in _primitives(closed.jaxpr) if not self._unroller.handles(name)}
        if missing:
            raise NotImplementedError(f"lane_scan: primitives {sorted(missing)}")
        self.in_avals = [v.aval for v in closed.jaxpr.invars]
        self.out_avals = [v.aval for v in closed.jaxpr.outvars]
        self.out_tree = jax.tree.structure(out_shape)

    def __call__(self, *leaves: np.ndarray) -> list[np.ndarray]:
        """The result leaves, each a NumPy object array over its components of (block,)
        vectors or scalars, of argument leaves so."""
        return self._unroller.closed(self._jaxpr, list(leaves))


def lanes_jaxpr(fn: Callable, lanes: int, *avals: Any) -> UnrolledStep:
    """``fn`` of pytrees with ``lanes`` lanes (traced at ``avals``, `jax.ShapeDtypeStruct`
    pytrees) as an `UnrolledStep`: a function of its flat arguments as component arrays."""
    return UnrolledStep(fn, lanes, *avals)
