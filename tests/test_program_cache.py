"""Compiled programs on disk (`hexjax.runtime.program_cache`): loaded in place of tracing, keyed by
what they depend on and what they were built for, rebuilt when unreadable."""

import contextlib
import os
import threading
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from numpy.testing import assert_array_equal

from hexjax.runtime import program_cache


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
        raise AssertionError("compiled again")

    monkeypatch.setattr(program_cache.ProgramCache, "_compile", no_tracing)
    again = program_cache.ProgramCache(tmp_path)("pair", lambda *a: no_tracing(), x, scale)
    for got, want in zip(again, first, strict=True):
        assert_array_equal(got, want)
    assert_array_equal(again.scaled, np.asarray(x) * 2.0, "the program's result")


def test_a_loaded_programs_outputs_feed_a_new_program_with_a_loop(tmp_path):
    """jax 0.12 gives a loaded executable's outputs their layout in their abstract value; a
    program traced on them with a `lax.while_loop` refused its own carry ("the layouts do
    not match"), as a sweep's chunk program did after its loaded start."""
    x = jnp.ones((2, 3))
    program_cache.ProgramCache(tmp_path)("pair", pair, x, {"by": jnp.asarray(2.0)})
    cache = program_cache.ProgramCache(tmp_path)  # another process's, say: it loads "pair"
    state = cache("pair", pair, x, {"by": jnp.asarray(2.0)})

    def three_times(state):
        def body(carry):
            count, state = carry
            return count + 1, Pair(state.total + 1.0, state.scaled * 2.0)

        return jax.lax.while_loop(lambda carry: carry[0] < 3, body, (0, state))[1]

    out = cache("three times", three_times, state)
    assert_array_equal(out.total, 6.0 + 3.0, "the total, three times plus one")
    assert_array_equal(out.scaled, np.full((2, 3), 16.0), "the scaled, three times doubled")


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


def test_a_program_built_for_other_devices_or_xla_options_is_another(tmp_path, monkeypatch):
    x, scale = jnp.ones(3), {"by": jnp.asarray(1.0)}
    program_cache.ProgramCache(tmp_path)("pair", pair, x, scale)
    built = program_cache._build()
    assert jax.device_count() in built and built[-2] == os.environ.get("XLA_FLAGS", "")
    for i in (1, 5):  # the device count, the XLA options
        other = tuple(f"{part} other" if j == i else part for j, part in enumerate(built))
        monkeypatch.setattr(program_cache, "_build", lambda other=other: other)
        program_cache.ProgramCache(tmp_path)("pair", pair, x, scale)
    assert len(list(tmp_path.glob("*.bin"))) == 3


def test_a_lost_executable_is_compiled_again_and_its_copy_runs(tmp_path):
    # Compiled again while JAX's compilation cache is on (conftest): had the first compile gone
    # into it, the second would load it from there, and a copy of a loaded executable lacks
    # its machine code ("Function ... not found" when it runs).
    x, scale = jnp.ones(3), {"by": jnp.asarray(4.0)}
    program_cache.ProgramCache(tmp_path)("pair", pair, x, scale)
    (executable,) = tmp_path.glob("*.exe")
    executable.unlink()
    program_cache.ProgramCache(tmp_path)("pair", pair, x, scale)
    assert executable.exists(), "kept again"
    result = program_cache.ProgramCache(tmp_path)("pair", pair, x, scale)
    assert_array_equal(result.scaled, np.full(3, 4.0))


def test_an_executable_from_jaxs_cache_is_used_but_not_kept(tmp_path, monkeypatch):
    monkeypatch.setattr(program_cache, "_not_in_compilation_cache", contextlib.nullcontext)
    x, scale = jnp.ones(7), {"by": jnp.asarray(6.0)}  # a shape of this test's own
    program_cache.ProgramCache(tmp_path)("pair", pair, x, scale)  # now in JAX's cache
    for entry in tmp_path.iterdir():
        entry.unlink()
    for _ in range(2):
        result = program_cache.ProgramCache(tmp_path)("pair", pair, x, scale)
        assert_array_equal(result.scaled, np.full(7, 6.0))
        assert not list(tmp_path.glob("*.exe")), "a copy of a loaded executable lacks its code"


def test_a_new_name_for_an_unchanged_program_loads_its_executable(tmp_path, monkeypatch):
    x, scale = jnp.ones(3), {"by": jnp.asarray(5.0)}
    program_cache.ProgramCache(tmp_path)("pair", pair, x, scale)
    monkeypatch.setattr(program_cache, "_source_digest", lambda: "hexjax edited elsewhere")

    def no_compiling(*args, **kwargs):
        raise AssertionError("compiled again")

    monkeypatch.setattr(jax.stages.Lowered, "compile", no_compiling)
    result = program_cache.ProgramCache(tmp_path)("pair", pair, x, scale)
    assert_array_equal(result.scaled, np.full(3, 5.0))
    assert len(list(tmp_path.glob("*.bin"))) == 2 and len(list(tmp_path.glob("*.exe"))) == 1


def test_an_unreadable_entry_is_made_again(tmp_path):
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
    for _ in range(2):  # compiled, then loaded
        result = program_cache.ProgramCache(tmp_path)("sharded", sharded, x)
        assert_array_equal(result, np.arange(4.0) * 2.0)


def test_the_default_cache_is_one_object_beside_the_compilation_cache():
    cache = program_cache.default()  # conftest turns the compilation cache on
    assert cache is program_cache.default(), "its loaded programs are kept for the next call"
    assert cache.directory.parent.as_posix() == jax.config.jax_compilation_cache_dir


def test_a_process_starting_with_a_program_loads_those_that_followed_it(tmp_path, monkeypatch):
    """The programs called after a process's first are noted under it, and a later cache
    that starts with the same program loads them ahead of their calls (`READ_AHEAD`)."""
    x, scale = jnp.arange(3.0), {"by": jnp.asarray(3.0)}
    first = program_cache.ProgramCache(tmp_path)
    want = [first(key, pair, x, scale) for key in ("a", "b", "c")]
    loaded = []
    load = program_cache.ProgramCache._load

    def recorded(self, name):
        loaded.append(threading.current_thread().name)
        return load(self, name)

    def no_tracing(*args, **kwargs):
        raise AssertionError("compiled again")

    monkeypatch.setattr(program_cache.ProgramCache, "_load", recorded)
    monkeypatch.setattr(program_cache.ProgramCache, "_compile", no_tracing)
    later = program_cache.ProgramCache(tmp_path)
    got = [later(key, pair, x, scale) for key in ("a", "b", "c")]
    assert len(loaded) == 3, "each program loaded once"
    ahead = [name for name in loaded if name.startswith("hexjax-load")]
    assert len(ahead) == 2, "the first where it is called, the two after it ahead of time"
    for got_pair, want_pair in zip(got, want, strict=True):
        assert_array_equal(got_pair.scaled, want_pair.scaled)
    assert_array_equal(got[2].scaled, np.arange(3.0) * 3.0, "the result")
