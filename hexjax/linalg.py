"""Singular values of small square matrices, fast when batched on CPU.

`jnp.linalg.svd` of a batch of 6×6 matrices runs LAPACK once per matrix (~3 µs each on CPU),
which made the type II singularity measure the costliest per-sample term of the planner.
`singular_values` runs a fixed number of sweeps of one-sided (Hestenes) Jacobi instead:
columns are rotated pairwise until orthogonal, `A V = W`, and the singular values are the
column norms of W. Under `jax.vmap` the batch axis is moved last, so that every rotation is a
few elementwise operations over the whole batch (~4× faster than LAPACK for 6×6 on CPU);
its derivative is the usual `dσ_i = u_iᵀ dA v_i` (`jax.custom_jvp`), so the function stays
differentiable in forward and reverse mode.

Six sweeps reach round-off for 6×6 matrices (Jacobi converges quadratically);
`tests/test_linalg.py` checks against LAPACK on random, graded and rank-deficient matrices.
"""

import itertools

import jax
import jax.numpy as jnp

__all__ = ["JACOBI_SWEEPS", "singular_values"]

JACOBI_SWEEPS = 6


def _rotation(wp: jax.Array, wq: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Cosine and sine (1, ...) of the plane rotation that makes columns wp, wq (n, ...)
    orthogonal."""
    alpha, beta, gamma = (
        jnp.sum(x * y, 0, keepdims=True) for x, y in ((wp, wp), (wq, wq), (wp, wq))
    )
    settled = gamma == 0
    zeta = (beta - alpha) / jnp.where(settled, 1.0, 2 * gamma)
    t = jnp.where(zeta >= 0, 1.0, -1.0) / (jnp.abs(zeta) + jnp.sqrt(1 + zeta**2))
    t = jnp.where(settled, 0.0, t)
    cosine = 1 / jnp.sqrt(1 + t**2)
    return cosine, cosine * t


def _jacobi(a: jax.Array, with_vectors: bool) -> tuple[jax.Array, jax.Array | None]:
    """(W, V), each (n, n, ...): `A V = W` with W's columns orthogonal and V orthogonal.

    Args:
      a: (n, n, ...) matrices, any batch axes last.
      with_vectors: accumulate V; None in its place if False.
    """
    n = a.shape[0]
    pairs = list(itertools.combinations(range(n), 2))
    eye = jnp.broadcast_to(jnp.eye(n, dtype=a.dtype).reshape(n, n, *[1] * (a.ndim - 2)), a.shape)
    matrices = (a, eye) if with_vectors else (a,)

    def sweep(_, columns):
        columns = [list(c) for c in columns]
        for p, q in pairs:
            cosine, sine = _rotation(columns[0][p], columns[0][q])
            for c in columns:
                c[p], c[q] = cosine * c[p] - sine * c[q], sine * c[p] + cosine * c[q]
        return tuple(tuple(c) for c in columns)

    start = tuple(tuple(m[:, j] for j in range(n)) for m in matrices)
    columns = jax.lax.fori_loop(0, JACOBI_SWEEPS, sweep, start)
    w, *v = (jnp.stack(c, axis=1) for c in columns)
    return w, (v[0] if with_vectors else None)


def _decompose(a: jax.Array, with_vectors: bool) -> tuple[jax.Array, ...]:
    """σ (n, ...) descending, and with vectors U, V (n, n, ...), of a (n, n, ...), batch last."""
    w, v = _jacobi(a, with_vectors)
    sigma = jnp.sqrt(jnp.sum(w * w, axis=0))
    if not with_vectors:
        return (-jnp.sort(-sigma, axis=0),)
    order = jnp.argsort(-sigma, axis=0)
    sigma = jnp.take_along_axis(sigma, order, axis=0)
    w = jnp.take_along_axis(w, order[None], axis=1)
    v = jnp.take_along_axis(v, order[None], axis=1)
    return sigma, w / jnp.where(sigma > 0, sigma, 1.0)[None], v


def _batch_last(decompose):
    """`decompose` (a (n, n, ...) -> arrays with the batch axes last) as a function of one
    matrix whose `jax.vmap` moves the batch axis last, where each rotation is elementwise."""

    @jax.custom_batching.custom_vmap
    def one(a):
        return decompose(a)

    @one.def_vmap
    def batched(axis_size, in_batched, a):
        del axis_size
        (is_batched,) = in_batched
        if not is_batched:
            outputs = decompose(a)
            return outputs, tuple(False for _ in outputs)
        outputs = tuple(jnp.moveaxis(x, -1, 0) for x in decompose(jnp.moveaxis(a, 0, -1)))
        return outputs, tuple(True for _ in outputs)

    return one


_values = _batch_last(lambda a: _decompose(a, with_vectors=False))
_decomposition = _batch_last(lambda a: _decompose(a, with_vectors=True))


@jax.custom_jvp
def singular_values(a: jax.Array) -> jax.Array:
    """(n,) singular values of a square matrix a (n, n), descending.

    Args:
      a: (n, n) matrix; batch with `jax.vmap`.
    """
    return _values(a)[0]


@singular_values.defjvp
def _singular_values_jvp(primals, tangents):
    (a,), (a_dot,) = primals, tangents
    sigma, u, v = _decomposition(a)
    return sigma, jnp.einsum("ij,ik,kj->j", u, a_dot, v)
