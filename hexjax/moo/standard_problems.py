"""Standard multi-objective test problems in JAX, each a `hexjax.moo.mopso.Problem` (no data).

ZDT1–3 (Zitzler, Deb & Thiele 2000), 3-objective DTLZ2 (Deb, Thiele, Laumanns & Zitzler
2002) and the constrained SRN (Srinivas & Deb 1994). The MOPSO tests and benchmarks share
them; pymoo supplies their reference fronts.
"""

import jax
import jax.numpy as jnp

from hexjax.moo.mopso import Problem

# h(f1, f1/g) of each ZDT problem: f2 = g h.
_ZDT_SHAPES = {
    "zdt1": lambda f1, r: 1 - jnp.sqrt(r),
    "zdt2": lambda f1, r: 1 - r**2,
    "zdt3": lambda f1, r: 1 - jnp.sqrt(r) - r * jnp.sin(10 * jnp.pi * f1),
}


def zdt(name: str, n_var: int = 30) -> Problem:
    """ZDT1, ZDT2 or ZDT3 on [0, 1]^n_var: f1 = x0, f2 = g h(f1, f1/g), g = 1 + 9 mean(x1..)."""
    shape = _ZDT_SHAPES[name]

    def evaluate(data: None, x: jax.Array) -> tuple[jax.Array, jax.Array]:
        g = 1 + 9 * jnp.mean(x[1:])
        return jnp.stack([x[0], g * shape(x[0], x[0] / g)]), jnp.zeros(())

    return Problem(evaluate, jnp.zeros(n_var), jnp.ones(n_var))


def _dtlz2(data: None, x: jax.Array) -> tuple[jax.Array, jax.Array]:
    g = jnp.sum((x[2:] - 0.5) ** 2)
    a, b = x[0] * jnp.pi / 2, x[1] * jnp.pi / 2
    f = jnp.stack([jnp.cos(a) * jnp.cos(b), jnp.cos(a) * jnp.sin(b), jnp.sin(a)])
    return (1 + g) * f, jnp.zeros(())


def dtlz2(n_var: int = 12) -> Problem:
    """3-objective DTLZ2 on [0, 1]^n_var; its front is the unit sphere's positive octant."""
    return Problem(_dtlz2, jnp.zeros(n_var), jnp.ones(n_var))


def _srn(data: None, x: jax.Array) -> tuple[jax.Array, jax.Array]:
    f = jnp.stack([2 + (x[0] - 2) ** 2 + (x[1] - 1) ** 2, 9 * x[0] - (x[1] - 1) ** 2])
    g = jnp.stack([x[0] ** 2 + x[1] ** 2 - 225, x[0] - 3 * x[1] + 10])
    return f, jnp.sum(jnp.maximum(g, 0))


def srn() -> Problem:
    """SRN on [−20, 20]²; both constraints are active at the ends of its front."""
    return Problem(_srn, jnp.full(2, -20.0), jnp.full(2, 20.0))
