"""While a window is up, garbage cycles are collected on the GUI thread only: a background
thread that allocates never runs the collector (it would delete Qt objects off their thread)."""

from __future__ import annotations

import gc
import threading
from collections.abc import Iterator
from typing import ClassVar

import pytest

from gui.gui_thread_gc import GuiThreadCollector

pytestmark = pytest.mark.collector_state


class _Cycle:
    """An object in a reference cycle that notes the thread it is finalised on."""

    finalised_on: ClassVar[list[str]] = []

    def __init__(self) -> None:
        self.me = self

    def __del__(self) -> None:
        _Cycle.finalised_on.append(threading.current_thread().name)


@pytest.fixture
def automatic_collection() -> Iterator[None]:
    """Each test starts with automatic collection on, whatever the suite's state."""
    was = gc.isenabled()
    gc.enable()
    _Cycle.finalised_on = []
    yield
    if not was:
        gc.disable()


def _garbage_made_on_a_thread(cycles: int) -> None:
    def work() -> None:
        for _ in range(cycles):
            _Cycle()
        # Containers enough to pass every generation's threshold many times over.
        junk = [[i] for i in range(200_000)]
        del junk

    thread = threading.Thread(target=work, name="background")
    thread.start()
    thread.join(timeout=60)
    assert not thread.is_alive()


def test_cycles_dropped_on_a_background_thread_are_collected_on_the_gui_thread(
    qapp: object, automatic_collection: None
) -> None:
    collector = GuiThreadCollector()
    collector.hold()
    try:
        assert not gc.isenabled()
        _garbage_made_on_a_thread(500)
        assert _Cycle.finalised_on == []  # nothing collected on the background thread
        collector.collect_due()  # the GUI thread's timer
        collector.collect_due()
        collector.collect_due()
    finally:
        collector.release()
    assert len(_Cycle.finalised_on) == 500
    assert set(_Cycle.finalised_on) == {threading.current_thread().name}


def test_without_the_hold_the_background_thread_collects_them_itself(
    automatic_collection: None,
) -> None:
    """The hazard the hold removes: the reference that makes the test above able to fail."""
    gc.collect()
    _garbage_made_on_a_thread(500)
    assert "background" in _Cycle.finalised_on


def test_the_last_release_gives_automatic_collection_back_as_it_was(
    qapp: object, automatic_collection: None
) -> None:
    first, second = GuiThreadCollector(), GuiThreadCollector()
    first.hold()
    second.hold()
    first.release()
    assert not gc.isenabled()  # a window is still up
    second.release()
    assert gc.isenabled()
    gc.disable()
    try:
        first.hold()
        first.release()
        assert not gc.isenabled()  # it was off before: stays off
    finally:
        gc.enable()


def test_a_young_generation_is_collected_when_its_count_passes_the_threshold(
    qapp: object, automatic_collection: None
) -> None:
    collector = GuiThreadCollector()
    collector.hold()
    try:
        gc.collect()
        assert collector.collect_due() == 0  # nothing due right after a collection
        for _ in range(gc.get_threshold()[0] + 10):
            _Cycle()
        assert collector.collect_due() > 0
    finally:
        collector.release()
