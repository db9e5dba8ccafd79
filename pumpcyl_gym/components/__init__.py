"""Hydraulic and electric components, each a set of numba-compiled scalar functions in SI units.

Every function cites the paper equation it implements (Zhang, Li, Minav, Actuators 2020, 9, 123).
"""
