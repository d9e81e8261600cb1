"""The rig's self-test (``hwm selftest``): checks of the card's inputs and outputs, on the
simulated card or the real one. ``selftest`` runs them in order (versions, which device, its
limits, the channels, the acquisition, the recorder); ``selftest_run`` holds one run's checks and
the cards it opened; ``selftest_sensors`` judges the drum at rest and each sensor then;
``selftest_loopback`` the loopback wires and the provoked overflow. It may import ``rig.config``,
``rig.calibration`` and ``daq/``; the CLI's command calls it, nothing else does."""
