"""What the rig's TOML files share: a strict pydantic base model and one way to say what is wrong.

A file's table is validated by a ``FileModel`` (unknown keys refused, no NaN or infinity, no
silent conversions: ``"5"`` is not a number and ``1`` is not ``true``). ``describe`` turns
pydantic's first error into one line that starts with the TOML key path and says the value
found and what is allowed (and why, where a field says why), e.g.::

    channels.lvdt_x.range_v = 3.0: must be one of the USB-6251's input ranges ±{0.1, ...} V
    channels.lvdt_x.rnage_v: unknown key (did you mean 'range_v'?); [channels.lvdt_x] takes ...

A rule that needs more than one field (a damper index the model has, a block that fits the rate)
is checked where the file is resolved and raises the caller's error with a message of the same
form (``key_value`` builds its start).
"""

from __future__ import annotations

import difflib
import json
import math
import re
import types
import typing
from collections.abc import Sequence
from typing import Annotated, Any, Literal, Union

from pydantic import AfterValidator, BaseModel, ConfigDict, ValidationError
from pydantic.fields import FieldInfo

from rig.config.textfiles import short_repr


class FileModel(BaseModel):
    """A table of a TOML file: strict types, unknown keys refused, finite numbers only."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


def number_text(value: float) -> str:
    """A number as a person writes it: the shortest repr at 12 significant digits
    (``-15.7355``, not ``-15.735500000000002``)."""
    if not math.isfinite(value):
        return repr(value)
    return repr(float(f"{value:.12g}"))


def value_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return number_text(value)
    return short_repr(value)


def key_value(path: str, value: Any) -> str:
    """``path = value`` as a message starts."""
    return f"{path} = {value_text(value)}"


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def join_key(path: str, name: str) -> str:
    """``path.name``, the name quoted as TOML would need it (``channels."a b"``)."""
    key = name if _BARE_KEY.match(name) else json.dumps(name)
    return f"{path}.{key}" if path else key


def choices_text(choices: Sequence[Any]) -> str:
    return ", ".join(repr(c) for c in choices)


def why(text: str, bound: Literal["any", "upper", "lower"] = "any") -> dict[str, Any]:
    """``Field(json_schema_extra=why("..."))``: the reason for a field's limit, said with it
    (``bound``: only with its upper or lower limit)."""
    return {"why": text, "bound": bound}


# -- walking a model's fields along an error's location -------------------------------------


def _strip(annotation: Any) -> Any:
    """The type inside ``Annotated[...]``, and ``X`` of ``X | None``."""
    while typing.get_origin(annotation) is typing.Annotated:
        annotation = typing.get_args(annotation)[0]
    if _is_union(annotation):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(args) == 1:
            return _strip(args[0])
        return Union[tuple(_strip(a) for a in args)]  # noqa: UP007 (built at run time)
    return annotation


def _is_union(annotation: Any) -> bool:
    return typing.get_origin(annotation) in (Union, types.UnionType)


def _is_model(annotation: Any) -> bool:
    return isinstance(annotation, type) and issubclass(annotation, BaseModel)


def _is_dict(annotation: Any) -> bool:
    return typing.get_origin(annotation) is dict


def _union_models(annotation: Any) -> list[type[BaseModel]]:
    if not _is_union(annotation):
        return []
    return [a for a in typing.get_args(annotation) if _is_model(a)]


def _tag(model: type[BaseModel]) -> tuple[str, str] | None:
    """A discriminated union member's (tag field, tag value): its one-value Literal field."""
    for name, info in model.model_fields.items():
        args = typing.get_args(info.annotation)
        if typing.get_origin(info.annotation) is Literal and len(args) == 1:
            return name, str(args[0])
    return None


