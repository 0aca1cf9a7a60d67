"""The ground-station CLI: missions, fences, modes, telemetry, scenarios.

Imports sailcommon only; talks to the autopilot over MAVLink.
"""
