"""PID on the position error with output saturation, anti-windup and bumpless gain switching.

Units: error e in m, output in rpm. ``kp`` rpm/m, ``ki`` rpm/(m·s), ``kd`` rpm/(m/s).
The integral is stored in output units (rpm), so a change of ``ki`` alone does not bump the output;
``set_gains`` also moves the integral by the change of the P and D terms (bumpless transfer).
Anti-windup by conditional integration: the integral is frozen while the total command (feedforward
plus PID) is saturated and the error would drive it further into saturation; it is also clamped to
``integral_limit`` rpm.
"""

from __future__ import annotations


class PID:
    def __init__(self, dt: float, u_max: float, derivative_tau: float, integral_limit: float,
                 kp: float = 0.0, ki: float = 0.0, kd: float = 0.0):
        if dt <= 0 or u_max <= 0 or derivative_tau < 0 or integral_limit < 0:
            raise ValueError("PID needs dt > 0, u_max > 0, derivative_tau >= 0, integral_limit >= 0")
        self.dt, self.u_max = float(dt), float(u_max)
        self.tau, self.i_lim = float(derivative_tau), float(integral_limit)
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0  # rpm
        self.e_prev: float | None = None
        self.d = 0.0  # filtered de/dt, m/s
        self.e = 0.0

    def set_gains(self, kp: float, ki: float, kd: float, bumpless: bool = True) -> None:
        """Switch gains; with ``bumpless`` the PID output is continuous across the switch."""
        if bumpless and self.e_prev is not None:
            self.integral += (self.kp - kp) * self.e + (self.kd - kd) * self.d
            self.integral = max(-self.i_lim, min(self.i_lim, self.integral))
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)

    def output(self) -> float:
        """Current PID term, rpm (no saturation)."""
        return self.kp * self.e + self.integral + self.kd * self.d

    def step(self, e: float, u_ff: float = 0.0) -> tuple[float, float]:
        """Advance one sample with error ``e`` (m); returns (saturated total rpm, PID term rpm)."""
        if self.e_prev is None:
            self.e_prev = e
        # first-order filtered derivative, backward Euler: tau*d' + d = de/dt
        self.d = (self.tau * self.d + (e - self.e_prev)) / (self.tau + self.dt)
        self.e_prev = self.e = e
        u_pd = self.kp * e + self.kd * self.d
        u_trial = u_ff + u_pd + self.integral
        saturated = abs(u_trial) >= self.u_max
        pushing_out = (u_trial > 0) == (self.ki * e > 0)
        if not (saturated and pushing_out):
            self.integral += self.ki * e * self.dt
            self.integral = max(-self.i_lim, min(self.i_lim, self.integral))
        u_pid = u_pd + self.integral
        u = max(-self.u_max, min(self.u_max, u_ff + u_pid))
        return u, u_pid
