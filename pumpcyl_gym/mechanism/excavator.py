"""Front attachment of a micro-excavator (boom, arm, bucket) as pymunk rigid bodies.

Geometry (all in :class:`~pumpcyl_gym.params.ExcavatorParams`, machine plane, metres, origin at the
boom foot pivot, x forward, y up):

- base: static; boom pivoted on it and held by its locked cylinder (a pymunk PinJoint of fixed length);
- arm: pivoted at the boom tip T; the arm cylinder acts between its barrel pin C on the boom and its
  rod-eye pin R on the arm's rear lever; extending it rotates the arm in (toward the machine);
- bucket (+ payload): pivoted at the arm tip and held by its locked cylinder (PinJoint).

Masses are the paper's Table 2; each link is a slender body with its centre of gravity at
``cog_fraction`` (45 %) of its length. The payload is a point mass at the bucket's centre of gravity. Gravity makes the load
switch sign mid-stroke: with the cylinder retracted the arm is out in front of the boom tip and its
weight helps extension (Q1); past the vertical below the boom tip it opposes extension (Q2); on the
way back it first helps retraction (Q3) and then opposes it (Q4).

Coupling with the hydraulics. With boom and bucket locked the attachment has one degree of freedom,
the arm angle θ, tied to the rod position by the cylinder length L(θ) = L0 + x. That degree of
freedom is stiffly coupled to the oil (hydraulic eigenfrequencies ~10-100 Hz, faster at the end
stops), so it is integrated together with the hydraulics by the implicit solver, in reduced
coordinates that are exact for the rigid one-degree-of-freedom linkage (Lagrange's equation)::

    m(x)·ẍ + ½·m'(x)·ẋ² = F_rod + F_load(x),   m(x) = I_T / (dL/dθ)²,   F_load = τ_T / (dL/dθ)

with I_T and τ_T the inertia and the gravity/disturbance torque of the arm + bucket + payload about
T, read from the pymunk bodies (:meth:`reduced_load`). pymunk holds the bodies, joints and payload;
after each mechanism step the bodies are posed at the integrator's rod state and pymunk's solver is
stepped with the rod force between the pins, so its joint impulses give the reaction forces in the
locked cylinders and pivots (:meth:`joint_reactions`).
"""
from __future__ import annotations

import math

import pymunk

from ..params import ModelParams

G = 9.80665  # m/s², standard gravity


def _rot(v, angle):
    c, s = math.cos(angle), math.sin(angle)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1])


def _slender_moment(mass, length):
    return mass * length ** 2 / 12.0


