"""The pump-controlled cylinder as one system: circuit (SPC or DPC) + cylinder + servo + mechanism.

Numerics (see ``circuits/integrator.py``):
- the hydraulics, the piston, the seal friction, the valve poppets and the servo loop form one stiff
  ODE integrated by ROS2 with step ``numerics.integration_step`` (default 0.25 ms);
- the mechanism enters that ODE through its inertia and load reduced to the rod axis, refreshed every
  ``numerics.mechanism_step`` (default 1 ms); after each such step the mechanism itself (pymunk for
  the excavator) is stepped under the average rod force of the step and kept on the rod state of
  the stiff integrator, which owns the actuated degree of freedom. The volume and energy books
  therefore close on the integrator's own states.
"""
from __future__ import annotations

import math

import numpy as np

from .circuits import CIRCUITS, integrator, pack
from .circuits import layout as L
from .components import accumulator as acc
from .params import ModelParams, ParameterError


class PumpCylinderSystem:
    """State, parameters and time stepping of one circuit driving one mechanism."""

    def __init__(self, circuit: str, params: ModelParams, mechanism):
        if circuit not in CIRCUITS:
            raise ValueError(f"circuit {circuit!r} is not one of {sorted(CIRCUITS)}")
        self.circuit = circuit
        self.kind = CIRCUITS[circuit]
        self.params = params
        self.mechanism = mechanism
        self.P = pack.pack(params, self.kind)
        self.y = np.zeros(L.NY)
        self.book = np.zeros(L.NG)
        self.u = np.zeros(L.NU)
        self.t = 0.0
        self.cavitation_clamps = 0

    # --- initial state ----------------------------------------------------------------------------
    def accumulator_pressure_at(self, x: float) -> float:
        """Accumulator pressure (Pa) with the rod at x, from the oil charge at full retraction (Eq. 29)."""
        a = self.params.accumulator
        oil = a.oil_volume_at_retracted - (self.params.area_a - self.params.area_b) * x
        if oil < 0.0:
            raise ParameterError(f"accumulator.oil_volume_at_retracted = {a.oil_volume_at_retracted} m³ is "
                                 f"too small: the accumulator runs dry before x = {x} m")
        gas = a.volume - oil
        if oil == 0.0:
            return a.precharge_pressure
        return a.precharge_pressure * (a.volume / gas) ** a.polytropic_index

    def reset(self, x0: float, **mechanism_options):
        """Start at rest at rod position x0 (m) with the pressures in static equilibrium with the load."""
        self.mechanism.reset(x0, **mechanism_options)
        m_mech, f_ext, _, _ = self.mechanism.reduced_load(0.0, x0, 0.0)
        aa, ab = self.params.area_a, self.params.area_b
        p_low = self.accumulator_pressure_at(x0)
        # the low-pressure chamber sits at accumulator pressure, the other one holds the load:
        # pA·AA − pB·AB + F_ext = 0 (friction is zero at rest with relaxed bristles)
        if f_ext <= 0.0:
            pb, pa = p_low, (p_low * ab - f_ext) / aa
        else:
            pa, pb = p_low, (p_low * aa + f_ext) / ab
        relief = self.params.valve.relief_cracking_pressure
        if max(pa, pb) >= relief:
            raise ParameterError(f"the static load {f_ext:.0f} N needs {max(pa, pb) / 1e5:.0f} bar, above the "
                                 f"relief cracking pressure {relief / 1e5:.0f} bar: reduce payload or loads")
        self.y[:] = 0.0
        self.y[L.X], self.y[L.PA], self.y[L.PB], self.y[L.PACC] = x0, pa, pb, p_low
        self.book[:] = 0.0
        self.t = 0.0
        self.cavitation_clamps = 0
        self.u[:] = (0.0, m_mech + self.params.cylinder.piston_rod_mass, f_ext, 0.0, 0.0, x0, 0.0)

    # --- stepping ---------------------------------------------------------------------------------
    def step(self, motor_speed_cmd: float, duration: float) -> int:
        """Advance by `duration` seconds with the motor speed command (rad/s) held. Returns clamps."""
        nm = self.params.numerics
        n_mech = max(1, math.ceil(duration / nm.mechanism_step - 1e-9))
        dt_mech = duration / n_mech
        n_sub = max(1, math.ceil(dt_mech / nm.integration_step - 1e-9))
        h = dt_mech / n_sub
        y, u, mech, m_rod = self.y, self.u, self.mechanism, self.params.cylinder.piston_rod_mass
        clamps = 0
        for _ in range(n_mech):
            x0, v0 = y[L.X], y[L.V]
            m_mech, f_ext, k_x, c_v = mech.reduced_load(self.t, x0, v0)
            u[:] = (motor_speed_cmd, m_mech + m_rod, f_ext, k_x, c_v, x0, v0)
            clamps += integrator.advance(y, self.P, u, self.kind, h, n_sub, self.book)
            # average force the rod exerts on the mechanism over the step (rod inertia excluded)
            f_ext_mean = f_ext + 0.5 * (k_x * (y[L.X] - x0) + c_v * (y[L.V] - v0))
            f_rod = m_mech * (y[L.V] - v0) / dt_mech - f_ext_mean
            mech.advance(f_rod, dt_mech, y[L.X], y[L.V])
            self.t += dt_mech
        self.cavitation_clamps += clamps
        return clamps

    # --- outputs ----------------------------------------------------------------------------------
    def instantaneous(self):
        """(dy/dt, bookkeeping rates, electric power W) at the current state."""
        return integrator.evaluate(self.y, self.P, self.u, self.kind)

    @property
    def hydraulic_force(self) -> float:
        return self.y[L.PA] * self.params.area_a - self.y[L.PB] * self.params.area_b

    def books(self) -> dict:
        """Bookkeeping integrals since reset by name (J or m³)."""
        return {name: float(self.book[i]) for i, name in enumerate(L.BOOK_NAMES)}

    def gas_energy(self) -> float:
        a = self.params.accumulator
        return acc.gas_energy(self.y[L.PACC], a.precharge_pressure, a.volume, a.polytropic_index,
                              a.max_compression_ratio)
