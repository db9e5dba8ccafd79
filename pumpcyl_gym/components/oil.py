"""Oil with entrained (undissolved) air: effective bulk modulus, Eq. 20.

The extracted Eq. 20 is garbled, so it is derived here from the mixture volume at pressure p of a
sample that holds the volume V0 at the reference pressure p0, with air fraction X0 at p0::

    V(p) = V0 · [ (1 − X0) · exp(−(p − p0)/Bf) + X0 · (p0/p)^(1/N) ]

(liquid of constant bulk modulus Bf, air compressed polytropically with index N). Then

    B(p) = −V · dp/dV = [ (1 − X0)·E + X0·(p0/p)^(1/N) ] / [ (1 − X0)·E/Bf + X0/(N·p)·(p0/p)^(1/N) ],
    E = exp(−(p − p0)/Bf).

Limits (tested): X0 = 0 gives B = Bf exactly; B rises toward Bf as p grows; B → 0 as p → 0, so an
air-laden volume never reaches zero absolute pressure.
"""
import math

from ..jit import njit


@njit(cache=True)
def mixture_state(p, bf, x0, p0, n):
    """(B(p) in Pa, V(p)/V0) of the oil-air mixture at absolute pressure p (Pa): Eq. 20 and its volume
    law from one exponential and one power (the right-hand side needs both at every node)."""
    liquid = (1.0 - x0) * math.exp(-(p - p0) / bf)
    air = x0 * (p0 / p) ** (1.0 / n)
    rv = liquid + air
    return rv / (liquid / bf + air / (n * p)), rv


@njit(cache=True)
def bulk_modulus(p, bf, x0, p0, n):
    """Effective bulk modulus B(p) of the oil-air mixture (Eq. 20), Pa. p absolute, Pa."""
    return mixture_state(p, bf, x0, p0, n)[0]


@njit(cache=True)
def relative_volume(p, bf, x0, p0, n):
    """V(p)/V0 of a fixed mass of mixture (the volume law behind Eq. 20), dimensionless."""
    return mixture_state(p, bf, x0, p0, n)[1]
