"""The autopilot's inner loop as pure functions: heading controller and sail law.

Imports sailcommon only (and numpy/scipy), so the simulator's polar tool and
in-process closed-loop runs can use exactly the code that flies the boat.
"""
