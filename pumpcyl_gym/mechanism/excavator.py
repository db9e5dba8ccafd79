"""Front attachment of a micro-excavator (boom, arm, bucket) as pymunk rigid bodies.

Geometry (all in :class:`~pumpcyl_gym.params.ExcavatorParams`, machine plane, metres, origin at the
boom foot pivot, x forward, y up):

- base: static; boom pivoted on it and held by its locked cylinder (a pymunk PinJoint of fixed length);
- arm: pivoted at the boom tip; the arm cylinder acts between its barrel pin on the boom and its
  rod-eye pin on the arm's rear lever; extending it rotates the arm in (toward the machine);
- bucket (+ payload): pivoted at the arm tip and held by its locked cylinder (PinJoint).

Masses are the paper's Table 2; each link is a slender body with its centre of gravity at 45 % of
its length (bucket: 45 % of its pivot-to-tip length). The payload is a point mass at the bucket's
centre of gravity. Gravity makes the load switch sign mid-stroke: with the cylinder retracted the
arm is out in front of the boom tip and its weight helps extension (Q1); past the vertical below
the boom tip it opposes extension (Q2), and on the way back it first helps retraction (Q3) and then
opposes it (Q4).

Coupling with the hydraulics: over each mechanism step the stiff hydraulic integrator moves the rod
with the mechanism's inertia and gravity load reduced to the rod axis (:meth:`reduced_load`, from the
pymunk bodies); then pymunk steps the multibody under the average rod force of that step
(:meth:`advance`), and is projected back onto the rod state of the integrator (:meth:`_project`).
"""
from __future__ import annotations

import math

import pymunk

from ..params import ModelParams

