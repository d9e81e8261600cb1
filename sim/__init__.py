"""hwm-rig: sim layer."""
