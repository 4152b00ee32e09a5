"""The machinery of config fields: unit keys, SI conversion, per-joint values, error messages.

A field declared with `quantity(kind)` is written in YAML with its unit in its key
(`crank_length_mm`, `crank_length_m`); `Section` converts it to SI once, on load, and back to
display units (mm, deg) on dump. `error_message` turns pydantic's errors into one line a field,
naming the key as written, the value in its unit and the allowed range.
"""

import math
import sys
import typing
from typing import Annotated, Any

import pydantic
from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, model_validator
from pydantic.fields import FieldInfo

from hexjax.errors import clipped, quoted

# Unit kinds: accepted key suffixes and their factor to SI. The first suffix is the one
# written when a config is saved.
UNITS: dict[str, dict[str, float]] = {
    "length": {"mm": 1e-3, "m": 1.0},
    "angle": {"deg": math.pi / 180, "rad": 1.0},
    "angular_speed": {"deg_s": math.pi / 180, "rad_s": 1.0},
    "angular_acceleration": {"deg_s2": math.pi / 180, "rad_s2": 1.0},
    "mass": {"kg": 1.0},
    "inertia": {"kg_m2": 1.0},
    "torque": {"N_m": 1.0},
    "acceleration": {"m_s2": 1.0},
    "damping": {"N_m_s_rad": 1.0},
    "time": {"s": 1.0, "ms": 1e-3},
    "frequency": {"Hz": 1.0},
    "rate": {"rad_s": 1.0},  # rad/s or 1/s, written as given (frequencies, sliding variable)
    "stiffness": {"N_m_rad": 1.0},
}


def quantity(kind: str, default: Any = ..., **constraints) -> Any:
    """A config field whose YAML key carries a unit of `kind` (see `UNITS`).

    Range constraints (`gt`, `ge`, `lt`, `le`) are given in SI.
    """
    return Field(default, json_schema_extra={"unit": kind}, **constraints)


