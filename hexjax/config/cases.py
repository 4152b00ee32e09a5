"""Case overlays: a config with YAML keys deep-merged onto it, and case files naming their base.

A case file holds config sections to override (units in the keys, as in a config), a
`title:` and a `base:` config; `merge` lets a key replace the same field given in another
unit. Each result is validated again by `parse_config`.
"""

from pathlib import Path
from typing import Any

from hexjax.config.fields import UNITS
from hexjax.config.schema import Config, parse_config
from hexjax.errors import ConfigError
from hexjax.files.yaml_loader import read_yaml

__all__ = ["DEFAULT_CONFIG", "case_base", "case_on", "load_case", "merge", "with_overlay"]

DEFAULT_CONFIG = Path("configs/thesis.yaml")  # the config of a run that names none


def merge(base: dict, overlay: dict) -> dict:
    """`base` with `overlay` deep-merged onto it: mappings merge key by key, the rest replaces.

    A key of the overlay replaces the base's key of the same field in another unit
    (`torque_lag_ms` replaces `torque_lag_s`).
    """
    out = dict(base)
    for key, value in overlay.items():
        for other in [k for k in out if k != key and _field_name(k) == _field_name(key)]:
            del out[other]
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


_SUFFIXES = sorted({s for units in UNITS.values() for s in units}, key=len, reverse=True)


def _field_name(key: Any) -> Any:
    """A YAML key less its unit suffix (`x_mm` → `x`); other keys as they are."""
    if isinstance(key, str):
        for suffix in _SUFFIXES:
            if key.endswith(f"_{suffix}"):
                return key[: -len(suffix) - 1]
    return key


def with_overlay(config: Config, overlay: dict) -> Config:
    """`config` with `overlay` (YAML keys, units in the keys) deep-merged onto it, validated.

    Raises:
      ConfigError: naming each bad field of the result.
    """
    return parse_config(merge(config.to_yaml_dict(), overlay)) if overlay else config


def _read_case(path: Path) -> tuple[dict, str | None, str]:
    """A case file's overlay, its `base:` (or None) and its title (default: the file's name)."""
    overlay = read_yaml(path, "case") or {}
    if not isinstance(overlay, dict):
        raise ConfigError(f"case {path}: expected a mapping, got {type(overlay).__name__}")
    overlay = dict(overlay)
    base = overlay.pop("base", None)
    return overlay, base, str(overlay.pop("title", path.stem))


def case_base(path: str | Path) -> Path | None:
    """The config a case file names as its `base:` (relative to the case file), or None.

    Raises:
      ConfigError: unreadable case file, or a `base:` that is not a path.
    """
    _, base, _ = _read_case(Path(path))
    if base is None:
        return None
    if not isinstance(base, str) or not base.strip():
        raise ConfigError(f"case {path}: base = {base!r}: expected the path of a config file")
    return Path(path).parent / base


def load_case(path: str | Path, base: str | Path | None = None) -> tuple[Config, str]:
    """A case: an overlay YAML deep-merged onto a base config, and the case's title.

    The case file names its base with `base:` (a path relative to the case file), may give a
    `title:` (default: the file's name) and holds any config sections to override
    (`control`, `simulation`, `friction`, …); `base`, if given, replaces the file's own; a
    case naming none, with none given, is on `DEFAULT_CONFIG`.

    Raises:
      ConfigError: unreadable file or invalid merged config.
    """
    path = Path(path)
    overlay, _, title = _read_case(path)
    if base is None:
        base = case_base(path) or DEFAULT_CONFIG
    base_data = read_yaml(base)
    if not isinstance(base_data, dict):
        got = "nothing" if base_data is None else type(base_data).__name__
        raise ConfigError(f"base config {base} of case {path}: expected a mapping, got {got}")
    return parse_config(merge(base_data, overlay)), title


def case_on(config: Config, path: str | Path) -> tuple[Config, str]:
    """The case of file `path` applied to `config` (its `base:` ignored), and its title.

    Raises:
      ConfigError: unreadable file or invalid merged config.
    """
    overlay, _, title = _read_case(Path(path))
    return with_overlay(config, overlay), title
