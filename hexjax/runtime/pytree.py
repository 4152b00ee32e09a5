"""Frozen dataclasses as pytrees, rebuilt from their leaves without ``__init__``.

`jax.tree_util.register_dataclass` rebuilds an instance through its ``__init__``, so a
type-checked ``__init__`` (jaxtyping's import hook, as the tests install it) would see
whatever a JAX transformation puts in the leaves — None, vmap axes, shardings, shape
structs — and refuse it. `register_dataclass` here rebuilds with ``object.__new__``, as
equinox does: ``__init__`` checks what a caller builds, never what JAX rebuilds.
"""

import dataclasses

import jax

__all__ = ["register_dataclass"]


def register_dataclass(cls: type) -> type:
    """Registers the frozen dataclass ``cls`` as a pytree and returns it: its fields with
    ``metadata=dict(static=True)`` static (hashed), the others its children in field order,
    each with its attribute as its key path."""
    fields = dataclasses.fields(cls)
    data = tuple(f.name for f in fields if not f.metadata.get("static", False))
    meta = tuple(f.name for f in fields if f.metadata.get("static", False))

    def flatten(obj):
        return [getattr(obj, name) for name in data], tuple(getattr(obj, n) for n in meta)

    def flatten_with_keys(obj):
        children, aux = flatten(obj)
        return [(jax.tree_util.GetAttrKey(n), c) for n, c in zip(data, children, strict=True)], aux

    def unflatten(aux, children):
        obj = object.__new__(cls)
        for name, value in (*zip(meta, aux, strict=True), *zip(data, children, strict=True)):
            object.__setattr__(obj, name, value)
        return obj

    jax.tree_util.register_pytree_with_keys(cls, flatten_with_keys, unflatten, flatten)
    return cls
