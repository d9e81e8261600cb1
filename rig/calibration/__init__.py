"""The sensors' calibrations and their history: a channel's offset and scale, a tare at rest
or a two-point calibration, and the append-only history on disk that says which calibration is
in force for a card (``history``). It may import ``rig.config`` (the channels a rig file names)
and ``daq/``; nothing of the session, the replay or the CLI."""
