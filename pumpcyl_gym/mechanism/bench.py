"""Horizontal test bench: a mass on a frictionless slide fixed to the rod (paper Sec. 3.5 uses 40 kg).

A user-supplied ``external_force(t, x, v) -> N`` (positive pushes the rod out) acts on the mass; it
is sampled once per mechanism step (zero-order hold) at the step's start.
"""
from __future__ import annotations

import math
from collections.abc import Callable

ForceFn = Callable[[float, float, float], float]


class Bench:
    name = "bench"

    def __init__(self, mass: float, external_force: ForceFn | None = None):
        if external_force is not None and not callable(external_force):
            raise TypeError(f"external_force must be a callable (t, x, v) -> N, got {external_force!r}")
        self.mass = float(mass)
        self.external_force = external_force
        self.disturbance = 0.0

    def reset(self, x0: float, payload_kg: float = 0.0, disturbance=None, **_):
        self.disturbance_fn = disturbance
        self.x, self.v = float(x0), 0.0

    def reduced_load(self, t: float, x: float, v: float):
        f = 0.0
        if self.external_force is not None:
            f = float(self.external_force(t, x, v))
            if not math.isfinite(f):
                raise ValueError(f"external_force({t}, {x}, {v}) returned {f!r}; it must be a finite force in N")
        if self.disturbance_fn is not None:
            f += self.disturbance_fn(t)
        return self.mass, f

    def advance(self, force: float, dt: float, x: float, v: float):
        """The slide is the rod: the stiff integrator already moved it exactly."""
        self.x, self.v = x, v
        return x, v

    def geometry(self):
        return {"kind": "bench", "x": self.x}