class ExcavatorArm:
    name = "excavator"

    def __init__(self, params: ModelParams):
        self.p = params.excavator
        self.stroke = params.cylinder.stroke
        self.space = None
        self.disturbance_fn = None
        self.disturbance_force = 0.0

    # --- geometry of the arm cylinder -------------------------------------------------------------
    def _boom_frame(self, boom_angle):
        e = (math.cos(boom_angle), math.sin(boom_angle))
        return e, (-e[1], e[0])

    def _barrel_pin(self, boom_angle):
        e, n = self._boom_frame(boom_angle)
        a, b = self.p.arm_cylinder_base_offset
        return (a * e[0] + b * n[0], a * e[1] + b * n[1])

    def _boom_tip(self, boom_angle):
        e, _ = self._boom_frame(boom_angle)
        return (self.p.boom_length * e[0], self.p.boom_length * e[1])

    def _length_and_rate(self, theta):
        """Cylinder length L(θ) (m) and dL/dθ (m/rad) at absolute arm angle θ (boom as set at reset)."""
        t, c = self._tip, self._barrel
        r = _rot(self.p.arm_lever, theta)
        dx, dy = t[0] + r[0] - c[0], t[1] + r[1] - c[1]
        length = math.hypot(dx, dy)
        return length, (-r[1] * dx + r[0] * dy) / length

    def arm_angle_for(self, x, boom_angle):
        """Absolute arm angle (rad) at rod position x: root of L(θ) = L0 + x on the working branch
        (extending rotates the arm in, θ decreasing)."""
        self._tip, self._barrel = self._boom_tip(boom_angle), self._barrel_pin(boom_angle)
        target = self.p.arm_cylinder_retracted_length + x
        t, c = self._tip, self._barrel
        away = math.atan2(t[1] - c[1], t[0] - c[0]) - math.atan2(self.p.arm_lever[1], self.p.arm_lever[0])
        lo, hi = away, away + math.pi  # L decreases monotonically from lo to hi
        lmax, lmin = self._length_and_rate(lo)[0], self._length_and_rate(hi)[0]
        if not (lmin <= target <= lmax):
            raise ValueError(f"rod position x = {x} m needs a cylinder length {target:.3f} m outside the "
                             f"reachable {lmin:.3f}..{lmax:.3f} m of this geometry")
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if self._length_and_rate(mid)[0] > target:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def _solve_angle(self, x):
        """θ(x) by Newton's method from the current angle (deterministic, a few iterations)."""
        target = self.p.arm_cylinder_retracted_length + x
        theta = self.theta
        for _ in range(8):
            length, rate = self._length_and_rate(theta)
            step = (length - target) / rate
            theta -= step
            if abs(step) < 1e-13:
                break
        return theta

    # --- pymunk model -----------------------------------------------------------------------------
    def reset(self, x0: float, payload_kg: float = 0.0, boom_angle=None, bucket_angle=None,
              disturbance=None):
        """Build the pymunk model at rod position x0 (m), at rest, with a payload (kg) in the bucket.

        `disturbance`: optional callable t -> N, a vertical force at the bucket tip (positive up).
        """
        p = self.p
        self.boom_angle = p.boom_angle if boom_angle is None else float(boom_angle)
        self.bucket_rel = p.bucket_angle if bucket_angle is None else float(bucket_angle)
        self.payload = float(payload_kg)
        self.disturbance_fn = disturbance
        self.theta = self.arm_angle_for(x0, self.boom_angle)
        self.omega = 0.0
        self.t = 0.0
        self.disturbance_force = 0.0
        self._build()

    def _build(self):
        p = self.p
        space = pymunk.Space()
        space.gravity = (0.0, -G)
        space.iterations = int(p.joint_solver_iterations)
        base = space.static_body

        def body(mass, moment, length, angle, position):
            b = pymunk.Body(mass, moment)
            # pymunk keeps the centre of gravity fixed when it is changed: set it before the pose
            b.center_of_gravity = (p.cog_fraction * length, 0.0)
            b.angle = angle
            b.position = position
            return b

        boom = body(p.boom_mass, _slender_moment(p.boom_mass, p.boom_length), p.boom_length, self.boom_angle,
                    (0.0, 0.0))
        arm = body(p.arm_mass, _slender_moment(p.arm_mass, p.arm_length), p.arm_length, self.theta, self._tip)
        bucket = body(p.bucket_mass + self.payload, _slender_moment(p.bucket_mass, p.bucket_length),
                      p.bucket_length, self.theta + self.bucket_rel, arm.local_to_world((p.arm_length, 0.0)))
        boom_rod = boom.local_to_world(p.boom_cylinder_rod)
        self.joints = {
            "boom_foot": pymunk.PivotJoint(base, boom, (0.0, 0.0)),
            "boom_cylinder": pymunk.PinJoint(base, boom, p.boom_cylinder_base, boom.world_to_local(boom_rod)),
            "arm_pivot": pymunk.PivotJoint(boom, arm, arm.position),
            "bucket_pivot": pymunk.PivotJoint(arm, bucket, bucket.position),
            "bucket_cylinder": pymunk.PinJoint(arm, bucket, p.bucket_cylinder_base, p.bucket_cylinder_rod),
        }
        space.add(boom, arm, bucket, *self.joints.values())
        self.space, self.boom, self.arm, self.bucket = space, boom, arm, bucket
        self.barrel_local = boom.world_to_local(self._barrel)
        self.lever_local = tuple(p.arm_lever)
        self.tip_local = (p.bucket_length, 0.0)
        self._pose(self.theta, self.omega)

    def _pose(self, theta, omega):
        """Place the bodies at arm angle θ (rad) and angular velocity ω (rad/s); boom at rest."""
        tx, ty = self._tip
        self.boom.angle, self.boom.position = self.boom_angle, (0.0, 0.0)
        self.boom.velocity, self.boom.angular_velocity = (0.0, 0.0), 0.0
        arm, bucket = self.arm, self.bucket
        arm.angle, arm.position = theta, self._tip
        tip = _rot((self.p.arm_length, 0.0), theta)
        bucket.angle, bucket.position = theta + self.bucket_rel, (tx + tip[0], ty + tip[1])
        for b in (arm, bucket):
            g = b.local_to_world(b.center_of_gravity)
            b.angular_velocity = omega
            b.velocity = (-omega * (g[1] - ty), omega * (g[0] - tx))
        self.theta, self.omega = theta, omega

    def rod_state(self):
        """Rod position x (m, from retracted) and velocity (m/s) measured between the two pins."""
        c = self.boom.local_to_world(self.barrel_local)
        r = self.arm.local_to_world(self.lever_local)
        dx, dy = r[0] - c[0], r[1] - c[1]
        length = math.hypot(dx, dy)
        vc = self.boom.velocity_at_world_point(c)
        vr = self.arm.velocity_at_world_point(r)
        rate = ((vr[0] - vc[0]) * dx + (vr[1] - vc[1]) * dy) / length
        return length - self.p.arm_cylinder_retracted_length, rate

    def reduced_load(self, t: float, x: float, v: float):
        """Inertia (kg), load force (N, + pushes the rod out) of the attachment reduced to the rod, and
        the load's slopes in x and v (zero: gravity changes little over a mechanism step).

        m = I_T/(dL/dθ)², F = τ_T/(dL/dθ) − ½·(dm/dx)·v² (virtual work and Lagrange's equation); I_T
        and τ_T (gravity and the bucket-tip disturbance) about the boom tip T, from the pymunk bodies.
        """
        tx, ty = self._tip
        theta = self.theta
        _, dl = self._length_and_rate(theta)
        inertia = torque = 0.0
        for body in (self.arm, self.bucket):
            g = body.local_to_world(body.center_of_gravity)
            rx, ry = g[0] - tx, g[1] - ty
            inertia += body.moment + body.mass * (rx * rx + ry * ry)
            torque -= body.mass * G * rx
        self.disturbance_force = 0.0 if self.disturbance_fn is None else float(self.disturbance_fn(t))
        if self.disturbance_force:
            tip = self.bucket.local_to_world(self.tip_local)
            torque += (tip[0] - tx) * self.disturbance_force
        eps = 1e-4  # rad, central difference of dL/dθ for m'(x)
        d2l = (self._length_and_rate(theta + eps)[1] - self._length_and_rate(theta - eps)[1]) / (2 * eps)
        dm_dx = -2.0 * inertia * d2l / dl ** 4
        return inertia / (dl * dl), torque / dl - 0.5 * dm_dx * v * v, 0.0, 0.0

    def advance(self, force: float, dt: float, x: float, v: float):
        """Pose the bodies at the rod state (x, v) reached by the integrator, then step pymunk's solver
        for dt with the rod force (N, + pushes out) between the pins to update the joint reactions."""
        theta = self._solve_angle(x)
        self._pose(theta, v / self._length_and_rate(theta)[1])
        c = self.boom.local_to_world(self.barrel_local)
        r = self.arm.local_to_world(self.lever_local)
        dx, dy = r[0] - c[0], r[1] - c[1]
        length = math.hypot(dx, dy)
        f = (force * dx / length, force * dy / length)
        self.arm.apply_force_at_world_point(f, r)
        self.boom.apply_force_at_world_point((-f[0], -f[1]), c)
        if self.disturbance_force:
            self.bucket.apply_force_at_world_point((0.0, self.disturbance_force),
                                                   self.bucket.local_to_world(self.tip_local))
        self.space.step(dt)
        self.t += dt
        self._pose(theta, self.omega)
        return x, v

    def joint_reactions(self) -> dict:
        """Magnitude of the force (N) carried by each joint in the last pymunk step."""
        dt = self.space.current_time_step or 1.0
        return {name: j.impulse / dt for name, j in self.joints.items()}

    # --- pickling: rebuild the pymunk space from the mechanism's own state ----------------------------
    def __getstate__(self):
        state = self.__dict__.copy()
        for k in ("space", "boom", "arm", "bucket", "joints"):
            state.pop(k, None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        if state.get("theta") is not None and "_tip" in state:
            self._build()

    def geometry(self):
        """World points for drawing: boom foot, boom tip, bucket pivot, bucket tip, cylinder pins."""
        w = lambda b, p: tuple(b.local_to_world(p))
        return {
            "kind": "excavator",
            "boom": [(0.0, 0.0), tuple(self.arm.position)],
            "arm": [w(self.arm, self.lever_local), tuple(self.arm.position), tuple(self.bucket.position)],
            "bucket": [tuple(self.bucket.position), w(self.bucket, self.tip_local)],
            "cylinder": [w(self.boom, self.barrel_local), w(self.arm, self.lever_local)],
            "payload": self.payload,
        }