class _Place:
    """Where an error is: the TOML key path, the table holding the key, the field itself."""

    def __init__(self) -> None:
        self.path = ""
        self.table = ""  # the path of the table the last key is in
        self.model: type[BaseModel] | None = None  # that table's model
        self.field: FieldInfo | None = None
        self.node: Any = None  # the type expected at the location
        self.members: list[type[BaseModel]] = []  # the kinds a tagged table could have been

    def key(self, name: str) -> None:
        self.table = self.path
        self.path = join_key(self.path, name)


def _locate(root: type[BaseModel], loc: tuple[int | str, ...], prefix: str) -> _Place:
    place = _Place()
    place.path = place.table = prefix
    node: Any = root
    for item in loc:
        node = _strip(node)
        if _is_model(node) and isinstance(item, str):
            place.key(item)
            place.model = node
            place.field = node.model_fields.get(item)
            node = place.field.annotation if place.field is not None else None
        elif typing.get_origin(node) is dict:
            place.key(str(item))
            place.field = None
            node = typing.get_args(node)[1]
        elif typing.get_origin(node) in (list, tuple) and isinstance(item, int):
            place.path = f"{place.path}[{item}]"
            node = typing.get_args(node)[0]
        elif _union_models(node):
            members = _union_models(node)
            chosen = next((m for m in members if (_tag(m) or ("", ""))[1] == item), None)
            chosen = chosen or next((m for m in members if m.__name__ == item), None)
            place.members = members
            node = chosen
        else:
            place.key(str(item))
            node = None
    place.node = _strip(node) if node is not None else None
    return place


def _keys(model: type[BaseModel], *leave_out: str) -> list[str]:
    names = (info.alias or name for name, info in model.model_fields.items())
    return sorted(n for n in names if n not in leave_out)


def _kinds_and_keys(members: list[type[BaseModel]]) -> str:
    """``'ramp' (with hold_s, rpm, ...), 'washing' (no other key)``: what sets each kind apart."""
    common = set.intersection(*(set(_keys(m)) for m in members)) if members else set()
    parts = []
    for m in members:
        tag = _tag(m)
        if tag is not None:
            own = [k for k in _keys(m) if k not in common]
            parts.append(f"{tag[1]!r} ({'with ' + ', '.join(own) if own else 'no other key'})")
    return ", ".join(parts)


def _kinds_taking(key: str, place: _Place) -> str:
    """For a key unknown to one kind of a tagged table: the other kinds that take it."""
    tags = [t for m in place.members if key in m.model_fields and (t := _tag(m))]
    if not tags:
        return ""
    field = tags[0][0]
    which = " or ".join(f"{field} = {t[1]!r}" for t in tags)
    return f" ({which} takes {key})"


def _table_name(place: _Place) -> str:
    """``[channels.lvdt_x]`` (with its kind, for a member of a discriminated union)."""
    if not place.table:
        return "the file's top level"
    name = f"[{place.table}]"
    if place.model is not None:
        tag = _tag(place.model)
        if tag is not None:
            name += f" ({tag[0]} = {tag[1]!r})"
    return name


def _missing_hint(place: _Place) -> str:
    field = place.field
    if field is not None and field.description:
        return field.description
    node = place.node
    if typing.get_origin(node) is Literal:
        return f"one of {choices_text(typing.get_args(node))}"
    if node is float:
        return "a number is required"
    if node is int:
        return "a whole number is required"
    if node is str:
        return "a string is required"
    if node is bool:
        return "true or false"
    if typing.get_origin(node) in (list, tuple):
        return "a list is required"
    return "a value is required"


def _limit(error: dict[str, Any]) -> str:
    ctx = error.get("ctx") or {}
    for key, sign in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if key in ctx:
            return f"must be {sign} {ctx[key]:g}"
    return str(error.get("msg", "out of range"))


