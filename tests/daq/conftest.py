"""Shared helpers for the daq tests: the rig's configuration (the suite's conftest fails any test
that leaks a thread)."""

from __future__ import annotations

from daq import (
    AcquisitionConfig,
    AnalogInputChannel,
    AnalogOutput,
    DigitalOutput,
    Heartbeat,
    SpeedInput,
)

RIG_CHANNELS = (
    AnalogInputChannel("lvdt_x", "ai0", "differential", 5.0),
    AnalogInputChannel("lvdt_y", "ai1", "differential", 5.0),
    AnalogInputChannel("spring_right", "ai2", "differential", 5.0),
    AnalogInputChannel("spring_left", "ai3", "differential", 5.0),
    AnalogInputChannel("damper_0", "ai4", "differential", 5.0),
    AnalogInputChannel("damper_1", "ai5", "differential", 5.0),
    AnalogInputChannel("damper_2", "ai6", "differential", 5.0),
)


def rig_config(
    sample_rate_hz: float = 2000.0,
    *,
    speed: SpeedInput | None = None,
    block_size: int | None = None,
    samples_per_channel: int | None = None,
    heartbeat: Heartbeat | None = None,
    enable: DigitalOutput | None = None,
) -> AcquisitionConfig:
    return AcquisitionConfig(
        channels=RIG_CHANNELS,
        sample_rate_hz=sample_rate_hz,
        block_size=block_size,
        speed_input=speed if speed is not None else SpeedInput(kind="tach"),
        speed_setpoint=AnalogOutput("ao0", volts_per_rpm=0.01),
        drive_enable=enable if enable is not None else DigitalOutput("port0/line0"),
        samples_per_channel=samples_per_channel,
        heartbeat=heartbeat,
    )
