"""Contracts shared by sitl, autopilot and groundstation: parameters, frames, units.

Imports nothing of the three programs (checked by tests/test_architecture.py).
"""
