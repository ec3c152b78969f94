"""The virtual bench: simulated devices behind the rig's serial protocol (no host-side code)."""
