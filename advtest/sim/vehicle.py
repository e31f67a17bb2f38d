"""The bicycle model that drives each car, at parking speeds.

Each car is a pymunk rigid body (``advtest.sim.world``). Once per control period the car's
bicycle model reads the body's actual pose and speed, applies the driver's action (throttle,
brake, steering, gear) within the vehicle's limits and plans the *commanded* motion for the
period: the longitudinal speed ramps linearly from its current value to the period's end value,
and the yaw rate follows from the bicycle geometry. The world turns that command into the
velocity of a kinematic control body that pulls the car through force-bounded joints; contacts
with walls and other cars override it. Pure math here, no pymunk.

Limits (all honoured in every action combination, tested in ``tests/test_physics.py``):

- the commanded longitudinal acceleration is at most ``max_accel`` and the deceleration at most
  ``max_brake`` (brake, rolling resistance and throttle against the motion together);
- the steering angle moves at most ``max_steer_rate`` per second and stays within ``max_steer``;
- the speed stays within ``[-max_reverse_speed, max_speed]`` (only an impact or a push can take
  a car beyond it, and the next period brings it back at the braking limit).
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
    """Mutable state of one car (the pose is the rear axle's, as the bicycle model uses)."""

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


def longitudinal_accel(speed_m_s: float, throttle: float, brake: float, reverse: bool,
                       params: VehicleParams) -> float:
    """Commanded longitudinal acceleration [m/s^2] for one control period.

    Throttle pushes in the gear's direction (up to ``max_accel``); brake and rolling resistance
    oppose the motion. Every force that slows the car counts towards the one braking limit, so
    the deceleration never exceeds ``max_brake``; the result never reverses the motion by itself
    (a car that is stopped by braking stays stopped until throttle exceeds the brake).
    """
    direction = -1.0 if reverse else 1.0
    drive = direction * throttle * params.max_accel_m_s2
    rolling = ROLLING_DECEL_M_S2 if throttle < 0.05 else 0.0
    resist = brake * params.max_brake_m_s2 + rolling
    if abs(speed_m_s) < 1e-9:
        # From standstill: moves only when the drive beats the brake.
        net = abs(drive) - resist
        return math.copysign(min(net, params.max_accel_m_s2), drive) if net > 0.0 else 0.0
    motion = 1.0 if speed_m_s > 0.0 else -1.0
    along = motion * drive - resist  # acceleration along the motion
    along = min(max(along, -params.max_brake_m_s2), params.max_accel_m_s2)
    return motion * along


class Vehicle:
    """A car's driver model: ``(throttle, brake, steer, reverse)`` in, a commanded motion out.

    Args:
        params: Geometry and limits.
        start: Initial centre pose.
    """

    def __init__(self, params: VehicleParams, start: Pose) -> None:
        self.params = params
        #: ``params.rear_axle_to_centre_m``, read on every pose query (a property: kept here).
        self._d = d = params.rear_axle_to_centre_m
        self.state = VehicleState(
            rear_x_m=start.x_m - d * math.cos(start.heading_rad),
            rear_y_m=start.y_m - d * math.sin(start.heading_rad),
            heading_rad=start.heading_rad,
        )
        #: The planned speed at the start and end of the current control period [m/s].
        self.v_start_m_s = 0.0
        self.v_end_m_s = 0.0

    def centre_pose(self) -> Pose:
        """The geometric centre and heading."""
        s, d = self.state, self._d
        return Pose(
            s.rear_x_m + d * math.cos(s.heading_rad),
            s.rear_y_m + d * math.sin(s.heading_rad),
            s.heading_rad,
        )

    def centre_xy(self) -> tuple[float, float]:
        """The geometric centre, without building a Pose."""
        s, d = self.state, self._d
        return (
            s.rear_x_m + d * math.cos(s.heading_rad),
            s.rear_y_m + d * math.sin(s.heading_rad),
        )

    def set_centre(self, x_m: float, y_m: float, heading_rad: float) -> None:
        """Move the rear-axle pose so that the centre is at ``(x_m, y_m)`` (synced from physics)."""
        d = self._d
        s = self.state
        s.heading_rad = wrap_angle(heading_rad)
        s.rear_x_m = x_m - d * math.cos(s.heading_rad)
        s.rear_y_m = y_m - d * math.sin(s.heading_rad)

    def command(self, throttle: float, brake: float, steer: float, reverse: bool,
                dt_s: float) -> None:
        """Plan the next ``dt_s`` seconds under one action (inputs clipped to their ranges).

        Gear changes take effect at once (the count goes up by one); throttle then pushes in the
        new gear's direction, so a car still rolling the other way first decelerates.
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
        # Outside the speed limits (after a push): brake back at the limit.
        if v > p.max_speed_m_s:
            v_new = max(p.max_speed_m_s, v - p.max_brake_m_s2 * dt_s)
        elif v < -p.max_reverse_speed_m_s:
            v_new = min(-p.max_reverse_speed_m_s, v + p.max_brake_m_s2 * dt_s)
        else:
            a = longitudinal_accel(v, throttle, brake, reverse, p)
            v_new = v + a * dt_s
            if v > 0.0 and a < 0.0:
                v_new = max(v_new, 0.0)  # decelerating never reverses the motion
            elif v < 0.0 and a > 0.0:
                v_new = min(v_new, 0.0)
            v_new = min(max(v_new, -p.max_reverse_speed_m_s), p.max_speed_m_s)
            if abs(v_new) < 1e-9:
                v_new = 0.0
        self.v_start_m_s, self.v_end_m_s = v, v_new

    def yaw_rate(self, speed_m_s: float) -> float:
        """Bicycle yaw rate [rad/s] at a rear-axle speed under the current steering angle."""
        return speed_m_s * math.tan(self.state.steer_rad) / self.params.wheelbase_m

    def step(self, throttle: float, brake: float, steer: float, reverse: bool, dt_s: float) -> None:
        """Advance the car kinematically by ``dt_s`` (no physics: for planners and probes).

        Same command as the world applies, integrated in closed form about the rear axle; the
        world's rigid bodies follow this path exactly while nothing touches them.
        """
        self.command(throttle, brake, steer, reverse, dt_s)
        s = self.state
        v, v_new = self.v_start_m_s, self.v_end_m_s
        v_mid = 0.5 * (v + v_new)
        yaw_rate = self.yaw_rate(v_mid)
        heading_mid = s.heading_rad + 0.5 * yaw_rate * dt_s
        s.rear_x_m += v_mid * math.cos(heading_mid) * dt_s
        s.rear_y_m += v_mid * math.sin(heading_mid) * dt_s
        s.heading_rad = wrap_angle(s.heading_rad + yaw_rate * dt_s)
        s.accel_long_m_s2 = (v_new - v) / dt_s
        s.accel_lat_m_s2 = v_mid * yaw_rate
        s.yaw_rate_rad_s = yaw_rate
        s.speed_m_s = v_new
