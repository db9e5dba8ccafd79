"""Han's tracking differentiator (TD) in the discrete ``fhan`` form (paper Sec. 3.4, ref. [32]).

The TD shapes a position reference v(t) into a transient x1 = xTD (m) and its derivative
x2 = vTD (m/s) that a plant with bounded acceleration can follow::

    fh   = fhan(x1 - v, x2, r, h0)
    x1  <- x1 + h * x2
    x2  <- x2 + h * fh

``r`` (m/s²) is the speed factor: the largest acceleration of the transient. ``h`` (s) is the sample
time and ``h0 >= h`` (s) the filter factor; ``h0 = h`` is the time-optimal discrete law, a larger
``h0`` smooths more. For a step the response reaches the target without overshoot.
"""

from __future__ import annotations

import math


def _sign(a: float) -> float:
    return 1.0 if a > 0.0 else (-1.0 if a < 0.0 else 0.0)


def fhan(x1: float, x2: float, r: float, h0: float) -> float:
    """Han's discrete time-optimal synthesis function (Han 2009, IEEE TIE 56(3), Eq. 19), m/s²."""
    d = r * h0 * h0
    a0 = h0 * x2
    y = x1 + a0
    a1 = math.sqrt(d * (d + 8.0 * abs(y)))
    a2 = a0 + _sign(y) * (a1 - d) / 2.0
    sy = (_sign(y + d) - _sign(y - d)) / 2.0
    a = (a0 + y - a2) * sy + a2
    sa = (_sign(a + d) - _sign(a - d)) / 2.0
    return -r * (a / d - _sign(a)) * sa - r * _sign(a)


class TrackingDifferentiator:
    """Discrete TD; ``step(v)`` returns (xTD m, vTD m/s) after one sample of ``h`` s."""

    def __init__(self, r: float, h: float, h0: float | None = None):
        if r <= 0 or h <= 0:
            raise ValueError(f"TD needs r > 0 (got {r}) and h > 0 (got {h})")
        self.r = float(r)
        self.h = float(h)
        self.h0 = float(h if h0 is None else h0)
        if self.h0 < self.h:
            raise ValueError(f"TD filter factor h0 = {self.h0} s must be >= the sample time h = {self.h} s")
        self.x1 = 0.0
        self.x2 = 0.0

    def reset(self, x1: float = 0.0, x2: float = 0.0) -> None:
        self.x1, self.x2 = float(x1), float(x2)

    def step(self, v: float) -> tuple[float, float]:
        fh = fhan(self.x1 - float(v), self.x2, self.r, self.h0)
        self.x1 += self.h * self.x2
        self.x2 += self.h * fh
        return self.x1, self.x2