G = 9.80665  # m/s², standard gravity
COG_FRACTION = 0.45  # centre of gravity along each link from its proximal pivot (assumption)
SOLVER_ITERATIONS = 30  # pymunk constraint iterations: the locked joints stay rigid to < 1 µm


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

    # --- geometry ---------------------------------------------------------------------------------
    def _boom_frame(self, boom_angle):
        e = (math.cos(boom_angle), math.sin(boom_angle))
        n = (-e[1], e[0])
        return e, n

    def _barrel_pin(self, boom_angle):
        e, n = self._boom_frame(boom_angle)
        a, b = self.p.arm_cylinder_base_offset
        return (a * e[0] + b * n[0], a * e[1] + b * n[1])

    def _boom_tip(self, boom_angle):
        e, _ = self._boom_frame(boom_angle)
        return (self.p.boom_length * e[0], self.p.boom_length * e[1])

    def cylinder_length(self, arm_angle, boom_angle):
        """Pin-to-pin length of the arm cylinder for an absolute arm angle, m."""
        t = self._boom_tip(boom_angle)
        r = _rot(self.p.arm_lever, arm_angle)
        c = self._barrel_pin(boom_angle)
        return math.hypot(t[0] + r[0] - c[0], t[1] + r[1] - c[1])

    def arm_angle_for(self, x, boom_angle):
        """Absolute arm angle (rad) at rod position x: the root of L(θ) = L0 + x on the working branch.

        The working branch is where extending rotates the arm in (θ decreasing, clockwise).
        """
        target = self.p.arm_cylinder_retracted_length + x
        # the lever points from the boom tip; L is maximal when the lever points away from the barrel pin
        t, c = self._boom_tip(boom_angle), self._barrel_pin(boom_angle)
        away = math.atan2(t[1] - c[1], t[0] - c[0]) - math.atan2(self.p.arm_lever[1], self.p.arm_lever[0])
        lo, hi = away, away + math.pi  # L decreases from lo to hi
        lmax, lmin = self.cylinder_length(lo, boom_angle), self.cylinder_length(hi, boom_angle)
        if not (lmin <= target <= lmax):
            raise ValueError(f"rod position x = {x} m needs a cylinder length {target:.3f} m outside the "
                             f"reachable {lmin:.3f}..{lmax:.3f} m of this geometry")
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if self.cylinder_length(mid, boom_angle) > target:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    # --- pymunk model -----------------------------------------------------------------------------
    def reset(self, x0: float, payload_kg: float = 0.0, boom_angle=None, bucket_angle=None,
              disturbance=None):
        """Build the pymunk space at rod position x0 (m), at rest, with a payload (kg) in the bucket.

        `disturbance`: optional callable t -> N, a vertical force at the bucket tip (positive up).
        """
        p = self.p
        boom_angle = p.boom_angle if boom_angle is None else float(boom_angle)
        bucket_angle = p.bucket_angle if bucket_angle is None else float(bucket_angle)
        arm_angle = self.arm_angle_for(x0, boom_angle)
        self.boom_angle, self.bucket_rel = boom_angle, bucket_angle
        self.payload = float(payload_kg)
        self.disturbance_fn = disturbance

        space = pymunk.Space()
        space.gravity = (0.0, -G)
        space.iterations = SOLVER_ITERATIONS
        base = space.static_body

        boom = pymunk.Body(p.boom_mass, _slender_moment(p.boom_mass, p.boom_length))
        # pymunk keeps the centre of gravity fixed when it is changed: set it before angle and position
        boom.center_of_gravity = (COG_FRACTION * p.boom_length, 0.0)
        boom.angle = boom_angle
        boom.position = (0.0, 0.0)

        arm = pymunk.Body(p.arm_mass, _slender_moment(p.arm_mass, p.arm_length))
        arm.center_of_gravity = (COG_FRACTION * p.arm_length, 0.0)
        arm.angle = arm_angle
        arm.position = self._boom_tip(boom_angle)

        bucket_total = p.bucket_mass + self.payload
        bucket = pymunk.Body(bucket_total, _slender_moment(p.bucket_mass, p.bucket_length))
        bucket.center_of_gravity = (COG_FRACTION * p.bucket_length, 0.0)
        bucket.angle = arm_angle + bucket_angle
        bucket.position = arm.local_to_world((p.arm_length, 0.0))

        # locked boom cylinder: from a base pin below and behind the boom foot to mid-boom
        boom_cyl_base = (0.15, -0.35)
        boom_cyl_rod = boom.local_to_world((0.45 * p.boom_length, -0.12))
        # locked bucket cylinder: from the arm's top near its pivot to the bucket's rear lever
        bucket_cyl_base = arm.local_to_world((0.15, 0.12))
        bucket_cyl_rod = bucket.local_to_world((-0.08, 0.10))
        joints = [
            pymunk.PivotJoint(base, boom, (0.0, 0.0)),
            pymunk.PinJoint(base, boom, boom_cyl_base, boom.world_to_local(boom_cyl_rod)),
            pymunk.PivotJoint(boom, arm, arm.position),
            pymunk.PivotJoint(arm, bucket, bucket.position),
            pymunk.PinJoint(arm, bucket, arm.world_to_local(bucket_cyl_base), bucket.world_to_local(bucket_cyl_rod)),
        ]
        space.add(boom, arm, bucket, *joints)
        self.space, self.boom, self.arm, self.bucket = space, boom, arm, bucket
        self.barrel_local = boom.world_to_local(self._barrel_pin(boom_angle))
        self.lever_local = tuple(p.arm_lever)
        self.tip_local = (p.bucket_length, 0.0)
        self._cog = (tuple(arm.center_of_gravity), tuple(bucket.center_of_gravity))
        self.t = 0.0
        self.disturbance_force = 0.0
        self.max_projection = 0.0

    @staticmethod
    def _world(body, local):
        """body.local_to_world without pymunk's wrapper overhead (hot path), m."""
        px, py = body.position
        c, s = math.cos(body.angle), math.sin(body.angle)
        return px + c * local[0] - s * local[1], py + s * local[0] + c * local[1]

    def _pins(self):
        """Boom tip T, barrel pin C, rod-eye pin R (world, m), cylinder length L (m), dL/dθ (m/rad)."""
        t = tuple(self.arm.position)
        c = self._world(self.boom, self.barrel_local)
        r = self._world(self.arm, self.lever_local)
        dx, dy = r[0] - c[0], r[1] - c[1]
        length = math.hypot(dx, dy)
        dl = (-(r[1] - t[1]) * dx + (r[0] - t[0]) * dy) / length
        return t, c, r, length, dl

    def rod_state(self):
        """Rod position x (m, from retracted) and velocity (m/s) measured between the two pins."""
        t, c, r, length, _ = self._pins()
        dx, dy = r[0] - c[0], r[1] - c[1]
        vc = self.boom.velocity_at_world_point(c)
        vr = self.arm.velocity_at_world_point(r)
        rate = ((vr[0] - vc[0]) * dx + (vr[1] - vc[1]) * dy) / length
        return length - self.p.arm_cylinder_retracted_length, rate

    def reduced_load(self, t: float, x: float, v: float):
        """Inertia (kg) and gravity + disturbance force (N, + pushes out) of the arm reduced to the rod.

        The arm and the locked bucket rotate as one rigid body about the boom tip T:
        m_eff = I_T / (dL/dθ)², F = τ_T / (dL/dθ) − ½·(dm_eff/dx)·v² (virtual work and Lagrange's
        equation), τ_T the torque of gravity and of the disturbance about T.
        """
        arm, bucket = self.arm, self.bucket
        (tx, ty), c, r, _, dl = self._pins()
        inertia = 0.0
        torque = 0.0
        for body in (arm, bucket):
            g = self._world(body, self._cog[body is bucket])
            rx, ry = g[0] - tx, g[1] - ty
            inertia += body.moment + body.mass * (rx * rx + ry * ry)
            torque += -body.mass * G * rx
        self.disturbance_force = 0.0 if self.disturbance_fn is None else float(self.disturbance_fn(t))
        if self.disturbance_force:
            tip = self._world(bucket, self.tip_local)
            torque += (tip[0] - tx) * self.disturbance_force
        # Lagrange: m(x)·ẍ + ½·m'(x)·ẋ² = F, with m' from dL/dθ at θ ± ε (rigid rotation of the lever)
        m_eff = inertia / (dl * dl)
        eps = 1e-4
        rx, ry = r[0] - tx, r[1] - ty
        dls = []
        for sgn in (-1.0, 1.0):
            cs, sn = math.cos(sgn * eps), math.sin(sgn * eps)
            qx, qy = tx + cs * rx - sn * ry - c[0], ty + sn * rx + cs * ry - c[1]
            dls.append((-(cs * ry + sn * rx) * qx + (cs * rx - sn * ry) * qy) / math.hypot(qx, qy))
        dm_dx = -2.0 * inertia * (dls[1] - dls[0]) / (2 * eps) / dl ** 4
        return m_eff, torque / dl - 0.5 * dm_dx * v * v

    def advance(self, force: float, dt: float, x: float, v: float):
        """Step pymunk for dt with the rod force (N, + pushes out) between the pins; return (x, v).

        The hydraulic integrator owns the actuated degree of freedom (it is stiffly coupled to the
        oil): after the pymunk step the arm-bucket assembly is rotated about the boom tip onto the
        integrator's rod position x and velocity v. The correction is the difference between two
        integrations of the same force over one step (a few µm; ``max_projection`` records it).
        """
        _, c, r, length, _ = self._pins()
        dx, dy = r[0] - c[0], r[1] - c[1]
        fx, fy = force * dx / length, force * dy / length
        self.arm.apply_force_at_world_point((fx, fy), r)
        self.boom.apply_force_at_world_point((-fx, -fy), c)
        if self.disturbance_force:
            self.bucket.apply_force_at_world_point((0.0, self.disturbance_force),
                                                   self.bucket.local_to_world(self.tip_local))
        self.space.step(dt)
        self.t += dt
        self._project(x, v)
        return x, v

    def _project(self, x: float, v: float):
        """Rotate arm and bucket rigidly about the boom tip so that the rod is at (x, v)."""
        xp, vp = self.rod_state()
        (tx, ty), _, _, _, dl = self._pins()
        dtheta = (x - xp) / dl
        domega = (v - vp) / dl
        self.max_projection = max(self.max_projection, abs(x - xp))
        cs, sn = math.cos(dtheta), math.sin(dtheta)
        for body in (self.arm, self.bucket):
            px, py = body.position[0] - tx, body.position[1] - ty
            body.angle += dtheta
            body.position = (tx + cs * px - sn * py, ty + sn * px + cs * py)
            g = self._world(body, self._cog[body is self.bucket])
            body.angular_velocity += domega
            body.velocity = (body.velocity[0] - domega * (g[1] - ty), body.velocity[1] + domega * (g[0] - tx))

    def geometry(self):
        """World points for drawing: boom foot, boom tip, bucket pivot, bucket tip, cylinder pins."""
        w = lambda b, p: tuple(b.local_to_world(p))  # noqa: E731
        return {
            "kind": "excavator",
            "boom": [(0.0, 0.0), tuple(self.arm.position)],
            "arm": [w(self.arm, self.lever_local), tuple(self.arm.position), tuple(self.bucket.position)],
            "bucket": [tuple(self.bucket.position), w(self.bucket, self.tip_local)],
            "cylinder": [w(self.boom, self.barrel_local), w(self.arm, self.lever_local)],
            "payload": self.payload,
        }
