"""The FMUs of the plant and the flight controller (docs/fmi.md): packaging and a small master."""
