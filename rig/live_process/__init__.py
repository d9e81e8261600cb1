"""The live window's run in a process of its own: the session and its recorder run in a child
process (``worker``), the window talks to it through ``LiveProcess`` (``proxy``) and reads its
display ring from shared memory (``shared_ring``). A window that freezes, or spins in Python
holding its own interpreter's lock, then cannot slow acquisition or the recording
(docs/gui.md, "Threads or a process")."""

from rig.live_process.proxy import LiveProcess, exit_reason
from rig.live_process.shared_ring import SharedRing

__all__ = ["LiveProcess", "SharedRing", "exit_reason"]
