"""LuGre seal friction of the cylinder (Eq. 26; the paper identified, not published, its parameters).

    dz/dt = v − σ0·|v|/g(v)·z,   g(v) = Fc + (Fs − Fc)·exp(−(v/vs)²),
    F_fr = scale·(σ0·z + σ1·dz/dt + σ2·v)
z is the mean bristle deflection (m); F_fr opposes motion (positive for v > 0).
"""
import math

from ..jit import njit


@njit(cache=True)
def lugre(v, z, fc, fs, vs, sigma0, sigma1, sigma2, scale):
    """Returns (dz/dt in m/s, friction force in N)."""
    if fs <= 0.0:  # no Coulomb or static friction: pure viscous, the bristles stay where they are
        return 0.0, scale * sigma2 * v
    g = fc + (fs - fc) * math.exp(-(v / vs) ** 2)
    zdot = v - sigma0 * abs(v) / g * z
    return zdot, scale * (sigma0 * z + sigma1 * zdot + sigma2 * v)
