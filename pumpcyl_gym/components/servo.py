"""Servo motor (PMSM) under closed-loop speed control, second order (Eq. 19), and its drive (Eq. 32)."""
from ..jit import njit


@njit(cache=True)
def speed_loop_accel(omega, omega_dot, command, bandwidth, damping):
    """d²ω/dt² = ωv²·u − 2ζv·ωv·dω/dt − ωv²·ω (Eq. 19), rad/s³."""
    return bandwidth * bandwidth * (command - omega) - 2.0 * damping * bandwidth * omega_dot


@njit(cache=True)
def electric_power(shaft_power, efficiency):
    """Electric power drawn from the supply (Eq. 32 with its swapped labels corrected), W.

    Motoring (shaft power > 0): P_shaft/η. Generating (< 0): P_shaft·η (negative: fed back).
    """
    if shaft_power > 0.0:
        return shaft_power / efficiency
    return shaft_power * efficiency
