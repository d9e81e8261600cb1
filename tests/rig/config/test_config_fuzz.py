"""Any rig file or profile, however broken, gives a result or the project's own error."""

from __future__ import annotations

import copy
import tempfile
from pathlib import Path
from typing import Any

import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rig.config import ConfigError, as_dict, load_config, parse_config
from rig.config.profiles import ProfileError, from_table, load_csv, load_profile_file

BASE = as_dict(load_config())

scalars = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
)
values = st.recursive(
    scalars,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)


def _paths(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix] if prefix else []
    if isinstance(data, dict):
        for key, value in data.items():
            out.extend(_paths(value, (*prefix, key)))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            out.extend(_paths(value, (*prefix, i)))
    return out


PATHS = _paths(BASE)


def _without_none(value: Any) -> Any:
    """TOML has no null: a None removes the key (or the list item)."""
    if isinstance(value, dict):
        return {k: _without_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_without_none(v) for v in value if v is not None]
    return value


@st.composite
def edited_rig_files(draw: st.DrawFn) -> str:
    data = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(min_value=1, max_value=4))):
        path = draw(st.sampled_from(PATHS))
        parent: Any = data
        try:
            for key in path[:-1]:
                parent = parent[key]
            new = draw(values)
            if draw(st.booleans()) and isinstance(parent, dict):
                parent[draw(st.text(max_size=10))] = new  # a key the file does not have
            elif new is None and isinstance(parent, dict):
                parent.pop(path[-1], None)
            else:
                parent[path[-1]] = new
        except (KeyError, IndexError, TypeError):
            continue
    try:
        return tomli_w.dumps(_without_none(data))
    except (TypeError, ValueError):
        return "[device\n"  # not writable as TOML: stands for a broken file


@settings(max_examples=120, suppress_health_check=[HealthCheck.too_slow])
@given(edited_rig_files())
def test_an_edited_rig_file_is_a_configuration_or_a_config_error(text: str) -> None:
    try:
        parse_config(text)
    except ConfigError as error:
        assert str(error) and "\n" not in str(error)


@settings(max_examples=200)
@given(st.text(max_size=300))
def test_any_text_is_a_configuration_or_a_config_error(text: str) -> None:
    try:
        parse_config(text)
    except ConfigError as error:
        assert str(error)


@settings(max_examples=100)
@given(st.binary(max_size=200))
def test_any_bytes_in_a_rig_file_are_a_config_error(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as folder:
        rig = Path(folder) / "rig.toml"
        rig.write_bytes(data)
        try:
            load_config(rig)
        except ConfigError as error:
            assert str(error).startswith(str(rig))


profile_tables = st.dictionaries(
    st.sampled_from(["kind", "rpm", "ramp_s", "hold_s", "ramp_down_s", "times_s", "file", "x"]),
    st.sampled_from(["washing", "ramp", "points", "csv"]) | values,
    max_size=5,
)


@settings(max_examples=120)
@given(profile_tables)
def test_any_profile_table_is_a_profile_or_a_profile_error(table: dict[str, Any]) -> None:
    with tempfile.TemporaryDirectory() as folder:
        try:
            profile = from_table(table, "profile", Path(folder))
        except ProfileError as error:
            assert str(error)
        else:
            assert profile.times_s[0] == 0.0 and profile.max_rpm <= 5000


@settings(max_examples=150)
@given(st.binary(max_size=200), st.sampled_from(["p.csv", "p.toml"]))
def test_any_profile_file_is_a_profile_or_a_profile_error(data: bytes, name: str) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / name
        path.write_bytes(data)
        try:
            (load_csv if name.endswith(".csv") else load_profile_file)(path)
        except ProfileError as error:
            assert str(error)
