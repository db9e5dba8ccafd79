"""Fixed-displacement pump/motor: flow with Hagen-Poiseuille leakage and friction torque, Eq. 21-23, 31.

Sign convention: a positive shaft speed moves oil from the `inlet` port to the `outlet` port.
Leakage (internal and external lumped, Eq. 22) flows from the higher to the lower port pressure.
Displacements enter per radian: V_rad = V_rev / (2π).
"""
import math

from numba import njit


@njit(cache=True)
def delivered_flow(omega, v_rad, k_hp, p_in, p_out):
    """Flow into the outlet port (Eq. 21-22): ω·V − KHP·(p_out − p_in), m³/s."""
    return omega * v_rad - k_hp * (p_out - p_in)


@njit(cache=True)
def friction_torque(omega, dp, t0, k_tp, omega_smooth):
    """Friction torque opposing rotation (Eq. 23), N·m: (T0 + KTP·|Δp|)·sgn(ω).

    sgn is smoothed as tanh(ω/omega_smooth) so the model stays Lipschitz at standstill.
    """
    return (t0 + k_tp * abs(dp)) * math.tanh(omega / omega_smooth)


@njit(cache=True)
def shaft_torque(omega, v_rad, dp, t0, k_tp, omega_smooth):
    """Torque the shaft must supply (Eq. 31 divided by ω), N·m. dp = p_out − p_in."""
    return v_rad * dp + friction_torque(omega, dp, t0, k_tp, omega_smooth)
