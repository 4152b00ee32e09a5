"""Singular values and linear solves of small square matrices, fast when batched on CPU.

`jnp.linalg.svd` of a batch of 6×6 matrices runs LAPACK once per matrix (~3 µs each on CPU),
which made the type II singularity measure the costliest per-sample term of the planner.
`singular_values` runs a fixed number of sweeps of one-sided (Hestenes) Jacobi instead:
columns are rotated pairwise until orthogonal, `A V = W`, and the singular values are the
column norms of W. Under `jax.vmap` the batch axis is moved last, so that every rotation is a
few elementwise operations over the whole batch (~4× faster than LAPACK for 6×6 on CPU);
its derivative is the usual `dσ_i = u_iᵀ dA v_i` (`jax.custom_jvp`), so the function stays
differentiable in forward and reverse mode.

Six sweeps reach round-off for 6×6 matrices (Jacobi converges quadratically; the Plücker
matrices of the planner's poses need all six);
`tests/test_linalg.py` checks against LAPACK on random, graded and rank-deficient matrices.

`solve` and `spd_solve` work the same way, unrolled over the (static) matrix size for
matrices whose batch axes come last: every step is elementwise over the batch (a batched
`jnp.linalg.solve` runs LAPACK once per matrix); `solve`'s derivative reuses its factor.
"""

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

__all__ = ["JACOBI_SWEEPS", "inverse_condition", "singular_values", "solve", "spd_solve"]

JACOBI_SWEEPS = 6


def _column_dot(x: ArrayLike, y: ArrayLike) -> jax.Array:
    """(...) ``Σ_i x[i] y[i]`` of columns x, y (n, ...), unrolled over the static n.

    Elementwise over the batch, so that it fuses with its producers and consumers: a
    reduction over the short leading axis is a kernel of its own, whose result goes through
    memory.
    """
    total = x[0] * y[0]
    for i in range(1, x.shape[0]):
        total = total + x[i] * y[i]
    return total


def _rotation(wp: ArrayLike, wq: ArrayLike) -> tuple[jax.Array, jax.Array]:
    """Cosine and sine (1, ...) of the plane rotation that makes columns wp, wq (n, ...)
    orthogonal.

    ``t = tan θ = 2γ sign(d) / (|d| + sqrt(d² + 4γ²))`` with ``d = |wq|² − |wp|²`` and
    ``γ = wp·wq``, the smaller of the two angles (0 where the columns are orthogonal already).
    """
    alpha, beta, gamma = (_column_dot(x, y)[None] for x, y in ((wp, wp), (wq, wq), (wp, wq)))
    d = beta - alpha
    sign = jnp.where(d >= 0, 1, -1).astype(d.dtype)
    settled = gamma == 0
    t = 2 * gamma * sign / jnp.where(settled, 1.0, jnp.abs(d) + jnp.sqrt(d**2 + 4 * gamma**2))
    cosine = jax.lax.rsqrt(1 + t**2)
    return cosine, cosine * t


