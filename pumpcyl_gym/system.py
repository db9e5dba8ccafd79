"""The pump-controlled cylinder as one system: circuit (SPC or DPC) + cylinder + servo + mechanism.

Numerics (see ``circuits/integrator.py``):
- the hydraulics, the piston, the seal friction, the valve poppets and the servo loop form one stiff
  ODE integrated by ROS2 with step ``numerics.integration_step`` (default 0.25 ms);
- the mechanism enters that ODE through its inertia and load reduced to the rod axis, evaluated at
  every integrator stage from constants read from the mechanism at reset (``circuits/linkage.py``);
  the load disturbance (and a bench user load, linearised) is held over each
  ``numerics.mechanism_step`` (default 2.5 ms). One agent step is one compiled call
  (``circuits/stepping.py``) unless a Python load must be evaluated per mechanism step. The
  mechanism (pymunk for the excavator) is told the rod state after each agent step and poses its
  bodies on demand; the stiff integrator owns the actuated degree of freedom, so the volume and
  energy books close on the integrator's own states.
"""
from __future__ import annotations

import math

import numpy as np

from .circuits import get_circuit, integrator, linkage, pack, stepping
from .circuits import layout as L
from .components import accumulator as acc
from .components import cylinder as cyl
from .jit import njit
from .params import ModelParams, ParameterError

FAILURES = (None, "cavitation", "end_stop")  # what ended a step, by failure code


@njit(cache=True)
def failure_code(end_stop_holds, clamps):
    """The failure code (index of ``FAILURES``) of a step from its new end-stop holds and its cavitation
    clamps: an end-stop hold outranks a clamp (also called by the envs' compiled step)."""
    return 2 if end_stop_holds > 0 else 1 if clamps > 0 else 0


