"""Kinematic bicycle model of a car at parking speeds.

The state is integrated about the rear axle; ``centre_pose`` gives the geometric centre that the
rest of advtest (collision shapes, success test, records) uses. Pure numpy/math, no pymunk here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from advtest.scenario.layout import Pose, VehicleParams

#: Speed below which a car counts as stopped [m/s].
STOPPED_M_S = 0.05
#: Deceleration from rolling resistance when neither throttle nor brake acts [m/s^2].
ROLLING_DECEL_M_S2 = 0.3


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class VehicleState:
    """Mutable dynamic state of one car."""

    rear_x_m: float
    rear_y_m: float
    heading_rad: float
    speed_m_s: float = 0.0  # signed: negative when rolling backwards
    steer_rad: float = 0.0
    reverse: bool = False
    reverse_changes: int = 0
    yaw_rate_rad_s: float = 0.0
    accel_long_m_s2: float = 0.0
    accel_lat_m_s2: float = 0.0


class Vehicle:
    """A car driven by ``(throttle, brake, steer, reverse)`` actions.

    Args:
        params: Geometry and limits.
        start: Initial centre pose.
    """

    def __init__(self, params: VehicleParams, start: Pose) -> None:
        self.params = params
        d = params.rear_axle_to_centre_m
        self.state = VehicleState(
            rear_x_m=start.x_m - d * math.cos(start.heading_rad),
            rear_y_m=start.y_m - d * math.sin(start.heading_rad),
            heading_rad=start.heading_rad,
        )

    def centre_pose(self) -> Pose:
        """The geometric centre and heading."""
        s, d = self.state, self.params.rear_axle_to_centre_m
        return Pose(
            s.rear_x_m + d * math.cos(s.heading_rad),
            s.rear_y_m + d * math.sin(s.heading_rad),
            s.heading_rad,
        )

    def centre_xy(self) -> tuple[float, float]:
        """The geometric centre, without building a Pose."""
        s, d = self.state, self.params.rear_axle_to_centre_m
        return (
            s.rear_x_m + d * math.cos(s.heading_rad),
            s.rear_y_m + d * math.sin(s.heading_rad),
        )

    def step(self, throttle: float, brake: float, steer: float, reverse: bool, dt_s: float) -> None:
        """Advance the car by ``dt_s`` seconds under one action.

        Inputs are clipped to their ranges here, so any finite action is safe. Gear changes take
        effect at once (the count goes up by one); throttle then pushes in the new gear's
        direction, so a car still rolling the other way first decelerates.
        """
        p, s = self.params, self.state
        throttle = min(max(throttle, 0.0), 1.0)
        brake = min(max(brake, 0.0), 1.0)
        steer = min(max(steer, -1.0), 1.0)
        if reverse != s.reverse:
            s.reverse = reverse
            s.reverse_changes += 1

        target_steer = steer * p.max_steer_rad
        max_delta = p.max_steer_rate_rad_s * dt_s
        s.steer_rad += min(max(target_steer - s.steer_rad, -max_delta), max_delta)

        v = s.speed_m_s
        direction = -1.0 if s.reverse else 1.0
        accel = direction * throttle * p.max_accel_m_s2
        resist = brake * p.max_brake_m_s2 + (ROLLING_DECEL_M_S2 if throttle < 0.05 else 0.0)
        v_new = v + accel * dt_s
        # Braking and rolling resistance oppose motion but never reverse it.
        if v_new > 0.0:
            v_new = max(0.0, v_new - resist * dt_s)
        elif v_new < 0.0:
            v_new = min(0.0, v_new + resist * dt_s)
        v_new = min(max(v_new, -p.max_reverse_speed_m_s), p.max_speed_m_s)

        v_mid = 0.5 * (v + v_new)
        yaw_rate = v_mid * math.tan(s.steer_rad) / p.wheelbase_m
        heading_mid = s.heading_rad + 0.5 * yaw_rate * dt_s
        s.rear_x_m += v_mid * math.cos(heading_mid) * dt_s
        s.rear_y_m += v_mid * math.sin(heading_mid) * dt_s
        s.heading_rad = wrap_angle(s.heading_rad + yaw_rate * dt_s)
        s.accel_long_m_s2 = (v_new - v) / dt_s
        s.accel_lat_m_s2 = v_mid * yaw_rate
        s.yaw_rate_rad_s = yaw_rate
        s.speed_m_s = v_new
