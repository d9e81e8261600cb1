"""What the measurement says, computed from arrays alone: the comparison of measured and model
forces per revolution, the steady holds and the run-up curve (``comparison``), the reductions
over revolutions (``segments``), and the drum's speed from a tach, a monitor voltage or the
orbit (``speed/``). It may import numpy, scipy and ``sim/``; it imports no other package of
``rig/`` (no session, no configuration, no CLI), so a recording, a live run and a fit reduce
their samples by the same code."""
