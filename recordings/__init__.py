"""hwm-rig: recordings layer."""
