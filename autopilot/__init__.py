"""The vehicle: estimation, guidance, planning and control, behind MAVLink.

Imports sailcommon only; never sitl (it must fly a real boat).
"""
