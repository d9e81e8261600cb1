"""hwm-rig: gui layer."""
