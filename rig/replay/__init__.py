"""A recording played again through the session: opening it with the rig and calibration it
asks for (``opening``), the run collected as it plays (``capture``), and a run read from what a
recording stores without playing it (``stored_run``). It may import ``rig.session`` and the
packages below it (``rig.calibration``, ``rig.config``, ``rig.analysis``), ``recordings/`` and
``daq/``; not the figures that draw it, nor the CLI."""
