"""Mechanisms driven by the arm cylinder.

Each mechanism offers the same small interface to the hydraulic system:

- ``reset(x0, ...)``: place it at rod position x0 (m), at rest;
- ``reduced_load(t, x, v) -> (mass_kg, force_N, dF_dx, dF_dv)``: its inertia and external force
  reduced to the rod axis (force positive pushes the rod out) with the force's slopes in rod position
  (N/m) and velocity (N·s/m); the stiff integrator uses F + dF_dx·Δx + dF_dv·Δv over one mechanism
  step, so stiff loads (springs, dampers) are treated implicitly;
- ``advance(force_N, dt_s, x, v) -> (x, v)``: move it for dt under the average rod force and return
  the rod position and velocity it ends at.
"""
from .bench import Bench  # noqa: F401
from .excavator import ExcavatorArm  # noqa: F401
