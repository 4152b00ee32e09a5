"""Exported programs on disk (`hexjax.program_cache`): loaded in place of tracing, keyed by
what they depend on, rebuilt when unreadable."""

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from numpy.testing import assert_array_equal

from hexjax import program_cache


class Pair(NamedTuple):
    total: jax.Array
    scaled: jax.Array


def pair(x, scale):
    return Pair(jnp.sum(x), x * scale["by"])


def test_a_second_cache_loads_the_program_without_tracing(tmp_path, monkeypatch):
    x, scale = jnp.arange(6.0).reshape(2, 3), {"by": jnp.asarray(2.0)}
    first = program_cache.ProgramCache(tmp_path)("pair", pair, x, scale)
    assert isinstance(first, Pair), "the output pytree comes back"
    assert len(list(tmp_path.glob("*.bin"))) == 1, "one program written"

    def no_tracing(*args, **kwargs):
        raise AssertionError("exported again")

    monkeypatch.setattr(program_cache.export, "export", no_tracing)
    again = program_cache.ProgramCache(tmp_path)("pair", lambda *a: no_tracing(), x, scale)
    for got, want in zip(again, first, strict=True):
        assert_array_equal(got, want)
    assert_array_equal(again.scaled, np.asarray(x) * 2.0, "the program's result")


def test_shapes_keys_and_static_fields_name_distinct_programs(tmp_path):
    cache = program_cache.ProgramCache(tmp_path)
    x, scale = jnp.ones(3), {"by": jnp.asarray(1.0)}
    cache("pair", pair, x, scale)
    cache("pair", pair, jnp.ones(4), scale)  # another shape
    cache("other", pair, x, scale)  # another key
    cache("pair", pair, x, {"by": jnp.asarray(1.0), "unused": jnp.zeros(())})  # another tree
    assert len(list(tmp_path.glob("*.bin"))) == 4
    assert program_cache.digest({"a": 1}) != program_cache.digest({"b": 1}), "tree structure"
    assert program_cache.digest(np.zeros(2)) != program_cache.digest(np.zeros(3)), "shape"
    assert program_cache.digest(np.zeros(2)) != program_cache.digest(np.ones(2)), "values"


def test_an_unreadable_entry_is_exported_again(tmp_path):
    x, scale = jnp.ones(3), {"by": jnp.asarray(3.0)}
    program_cache.ProgramCache(tmp_path)("pair", pair, x, scale)
    (entry,) = tmp_path.glob("*.bin")
    entry.write_bytes(b"truncated")
    result = program_cache.ProgramCache(tmp_path)("pair", pair, x, scale)
    assert_array_equal(result.scaled, np.full(3, 3.0))
    assert entry.read_bytes() != b"truncated", "rewritten"


@pytest.mark.parametrize("n_devices", [1, 2])
def test_a_sharded_program_runs_on_its_devices(tmp_path, n_devices):
    mesh = jax.sharding.Mesh(np.asarray(jax.devices()[:n_devices]), ("d",))
    spec = jax.sharding.PartitionSpec("d")

    def sharded(x):
        return jax.shard_map(lambda a: a * 2.0, mesh=mesh, in_specs=spec, out_specs=spec)(x)

    x = jnp.arange(4.0)
    for _ in range(2):  # exported, then loaded
        result = program_cache.ProgramCache(tmp_path)("sharded", sharded, x)
        assert_array_equal(result, np.arange(4.0) * 2.0)


def test_the_default_cache_is_one_object_beside_the_compilation_cache():
    cache = program_cache.default()  # conftest turns the compilation cache on
    assert cache is program_cache.default(), "its loaded programs are kept for the next call"
    assert cache.directory.parent.as_posix() == jax.config.jax_compilation_cache_dir