def _rule(error: dict[str, Any], place: _Place) -> str:
    kind = error["type"]
    ctx = error.get("ctx") or {}
    if kind in ("float_type", "float_parsing"):
        return "must be a number"
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return "must be a whole number"
    if kind == "bool_type":
        return "must be true or false"
    if kind == "string_type":
        return "must be a string"
    if kind == "finite_number":
        return "must be a finite number"
    if kind == "literal_error":
        node = place.node
        if typing.get_origin(node) is Literal:
            return f"must be one of {choices_text(typing.get_args(node))}"
        return f"must be {ctx.get('expected', '')}"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        return _limit(error)
    if kind in ("too_short", "string_too_short"):
        return (
            "must not be empty"
            if ctx.get("min_length", 1) <= 1
            else (f"must have at least {ctx['min_length']} items")
        )
    if kind == "too_long":
        return f"must have at most {ctx.get('max_length')} items"
    if kind in ("list_type", "tuple_type"):
        return "must be a list"
    if kind in ("value_error", "assertion_error"):
        return str(ctx.get("error", error.get("msg", "")))
    return str(error.get("msg", "not allowed"))


def _message(error: dict[str, Any], root: type[BaseModel], prefix: str) -> str:
    kind = error["type"]
    loc = tuple(error["loc"])
    place = _locate(root, loc, prefix)
    path = place.path
    value = error.get("input")
    if kind == "extra_forbidden":
        known = _keys(place.model) if place.model is not None else []
        name = str(loc[-1]) if loc else ""
        close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        elsewhere = _kinds_taking(name, place)
        return (
            f"{path}: unknown key{hint}; {_table_name(place)} takes {', '.join(known)}{elsewhere}"
        )
    if kind == "missing":
        if _is_model(place.node) or _union_models(place.node) or _is_dict(place.node):
            return f"{path}: missing table [{path}]"
        return f"{path}: missing ({_missing_hint(place)})"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return f"{path}: must be a table, got {value_text(value)}"
    if kind in ("list_type", "tuple_type") and _is_model(_element(place.node)):
        return f"{path}: must be an array of tables ([[{path}]]), got {value_text(value)}"
    if kind in ("union_tag_not_found", "union_tag_invalid"):
        members = _union_models(place.node)
        tags = [t for t in (_tag(m) for m in members) if t is not None]
        tag_field = tags[0][0] if tags else str((error.get("ctx") or {}).get("discriminator"))
        allowed = choices_text([t[1] for t in tags])
        tag_path = f"{path}.{tag_field}" if path else tag_field
        if kind == "union_tag_not_found":
            return f"{tag_path}: missing (one of {_kinds_and_keys(members)})"
        given = (error.get("ctx") or {}).get("tag")
        return f"{key_value(tag_path, given)}: must be one of {allowed}"
    rule = _rule(error, place)
    reason = _reason(place.field, kind)
    return f"{key_value(path, value)}: {rule}{reason}"


def _element(node: Any) -> Any:
    if typing.get_origin(node) in (list, tuple):
        return _strip(typing.get_args(node)[0])
    return None


def _reason(field: FieldInfo | None, kind: str) -> str:
    extra = field.json_schema_extra if field is not None else None
    if not isinstance(extra, dict) or not extra.get("why"):
        return ""
    side = "upper" if kind.startswith("less") else "lower" if kind.startswith("greater") else ""
    if not side or extra.get("bound", "any") not in ("any", side):
        return ""
    return f" ({extra['why']})"


def describe(error: ValidationError, root: type[BaseModel], prefix: str = "") -> str:
    """One line for the first problem of a validation (an unknown key before a missing one: a
    misspelt key makes the key it should have been missing too)."""
    errors = sorted(error.errors(), key=lambda e: e["type"] != "extra_forbidden")
    return _message(dict(errors[0]), root, prefix)


def _plain_text(value: str) -> str:
    """Text that becomes a name in a recording, a path or a terminal line: no control
    characters (a NUL ends a C string early; a newline breaks a report's line)."""
    bad = next((c for c in value if ord(c) < 32 or ord(c) == 127), None)
    if bad is not None:
        raise ValueError(f"must not contain control characters (found {bad!r})")
    return value


PlainText = Annotated[str, AfterValidator(_plain_text)]
