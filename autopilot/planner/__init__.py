"""Receding-horizon planners: the seed paper's (constant speed) and the wind-aware polar planner.

Both are pure: `plan(request) -> Plan`, a function of the start state, the
wind estimate, the goal and the obstacles, with a CasADi solver built once
per planner and called repeatedly. They import sailcommon only.
"""
