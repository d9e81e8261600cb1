"""The one interface of a stage: what the runner calls for every block, in the stated order
(calibrate, speed, model, alarms, record, compare, display; docs/session.md).

A stage owns its state, takes what it needs from the block context, adds what it computes for
the stages after it, and reports events and trips by what it returns. ``trace_names`` are the
traces it adds to ``BlockContext.traces`` for the recording (known before the run: the
recording's layout). Adding a stage (a new trace, a new alarm quantity) is one module and one
line in the runner's list.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from rig.session.context import BlockContext, Report


class Stage(Protocol):
    @property
    def name(self) -> str: ...

    @property
    def trace_names(self) -> tuple[str, ...]: ...

    def process(self, block: BlockContext) -> Sequence[Report]: ...
