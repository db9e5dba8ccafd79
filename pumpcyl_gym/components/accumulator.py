"""Low-pressure diaphragm accumulator, adiabatic gas (Eq. 29), with hard stops.

The gas (pre-charge p0 at volume V0) follows p·Vg^N = p0·V0^N while the diaphragm is free,
i.e. for p0 <= p <= p0·r^N (r = max compression ratio). Below p0 the diaphragm rests on the oil-side
stop and above p0·r^N on the gas-side stop: there the gas volume is fixed (the hard-stop contact
pressure of Eq. 29 takes up the difference) and only the oil-air mixture in the port volume is
compliant. The node pressure is the state; its compliance is C(p) = −dVg/dp + V_port/B(p).
"""
from ..jit import njit


@njit(cache=True)
def gas_state(p, p0, v0, n, ratio):
    """(gas volume Vg(p) m³, −dVg/dp m³/Pa) from one power (Eq. 29 solved for Va, clipped to the hard
    stops, where the compliance is zero)."""
    if p <= p0:
        return v0, 0.0
    vg = v0 * (p0 / p) ** (1.0 / n)
    vmin = v0 / ratio
    if vg <= vmin:
        return vmin, 0.0
    return vg, vg / (n * p)


@njit(cache=True)
def gas_volume(p, p0, v0, n, ratio):
    """Gas volume Vg(p), m³ (Eq. 29 solved for Va, clipped to the hard stops)."""
    return gas_state(p, p0, v0, n, ratio)[0]


@njit(cache=True)
def gas_compliance(p, p0, v0, n, ratio):
    """−dVg/dp, m³/Pa: zero on the hard stops."""
    return gas_state(p, p0, v0, n, ratio)[1]


@njit(cache=True)
def gas_energy(p, p0, v0, n, ratio):
    """Energy stored in the gas relative to its pre-charge state, J: ∫ p dV over the compression."""
    vg = gas_volume(p, p0, v0, n, ratio)
    return p0 * v0 ** n / (n - 1.0) * (vg ** (1.0 - n) - v0 ** (1.0 - n))
