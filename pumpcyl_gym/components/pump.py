"""Fixed-displacement pump/motor: flow with Hagen-Poiseuille leakage and friction torque, Eq. 21-23, 31.

Sign convention: a positive shaft speed moves oil from the `inlet` port to the `outlet` port.
Leakage (internal and external lumped, Eq. 22) flows from the higher to the lower port pressure.
Displacements enter per radian: V_rad = V_rev / (2π).
"""
import math

from ..jit import njit


@njit(cache=True)
def delivered_flow(omega, v_rad, k_hp, p_in, p_out):
    """Flow into the outlet port (Eq. 21-22): ω·V − KHP·(p_out − p_in), m³/s."""
    return omega * v_rad - k_hp * (p_out - p_in)


@njit(cache=True)
def friction_sign(omega, omega_smooth):
    """sgn(ω) of Eq. 23 smoothed as tanh(ω/omega_smooth), so the model stays Lipschitz at standstill."""
    return math.tanh(omega / omega_smooth)


@njit(cache=True)
def unit_torques(v_rad, dp, t0, k_tp, sign):
    """(shaft torque Eq. 31 divided by ω, friction torque Eq. 23) of a unit, N·m, given the smoothed
    sign of its speed (:func:`friction_sign`, shared by the units on one shaft). dp = p_out − p_in."""
    fr = (t0 + k_tp * abs(dp)) * sign
    return v_rad * dp + fr, fr


@njit(cache=True)
def friction_torque(omega, dp, t0, k_tp, omega_smooth):
    """Friction torque opposing rotation (Eq. 23), N·m: (T0 + KTP·|Δp|)·sgn(ω), sgn smoothed."""
    return unit_torques(0.0, dp, t0, k_tp, friction_sign(omega, omega_smooth))[1]


@njit(cache=True)
def shaft_torque(omega, v_rad, dp, t0, k_tp, omega_smooth):
    """Torque the shaft must supply (Eq. 31 divided by ω), N·m. dp = p_out − p_in."""
    return unit_torques(v_rad, dp, t0, k_tp, friction_sign(omega, omega_smooth))[0]
