"""The rig's self-test (``hwm selftest``): loopback checks of the card's inputs and outputs, on
the simulated card or the real one (``selftest``). It may import ``rig.config`` and ``daq/``;
the CLI's command calls it, nothing else does."""