class Section(BaseModel):
    """Base of config sections: frozen, unknown keys rejected, unit keys converted to SI.

    Every number, in lists too, must be finite: nan and inf are rejected by name.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    @classmethod
    def unit_of(cls, name: str) -> str | None:
        field = cls.model_fields.get(name)
        extra = field.json_schema_extra if field is not None else None
        return extra.get("unit") if isinstance(extra, dict) else None

    @classmethod
    def display_key(cls, name: str) -> tuple[str, float]:
        """(the key of field `name` in its display unit, e.g. ``torque_lag_s``; the SI value of
        one such unit): a value is written as ``si / factor``."""
        unit = cls.unit_of(name)
        if unit is None:
            return name, 1.0
        suffix, factor = next(iter(UNITS[unit].items()))
        return f"{name}_{suffix}", factor

    @model_validator(mode="before")
    @classmethod
    def _to_si(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        out = {}
        for key, value in data.items():
            name, factor = cls._split_unit_key(key)
            if name in out:
                raise ValueError(f"{quoted(name)} given twice (as {quoted(key)} and another unit)")
            out[name] = _scale(value, factor) if factor is not None else value
        return out

    @classmethod
    def _split_unit_key(cls, key: str) -> tuple[str, float | None]:
        if not isinstance(key, str):
            return key, None
        for name in cls.model_fields:
            kind = cls.unit_of(name)
            if kind is None:
                continue
            for suffix, factor in UNITS[kind].items():
                if key == f"{name}_{suffix}":
                    return name, factor
            if key == name:
                units = ", ".join(f"{name}_{s}" for s in UNITS[kind])
                raise ValueError(f"{quoted(key)} needs a unit in its key: one of {units}")
        return key, None

    def to_yaml_dict(self) -> dict[str, Any]:
        """This section with unit keys in display units (mm, deg), ready to dump as YAML; a
        value that no float in display units reads back to exactly is written in SI (its
        `_m`, `_rad` key), so that loading the dump gives back the same values, bit for bit."""
        out = {}
        for name in type(self).model_fields:
            value = getattr(self, name)
            kind = self.unit_of(name)
            if isinstance(value, Section):
                out[name] = value.to_yaml_dict()
            elif kind is None:
                out[name] = value
            else:
                for suffix, factor in UNITS[kind].items():  # the display unit first, SI last
                    shown = _exactly_in(value, factor)
                    if shown is not _INEXACT:
                        out[f"{name}_{suffix}"] = shown
                        break
        return out


_INEXACT = object()  # `_exactly_in`'s answer for a value no float in the unit reads back to


def _exactly_in(value: Any, factor: float) -> Any:
    """An SI value (a number or a nested list) in the unit of `factor`: the float nearest
    ``value / factor`` (or one of its neighbours) that `_scale` reads back to exactly
    ``value``; `_INEXACT` if there is none. Factor 1 (SI) is always exact."""
    if isinstance(value, (list, tuple)):
        parts = [_exactly_in(v, factor) for v in value]
        return _INEXACT if any(p is _INEXACT for p in parts) else parts
    if isinstance(value, bool) or not isinstance(value, (int, float)) or factor == 1.0:
        return value
    shown = value / factor
    for candidate in (shown, math.nextafter(shown, math.inf), math.nextafter(shown, -math.inf)):
        if _scale(candidate, factor) == value:
            return candidate
    return _INEXACT


def _scale(value: Any, factor: float) -> Any:
    """value × factor for a number or a (nested) list of numbers; others pass to validation."""
    if isinstance(value, bool) or value is None:
        return value
    if isinstance(value, (int, float)):
        if abs(value) > sys.float_info.max:  # an integer past float range: rejected as infinite
            return math.inf if value > 0 else -math.inf
        return value * factor
    if isinstance(value, (list, tuple)):
        return [_scale(v, factor) for v in value]
    return value


Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Interval = Annotated[tuple[float, float], Field()]


N_JOINTS = 6  # servo joints, one a leg (geometry.N_LEGS; config stays free of JAX)
# Union tags of a joint value (see `joint_value`); they appear in a validation error's location.
_ONE, _SIX = "one value", "six values"


def joint_value(**bounds: float) -> Any:
    """The type of a controller value: one number for all joints, or a list of one a joint.

    Args:
      bounds: range constraints (`gt`, `ge`, `lt`, `le`, in SI) that apply to each number.
    """
    one = Annotated[float, Field(**bounds)]
    return Annotated[
        Annotated[one, Tag(_ONE)] | Annotated[tuple[(one,) * N_JOINTS], Tag(_SIX)],
        Discriminator(
            _joint_value_tag,
            custom_error_type="joint_value",
            custom_error_message=f"must be one number or a list of {N_JOINTS}",
        ),
    ]


def _joint_value_tag(value: Any) -> str | None:
    """Which form of a joint value `value` takes; None (an error) for a list of another length."""
    if not isinstance(value, (list, tuple)):
        return _ONE
    return _SIX if len(value) == N_JOINTS else None


PositiveJoints = joint_value(gt=0)
NonNegativeJoints = joint_value(ge=0)
SignedJoints = joint_value()


MAX_ERROR_LINES = 20  # a validation's errors that a message lists; the rest are counted


def error_message(err: pydantic.ValidationError, root: type[Section]) -> str:
    """A validation's errors, one a line (the first `MAX_ERROR_LINES`): YAML key, value as
    written (`hexjax.errors.quoted`), what is allowed."""
    errors = err.errors()
    lines = [_error_line(e, root) for e in errors[:MAX_ERROR_LINES]]
    if len(errors) > MAX_ERROR_LINES:
        lines.append(f"… and {len(errors) - MAX_ERROR_LINES:,} more")
    return "invalid config:\n  " + "\n  ".join(lines)


def _error_line(error: dict[str, Any], root: type[Section]) -> str:
    """One pydantic error as `key = value: what is allowed`, in the key's display unit."""
    loc = [str(p) for p in error["loc"] if p not in (_ONE, _SIX)]
    key, shown = clipped(_yaml_key(root, loc)), error.get("input")
    if error["type"] == "extra_forbidden":
        return f"{key}: unknown key; allowed here: {_allowed_keys(root, loc[:-1])}"
    if error["type"] == "missing":
        return f"{key}: missing; {_describe(root, loc)}"
    if not loc or _model_at(root, loc) is not None:
        # A section's own check, whose input is the whole section: its message names the value.
        return f"{key}: {_pydantic_message(error)}" if loc else _pydantic_message(error)
    unit = _unit_at(root, loc)
    suffix, factor = next(iter(UNITS[unit].items())) if unit else ("", 1.0)
    if unit is not None:
        shown = _as_written(shown, factor)
    return f"{key} = {quoted(shown)}: {_requirement(error, root, loc, factor, suffix)}"


