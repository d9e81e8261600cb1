"""Data acquisition: the NI USB-6251 through nidaqmx, and a simulated card built on the rig
model."""

from daq.block import Block

__all__ = ["Block"]
