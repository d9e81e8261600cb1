"""The format document and the code describe the same version and layout."""

from __future__ import annotations

from pathlib import Path

from recordings import format as fmt

DOC = Path(__file__).resolve().parents[2] / "docs" / "recording-format.md"


def test_the_document_states_the_version_the_code_writes() -> None:
    text = DOC.read_text(encoding="utf-8")
    assert text.splitlines()[0] == f"# hwm-rig recording format, version {fmt.FORMAT_VERSION}"
    assert f"`{fmt.FORMAT_NAME}`" in text


def test_the_document_names_every_group_and_limit() -> None:
    text = DOC.read_text(encoding="utf-8")
    for name in (
        fmt.CHANNELS_GROUP,
        fmt.SIM_GROUP,
        fmt.OVERVIEW_GROUP,
        fmt.EVENTS_GROUP,
        fmt.GAPS_GROUP,
        fmt.CONFIG_DATASET,
        fmt.COMPLETE_DATASET,
    ):
        assert f"/{name}" in text, name
    assert f"fixed {fmt.KIND_LENGTH}-byte" in text and f"fixed {fmt.MESSAGE_LENGTH}-byte" in text
    assert f"{fmt.OVERVIEW_BASE} × {fmt.OVERVIEW_RATIO}^k" in text
    assert f"k = 0 … {fmt.OVERVIEW_LEVELS - 1}" in text