def _requirement(
    error: dict[str, Any], root: type[Section], loc: list[str], factor: float, suffix: str
) -> str:
    """What the field at `loc` allows, for the error it failed; bounds in the key's unit."""
    if set(error.get("ctx") or {}) & set(_OPS):
        return "must be " + _allowed_range(root, loc, factor, suffix)
    if error["type"] == "finite_number":
        return "must be a finite number"
    return _pydantic_message(error)


def _pydantic_message(error: dict[str, Any]) -> str:
    return clipped(error["msg"].removeprefix("Value error, "))


def _as_written(value: Any, factor: float) -> Any:
    """An SI number (or nested list of them) in its key's unit, to 12 digits; others as given."""
    if isinstance(value, (list, tuple)):
        return [_as_written(v, factor) for v in value]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return value
    return float(f"{value / factor:.12g}")


_OPS = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}


def _allowed_range(root: type[Section], loc: list[str], factor: float, suffix: str) -> str:
    """The bounds of the field at loc in the message's unit, e.g. '> 0 deg and < 90 deg'.

    The bounds of a list field are those of its elements; `suffix` is the unit ("" for none).
    """
    while loc and loc[-1].isdigit():  # an element of a list field: the field's own bounds
        loc = loc[:-1]
    parent = _model_at(root, loc[:-1]) if len(loc) > 1 else root
    field = parent.model_fields[_field_by_alias(parent, loc[-1])]
    unit = f" {suffix}" if suffix else ""
    bounds = [
        f"{_OPS[op]} {getattr(m, op) / factor:g}{unit}"
        for m in [*field.metadata, *_metadata(field.annotation)]
        for op in _OPS
        if getattr(m, op, None) is not None
    ]
    return " and ".join(dict.fromkeys(bounds)) or "a number"


def _metadata(annotation: Any) -> list[Any]:
    """The constraints (annotated_types `Gt`, `Le`, …) anywhere inside a type annotation.

    Covers `Annotated` at any depth: list and tuple elements, union members.
    """
    found = []
    for arg in typing.get_args(annotation):
        if isinstance(arg, FieldInfo):
            found += arg.metadata
        else:
            found += _metadata(arg)
    return found


def _model_at(root: type[Section], loc: list[str]) -> type[Section] | None:
    model: Any = root
    for part in loc:
        field = _field_by_alias(model, part)
        if field is None:
            return None
        model = _section_of(model.model_fields[field].annotation)
        if model is None:
            return None
    return model


def _section_of(annotation: Any) -> type[Section] | None:
    """The `Section` an annotation holds: itself, or a member of a union (`Spec | None`)."""
    for candidate in (annotation, *typing.get_args(annotation)):
        if isinstance(candidate, type) and issubclass(candidate, Section):
            return candidate
    return None


def _field_by_alias(model: type[Section], part: str) -> str | None:
    for name, field in model.model_fields.items():
        if part in (name, field.alias):
            return name
    return None


def _unit_at(root: type[Section], loc: list[str]) -> str | None:
    if not loc:
        return None
    parent = _model_at(root, loc[:-1]) if len(loc) > 1 else root
    if parent is None:
        # A list element: loc ends with an index.
        return _unit_at(root, loc[:-1]) if loc[-1].isdigit() else None
    name = _field_by_alias(parent, loc[-1])
    return parent.unit_of(name) if name else None


def _yaml_key(root: type[Section], loc: list[str]) -> str:
    parts = []
    for i, part in enumerate(loc):
        unit = _unit_at(root, loc[: i + 1]) if not part.isdigit() else None
        parts.append(f"{part}_{next(iter(UNITS[unit]))}" if unit else part)
    return ".".join(parts) or "(top level)"


def _allowed_keys(root: type[Section], loc: list[str]) -> str:
    model = _model_at(root, loc) if loc else root
    if model is None:
        return "?"
    keys = []
    for name, field in model.model_fields.items():
        unit = model.unit_of(name)
        shown = field.alias or name
        keys.append(f"{shown}_{'|'.join(UNITS[unit])}" if unit else shown)
    return ", ".join(keys)


def _describe(root: type[Section], loc: list[str]) -> str:
    unit = _unit_at(root, loc)
    if unit is None:
        return "this field is required"
    return "give it with a unit key: " + " or ".join(f"{loc[-1]}_{s}" for s in UNITS[unit])
