"""DPC pump network (paper Fig. 1b, Fig. 3): pump A (accumulator -> A) and pump B (B -> accumulator)
on one shaft. The DPC's anti-cavitation check valves are the shared valve network of ``model.py``
with pilot ratio 0.
"""
from numba import njit

from ..components import pump
from . import layout as L


@njit(cache=True)
def pumps(pa, pb, pacc, omega, P):
    """Branch flows B→A, accumulator→A, accumulator→B (m³/s at the upstream density), shaft torque
    N·m, friction and leakage losses W."""
    # a positive shaft speed extends the cylinder through both units (Eq. 21-22)
    q_a = pump.delivered_flow(omega, P[L.VRAD1], P[L.K1], pacc, pa)      # accumulator -> A
    q_b = pump.delivered_flow(omega, P[L.VRAD2], P[L.K2], pb, pacc)      # B -> accumulator
    torque = (pump.shaft_torque(omega, P[L.VRAD1], pa - pacc, P[L.T01], P[L.KTP1], P[L.OMEGA_SMOOTH])
              + pump.shaft_torque(omega, P[L.VRAD2], pacc - pb, P[L.T02], P[L.KTP2], P[L.OMEGA_SMOOTH]))
    loss_fric = omega * (pump.friction_torque(omega, pa - pacc, P[L.T01], P[L.KTP1], P[L.OMEGA_SMOOTH])
                         + pump.friction_torque(omega, pacc - pb, P[L.T02], P[L.KTP2], P[L.OMEGA_SMOOTH]))
    loss_leak = P[L.K1] * (pa - pacc) ** 2 + P[L.K2] * (pacc - pb) ** 2
    return 0.0, q_a, -q_b, torque, loss_fric, loss_leak
