"""The drum's speed from what a block carries: a tach counter, the drive's speed monitor, or
the LVDT orbit (its angle, its order), with the running means these estimates keep
(``estimate``, ``rolling``). It may import numpy, scipy and ``sim/``, and nothing of ``rig/``
outside ``rig.analysis``."""
