"""Data files shipped with the autopilot (the reference boat polar)."""
