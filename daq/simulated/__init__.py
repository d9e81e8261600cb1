"""The simulated card: a virtual rig built on the model (``virtual_rig``: drive, sensors,
wiring), the card that paces and digitises it (``card``), and its loopback outputs for a
self-test (``loopback``). It may import ``sim/`` and the rest of ``daq/``; nothing of ``daq/``
outside this package imports it except ``daq.cards`` and ``daq``'s lazy names, so importing
``daq`` for the NI card loads neither it nor the model."""
