"""YAML files read defensively: one loader for configs, cases and tuned parameters.

`read_yaml` refuses, each with a `ConfigError` naming the file and the limit or the key,
before any value reaches validation:

- a file over `MAX_BYTES` (a config is a few kB: a multi-megabyte list value is a mistake);
- a document whose aliases expand to more than `MAX_NODES` values (a "billion laughs" alias
  bomb: a few lines whose aliases nest into 10⁹ values). PyYAML shares an alias's object, so
  loading is cheap, but whatever walks the value afterwards (validation, a message) expands it;
  the count is made on the composed nodes, each node's size computed once, before any value
  is constructed;
- a key written twice in one mapping (PyYAML keeps the last silently), named with both lines.
  A merge key (`<<: *base`) may be overridden by the mapping's own keys, as YAML allows;
- a file that is not UTF-8 text (a binary file, UTF-16) or not YAML (the line and column).
"""

import io
from pathlib import Path
from typing import Any

import yaml

from hexjax.errors import ConfigError, clipped, quoted

__all__ = ["MAX_BYTES", "MAX_NODES", "read_yaml"]

MAX_BYTES = 200_000  # the largest YAML file read (configs/thesis.yaml: 5 kB)
MAX_NODES = 100_000  # values (scalars, lists, mappings) of a document, its aliases expanded
_MERGE = "tag:yaml.org,2002:merge"


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # libyaml's parser, if built
    """PyYAML's safe loader that refuses duplicate keys."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            first: dict[Any, Any] = {}
            for key_node, _ in node.value:
                if key_node.tag == _MERGE:
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    earlier = first.setdefault(key, key_node)
                except TypeError:  # an unhashable key: SafeLoader's own error names it
                    break
                if earlier is not key_node:
                    raise yaml.constructor.ConstructorError(
                        None,
                        None,
                        f"key {quoted(key)} written twice in one mapping, on line "
                        f"{earlier.start_mark.line + 1} and on line {key_node.start_mark.line + 1}"
                        "; keep one",
                        key_node.start_mark,
                    )
        return super().construct_mapping(node, deep)


def _check_expanded_size(root: yaml.Node) -> None:
    """Raise if `root`, every alias expanded, holds more than `MAX_NODES` nodes."""
    sizes: dict[int, int] = {}

    def size(node: yaml.Node) -> int:
        known = sizes.get(id(node))
        if known is not None:
            return known
        sizes[id(node)] = 1  # a node inside itself (a recursive alias) counts once
        total = 1
        if isinstance(node, yaml.SequenceNode):
            total += sum(size(child) for child in node.value)
        elif isinstance(node, yaml.MappingNode):
            total += sum(size(key) + size(value) for key, value in node.value)
        sizes[id(node)] = total
        return total

    if root is not None and size(root) > MAX_NODES:
        raise yaml.YAMLError(
            f"it holds {size(root):,} values (its aliases expanded), more than the "
            f"{MAX_NODES:,} a YAML file may hold; a config holds a few hundred"
        )


def read_yaml(path: str | Path, what: str = "config") -> Any:
    """The content of a YAML file; `what` it holds names it in the error.

    Raises:
      ConfigError: the file is missing or unreadable, larger than `MAX_BYTES`, not UTF-8,
        not YAML, expands past `MAX_NODES` values or writes a key twice (see the module).
    """
    try:
        with open(path, "rb") as stream:
            data = stream.read(MAX_BYTES + 1)
        if len(data) > MAX_BYTES:
            raise yaml.YAMLError(
                f"larger than {MAX_BYTES:,} bytes, the most a YAML file may hold; "
                "a config is a few kB: a long list belongs in a CSV file"
            )
        text = io.StringIO(data.decode("utf-8"))
        text.name = str(path)  # a YAML error names the file, line and column
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
            _check_expanded_size(node)
            return None if node is None else loader.construct_document(node)
        finally:
            loader.dispose()
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:  # a binary file: not text
        raise ConfigError(f"cannot read {what} {path}: {clipped(str(err))}") from None
    except RecursionError:  # lists nested thousands deep
        raise ConfigError(f"cannot read {what} {path}: nested too deep") from None
