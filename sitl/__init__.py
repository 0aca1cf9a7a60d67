"""The software-in-the-loop simulator: the 6-DoF boat model and its world.

Imports sailcommon only; never the autopilot or the ground station.
"""
