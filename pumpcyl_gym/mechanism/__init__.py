"""Mechanisms driven by the arm cylinder.

Each mechanism offers the same small interface to the hydraulic system:

- ``reset(x0, ...)``: place it at rod position x0 (m), at rest;
- ``reduced_load(t, x, v) -> (mass_kg, force_N)``: its inertia and external force reduced to the rod
  axis (force positive pushes the rod out), used by the stiff integrator over one mechanism step;
- ``advance(force_N, dt_s, x, v) -> (x, v)``: move it for dt under the average rod force and return
  the rod position and velocity it ends at.
"""
from .bench import Bench  # noqa: F401
from .excavator import ExcavatorArm  # noqa: F401