def _round_robin(n: int) -> list[list[tuple[int, int]]]:
    """The rounds of one Jacobi sweep over n columns: every pair once, disjoint within a round.

    The circle method: column 0 stays, the others turn one place a round; n − 1 rounds of
    n/2 pairs for even n, n rounds of (n − 1)/2 pairs (one column idle) for odd n.
    """
    seats = list(range(n)) + ([None] if n % 2 else [])  # None: the idle seat of odd n
    rounds = []
    for _ in range(len(seats) - 1):
        pairs = [(seats[k], seats[-1 - k]) for k in range(len(seats) // 2)]
        rounds.append([pair for pair in pairs if None not in pair])
        seats = [seats[0], seats[-1], *seats[1:-1]]
    return [pairs for pairs in rounds if pairs]


def _jacobi(a: ArrayLike, with_vectors: bool) -> tuple[jax.Array, jax.Array | None]:
    """(W, V), each (n, n, ...): `A V = W` with W's columns orthogonal and V orthogonal.

    Each sweep rotates every pair of columns once, in the disjoint pairs of `_round_robin`'s
    rounds: a round's rotations are independent, so they act together on the (n, n/2, ...)
    stacks of their columns, a few fused kernels a round instead of a few a pair.

    Args:
      a: (n, n, ...) matrices, any batch axes last.
      with_vectors: accumulate V; None in its place if False.
    """
    n = a.shape[0]
    eye = jnp.broadcast_to(jnp.eye(n, dtype=a.dtype).reshape(n, n, *[1] * (a.ndim - 2)), a.shape)
    matrices = (a, eye) if with_vectors else (a,)

    def sweep(_, matrices):
        columns = [[m[:, j] for j in range(n)] for m in matrices]
        for pairs in _round_robin(n):
            p, q = ([pair[k] for pair in pairs] for k in (0, 1))
            stacks = [[jnp.stack([c[j] for j in js], axis=1) for js in (p, q)] for c in columns]
            cosine, sine = _rotation(*stacks[0])  # (1, pairs, ...)
            for c, (cp, cq) in zip(columns, stacks, strict=True):
                cp, cq = cosine * cp - sine * cq, sine * cp + cosine * cq
                for k, (i, j) in enumerate(pairs):
                    c[i], c[j] = cp[:, k], cq[:, k]
        return tuple(jnp.stack(c, axis=1) for c in columns)

    w, *v = jax.lax.fori_loop(0, JACOBI_SWEEPS, sweep, matrices)
    return w, (v[0] if with_vectors else None)


def _decompose(a: ArrayLike, with_vectors: bool) -> tuple[jax.Array, ...]:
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
    matrix whose `jax.vmap` moves the batch axis last, where each rotation is elementwise.

    Matrices that have batch axes of their own, (n, n, N) vmapped to (B, n, n, N), are
    vmapped as they lie: the rotations are elementwise over (B, N) already, and moving B
    behind N would transpose them through memory.
    """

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
        if a.ndim > 3:  # matrices with batch axes of their own, elementwise over them already
            outputs = jax.vmap(decompose)(a)
        else:
            outputs = tuple(jnp.moveaxis(x, -1, 0) for x in decompose(jnp.moveaxis(a, 0, -1)))
        return outputs, tuple(True for _ in outputs)

    return one


def _extremes(a: ArrayLike) -> tuple[jax.Array, ...]:
    """σ_min and σ_max (...) of a (n, n, ...), batch last, without sorting the others, and
    their left singular vectors u_min and u_max (n, ...)."""
    w, _ = _jacobi(a, with_vectors=False)
    sigma = jnp.sqrt(jnp.sum(w * w, axis=0))
    smallest, largest = jnp.min(sigma, axis=0), jnp.max(sigma, axis=0)
    columns = jnp.arange(sigma.shape[0]).reshape((-1,) + (1,) * (sigma.ndim - 1))

    def vector(value, index):  # w's column of σ = value, by a one-hot sum: no gather
        one_hot = columns == index[None]
        return jnp.sum(jnp.where(one_hot[None], w, 0.0), axis=1) / value[None]

    u_small, u_large = (
        vector(value, index)
        for value, index in ((smallest, jnp.argmin(sigma, 0)), (largest, jnp.argmax(sigma, 0)))
    )
    return smallest, largest, u_small, u_large


_values = _batch_last(lambda a: _decompose(a, with_vectors=False))
_extreme_values = _batch_last(_extremes)
_decomposition = _batch_last(lambda a: _decompose(a, with_vectors=True))


@jax.custom_jvp
def singular_values(a: Float[ArrayLike, "n n ..."]) -> Float[Array, "n ..."]:
    """(n, ...) singular values of square matrices a (n, n, ...), descending.

    Args:
      a: (n, n, ...) matrices, any batch axes last (elementwise over them); or batch with
        `jax.vmap`, which moves its axis last.
    """
    return _values(a)[0]


@singular_values.defjvp
def _singular_values_jvp(primals, tangents):
    (a,), (a_dot,) = primals, tangents
    sigma, u, v = _decomposition(a)
    return sigma, jnp.einsum("ij...,ik...,kj...->j...", u, a_dot, v)


@jax.custom_jvp
def solve(a: Float[ArrayLike, "n n ..."], b: Float[ArrayLike, "n ..."]) -> Float[Array, "n ..."]:
    """x (n, ...) with `a x = b`, for matrices a (n, n, ...) and vectors b (n, ...), batch last.

    By the Cholesky factor of the normal equations `aᵀa x = aᵀb` (`spd_solve`'s elimination):
    no pivoting, so no data-dependent selects, and every step elementwise over the batch
    (elimination with partial pivoting measured 9x the operations under XLA's fusion). The
    error grows as `cond(a)² ε`, for the well-conditioned systems it is meant for (the
    Plücker matrix of a pose away from a type II singularity). A singular `a` gives finite,
    meaningless values: the pivots are floored at `ε` times their diagonal entry.

    Differentiated as `ẋ = a⁻¹ (ḃ − ȧ x)` with the same factor (`_solve_jvp`), not through
    the factorisation.
    """
    return _normal_solve(a, _normal_factor(a), b)


def _normal_factor(a: ArrayLike) -> list[list[jax.Array]]:
    """The lower triangle (n lists, entries (...)) of the Cholesky factor of `aᵀa`, a (n, n,
    ...) batch last."""
    columns = [a[:, j] for j in range(a.shape[0])]
    return _cholesky(
        [[jnp.sum(c * columns[j], axis=0) for j in range(i + 1)] for i, c in enumerate(columns)]
    )


def _normal_solve(a: ArrayLike, lower: list[list[jax.Array]], b: ArrayLike) -> jax.Array:
    """x (n, ...) with `a x = b`, from `_normal_factor`'s ``lower`` of a (n, n, ...); linear
    in b (n, ...)."""
    return jnp.stack(_substitute(lower, [jnp.sum(a[:, j] * b, axis=0) for j in range(a.shape[0])]))


@solve.defjvp
def _solve_jvp(primals, tangents):
    (a, b), (a_dot, b_dot) = primals, tangents
    lower = _normal_factor(a)
    x = _normal_solve(a, lower, b)
    residual = b_dot - jnp.sum(a_dot * x[None], axis=1)
    return x, _normal_solve(a, lower, residual)


def spd_solve(
    a: Float[ArrayLike, "n n ..."], b: Float[ArrayLike, "n ..."]
) -> Float[Array, "n ..."]:
    """x (n, ...) with `a x = b`, for symmetric positive definite a (n, n, ...), batch last.

    Cholesky, unrolled over the static n into elementwise operations: a handful of fused
    kernels where LAPACK's `potrf` and `potrs` are one call a matrix — under `jax.vmap` and
    forward-mode tangents, one call per matrix and tangent (the closed loop's mass matrix
    solve, four a step). Only the lower triangle of `a` is read; pivots are floored as in
    `solve`.
    """
    n = a.shape[0]
    return jnp.stack(
        _substitute(_cholesky([[a[i, j] for j in range(i + 1)] for i in range(n)]), list(b))
    )


def _cholesky(gram: list[list[jax.Array]]) -> list[list[jax.Array]]:
    """The lower triangle ``lower[i][j]``, j ≤ i, of `G = L Lᵀ`, G given by its lower triangle
    `gram[i][j]` (arrays of one batch shape); pivots floored at `ε` times their diagonal entry."""
    n = len(gram)
    eps = jnp.finfo(gram[0][0].dtype).eps
    lower = [[None] * n for _ in range(n)]
    for j in range(n):
        pivot = gram[j][j] - sum(lower[j][k] ** 2 for k in range(j))
        lower[j][j] = jnp.sqrt(jnp.maximum(pivot, eps * gram[j][j]))
        for i in range(j + 1, n):
            dot = sum(lower[i][k] * lower[j][k] for k in range(j))
            lower[i][j] = (gram[i][j] - dot) / lower[j][j]
    return lower


def _substitute(lower: list[list[jax.Array]], rhs: list[jax.Array]) -> list[jax.Array]:
    """The n entries of x with `L Lᵀ x = r`, L given by `lower` (`_cholesky`) and r by its
    entries, by two triangular solves."""
    n = len(rhs)
    z = [None] * n  # L z = r
    for i in range(n):
        z[i] = (rhs[i] - sum(lower[i][k] * z[k] for k in range(i))) / lower[i][i]
    x = [None] * n  # Lᵀ x = z
    for i in reversed(range(n)):
        x[i] = (z[i] - sum(lower[k][i] * x[k] for k in range(i + 1, n))) / lower[i][i]
    return x


@jax.custom_jvp
def inverse_condition(a: Float[ArrayLike, "n n ..."]) -> Float[Array, "..."]:
    """(...) `σ_min/σ_max` of square matrices a (n, n, ...): 1 for orthogonal, 0 for singular.

    Cheaper than `singular_values`, which sorts all n (a sort is ~15% of the planner's type II
    measure on CPU). Batch axes last, or batch with `jax.vmap`. Its derivative takes the two
    singular vectors from the same sweeps (`_singular_value_jvp`), without accumulating V.
    """
    smallest, largest, _, _ = _extreme_values(a)
    return smallest / largest


def _singular_value_jvp(a: ArrayLike, a_dot: ArrayLike, sigma: ArrayLike, u: ArrayLike):
    """(...) `σ̇ = uᵀ ȧ v` of the singular value σ (...) of a (n, n, ...) with left singular
    vector u (n, ...), its right one `v = aᵀ u / σ`: the derivative of `σ² = eig(a aᵀ)`,
    from u alone (a Jacobi sweep without V)."""
    n = a.shape[0]
    v = [_column_dot(a[:, j], u) / sigma for j in range(n)]  # elementwise over the batch
    return sum(_column_dot(u, a_dot[:, j]) * v[j] for j in range(n))


@inverse_condition.defjvp
def _inverse_condition_jvp(primals, tangents):
    (a,), (a_dot,) = primals, tangents
    smallest, largest, u_small, u_large = _extreme_values(a)
    ratio = smallest / largest
    small_dot, large_dot = (
        _singular_value_jvp(a, a_dot, sigma, u)
        for sigma, u in ((smallest, u_small), (largest, u_large))
    )
    return ratio, (small_dot - ratio * large_dot) / largest