class PumpCylinderSystem:
    """State, parameters and time stepping of one circuit driving one mechanism."""

    def __init__(self, circuit: str, params: ModelParams, mechanism):
        spec = get_circuit(circuit)  # unknown names raise
        self.circuit = circuit
        self.kind = spec.kind        # the compiled pump-network dispatch (model.rhs)
        self.params = params
        self.mechanism = mechanism
        self.P = pack.pack(params, spec)
        self.y = np.zeros(L.NY)
        self.book = np.zeros(L.NG)
        self.u = np.zeros(L.NU)
        self.t = 0.0
        self.cavitation_clamps = 0
        self.failure = None          # what ended the last step: None, "cavitation" or "end_stop"
        self.p_elec = 0.0            # electric power at the current state, W
        self.dist = np.zeros(4)      # the disturbance pulse for the compiled step (linkage.pulse)
        self._dist_fn = None         # a disturbance only Python can evaluate (not a SmoothPulse)
        self._plan = (None, 1, 1.0, 1, 1.0)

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
        mech = self.mechanism
        mech.reset(x0, **mechanism_options)
        u = self.u
        u[:] = 0.0
        u[L.U_MASS] = mech.rod_axis_mass + self.params.cylinder.piston_rod_mass
        u[L.LINKAGE] = mech.linkage_vector()
        u[L.U_SERVO_EXACT] = 1.0 if self.params.numerics.exact_servo else 0.0
        u[L.U_X0] = x0
        fn = mech.disturbance_fn
        self._dist_fn = None
        self.dist[:] = (0.0, 0.0, 0.0, 0.0)
        if fn is not None:
            if hasattr(fn, "pulse_vector"):
                self.dist[:] = fn.pulse_vector()
            else:
                self._dist_fn = fn
        u[L.U_FD] = self._disturbance(0.0)
        if mech.python_load:
            _, u[L.U_FEXT], _, _ = mech.reduced_load(0.0, x0, 0.0)
        f_ext = u[L.U_FEXT] + linkage.reduced_load(x0, 0.0, u)[1]
        aa, ab = self.params.area_a, self.params.area_b
        p_low = self.accumulator_pressure_at(x0)
        # the low-pressure chamber sits at accumulator pressure, the other one holds the load:
        # (pA − p_atm)·AA − (pB − p_atm)·AB + F_ext = 0 (friction is zero at rest with relaxed bristles);
        # f_rest is the net force with both chambers at p_low, whose sign picks the holding chamber
        f_rest = f_ext + (p_low - self.params.cylinder.ambient_pressure) * (aa - ab)
        if f_rest <= 0.0:
            pb, pa = p_low, p_low - f_rest / aa
        else:
            pa, pb = p_low, p_low + f_rest / ab
        relief = self.params.valve.relief_cracking_pressure
        if max(pa, pb) >= relief:
            raise ParameterError(f"the static load {f_ext:.0f} N needs {max(pa, pb) / 1e5:.0f} bar, above the "
                                 f"relief cracking pressure {relief / 1e5:.0f} bar: reduce payload or loads")
        self.y[:] = 0.0
        self.y[L.X], self.y[L.PA], self.y[L.PB], self.y[L.PACC] = x0, pa, pb, p_low
        self.book[:] = 0.0
        self.t = 0.0
        self.cavitation_clamps = 0
        self.failure = None
        self.p_elec = float(integrator.evaluate(self.y, self.P, u, self.kind)[2])

    def _disturbance(self, t: float) -> float:
        if self._dist_fn is not None:
            return float(self._dist_fn(t))
        return float(linkage.pulse(t, self.dist))

    # --- stepping ---------------------------------------------------------------------------------
    @property
    def compiled(self) -> bool:
        """Whether a step is one compiled call (no load or disturbance only Python can evaluate)."""
        return not self.mechanism.python_load and self._dist_fn is None

    def bind(self, y, P, u, book, dist) -> None:
        """Work on the given arrays from now on (a row of a batch), the current values copied into them."""
        y[:], P[:], u[:], book[:], dist[:] = self.y, self.P, self.u, self.book, self.dist
        self.y, self.P, self.u, self.book, self.dist = y, P, u, book, dist

    def step_plan(self, duration: float):
        """(n_mech, dt_mech, n_sub, h) for an agent step of `duration` s, cached per duration."""
        if self._plan[0] != duration:
            nm = self.params.numerics
            n_mech = max(1, math.ceil(duration / nm.mechanism_step - 1e-9))
            dt_mech = duration / n_mech
            n_sub = max(1, math.ceil(dt_mech / nm.integration_step - 1e-9))
            self._plan = (duration, n_mech, dt_mech, n_sub, dt_mech / n_sub)
        return self._plan[1:]

    def step(self, motor_speed_cmd: float, duration: float) -> int:
        """Advance by `duration` seconds with the motor speed command (rad/s) held.

        Returns the number of cavitation clamps; ``failure`` names what ended the step ("end_stop": the
        piston held at the end-stop allowance, "cavitation", or None). If a Python load or disturbance
        raises, the system is restored to its state at the start of the step before the exception
        propagates.
        """
        n_mech, dt_mech, n_sub, h = self.step_plan(duration)
        y, u = self.y, self.u
        holds = self.book[L.END_STOP_HOLDS]
        if self.compiled:
            u[L.U_CMD] = motor_speed_cmd
            clamps, t, f_rod, p_elec = stepping.advance_steps(
                y, self.P, u, self.kind, h, n_sub, n_mech, dt_mech, self.t, self.dist, self.book)
            self.t, self.p_elec = t, p_elec
        else:  # a Python load or disturbance: one compiled call per mechanism step
            snapshot = (y.copy(), u.copy(), self.book.copy(), self.t, self.p_elec)
            try:
                u[L.U_CMD] = motor_speed_cmd
                clamps, f_rod = self._python_load_steps(n_mech, dt_mech, n_sub, h)
            except BaseException:
                y[:], u[:], self.book[:] = snapshot[:3]
                self.t, self.p_elec = snapshot[3:]
                raise
        failure = FAILURES[failure_code(self.book[L.END_STOP_HOLDS] - holds, clamps)]
        self.settle(self.t, self.p_elec, self.cavitation_clamps + clamps, failure, f_rod, dt_mech)
        return clamps

    def settle(self, t: float, p_elec: float, cavitation_clamps: int, failure, f_rod: float, dt_mech: float):
        """The end of a step done on this system's arrays (by :meth:`step` or a batch kernel): time s,
        electric power W, clamps since reset, failure, and the mechanism told the rod state (rod force N
        of the last mechanism step of dt_mech s)."""
        self.t, self.p_elec, self.cavitation_clamps, self.failure = t, p_elec, cavitation_clamps, failure
        self.mechanism.sync(self.y[L.X], self.y[L.V], t, f_rod, self.u[L.U_FD], dt_mech)

    def _python_load_steps(self, n_mech, dt_mech, n_sub, h):
        """The mechanism steps of one agent step, the Python load or disturbance evaluated at the start
        of each. Returns (cavitation clamps, last rod force N)."""
        y, u, mech = self.y, self.u, self.mechanism
        clamps = 0
        dist = self.dist if self._dist_fn is None else np.array([0.0, 0.0, 0.0, -1.0])  # -1: constant
        for _ in range(n_mech):
            if mech.python_load:
                _, u[L.U_FEXT], u[L.U_KX], u[L.U_CV] = mech.reduced_load(self.t, y[L.X], y[L.V])
            if self._dist_fn is not None:
                dist[0] = self._disturbance(self.t)
            c, self.t, f_rod, self.p_elec = stepping.advance_steps(
                y, self.P, u, self.kind, h, n_sub, 1, dt_mech, self.t, dist, self.book)
            clamps += c
        return clamps, f_rod

    # --- outputs ----------------------------------------------------------------------------------
    def instantaneous(self):
        """(dy/dt, bookkeeping rates, electric power W) at the current state."""
        return integrator.evaluate(self.y, self.P, self.u, self.kind)

    @property
    def hydraulic_force(self) -> float:
        """Force of the oil and the atmosphere on the rod, N, + pushes out (``cylinder.rod_force``)."""
        p = self.params
        return float(cyl.rod_force(self.y[L.PA], self.y[L.PB], p.area_a, p.area_b, p.cylinder.ambient_pressure))

    def books(self) -> dict:
        """Bookkeeping integrals since reset by name (J or m³)."""
        return {name: float(self.book[i]) for i, name in enumerate(L.BOOK_NAMES)}

    def gas_energy(self) -> float:
        a = self.params.accumulator
        return acc.gas_energy(self.y[L.PACC], a.precharge_pressure, a.volume, a.polytropic_index,
                              a.max_compression_ratio)
