"""Kernels of a compiled program (`hexjax.runtime.hlo_kernels`): a fused chain is one
kernel, an unfusable op one more, a loop its trip's kernels times its trip count, a
conditional its largest branch."""

import jax
import jax.numpy as jnp

from hexjax.runtime import hlo_kernels


def kernels_of(fn, *args) -> hlo_kernels.Kernels:
    return hlo_kernels.count(jax.jit(fn).lower(*args).compile().as_text())


def chain(x):
    return jnp.sin(x) * 2.0 + 1.0


def chain_then_sort(x):
    return jnp.sort(chain(x))


def test_a_fused_chain_is_one_kernel_and_a_sort_after_it_one_more():
    x = jnp.linspace(0.0, 1.0, 64)
    assert kernels_of(chain, x) == hlo_kernels.Kernels(1, None)
    assert kernels_of(chain_then_sort, x) == hlo_kernels.Kernels(2, None)


def test_a_loop_counts_its_trip_by_its_trip_count():
    x = jnp.linspace(0.0, 1.0, 64)

    def looped(body, trips):
        return lambda x: jax.lax.scan(lambda c, _: (body(c), None), x, None, length=trips)[0]

    plain = kernels_of(looped(chain, 10), x)
    sorted_ = kernels_of(looped(chain_then_sort, 10), x)
    assert sorted_.a_loop_trip == plain.a_loop_trip + 1, "the sort: one kernel more a trip"
    longer = kernels_of(looped(chain_then_sort, 30), x)
    assert longer.a_loop_trip == sorted_.a_loop_trip, "a trip does not depend on their count"
    assert longer.in_all - sorted_.in_all == 20 * sorted_.a_loop_trip, "20 trips more"


def test_a_conditional_counts_its_largest_branch():
    x, flag = jnp.linspace(0.0, 1.0, 64), jnp.asarray(True)
    both_short = kernels_of(lambda x, flag: jax.lax.cond(flag, chain, chain, x), x, flag)
    one_long = kernels_of(lambda x, flag: jax.lax.cond(flag, chain_then_sort, chain, x), x, flag)
    assert one_long.a_loop_trip is None
    assert one_long.in_all == both_short.in_all + 1, "the sorting branch: one kernel more"
