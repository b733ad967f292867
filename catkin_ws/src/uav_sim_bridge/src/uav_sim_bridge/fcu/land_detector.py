"""PX4's land detector in miniature, and the control phase it gates.

Phases: ``idle`` (disarmed, or armed on the ground with the motors at idle), ``fly`` (the position or attitude
controller drives the motors), ``contact`` (touchdown: thrust ramps to idle before "landed"). Heights are of the
landing gear above the ground (m), velocities map ENU (m/s). The host (the flight controller) carries out what a
change means (home, mission, auto-disarm).
"""
from __future__ import annotations

import math
from typing import Optional, Protocol

from ..vehicle import VehicleState

LIFTOFF_HEIGHT = 0.15  # m above the resting height: the land detector reports "in air"
CONTACT_HEIGHT = 0.08  # m above the resting height counted as touching the ground
CONTACT_VZ = 0.25  # m/s
CONTACT_DEBOUNCE = 0.15  # s
THRUST_CUT_TIME = 0.3  # s: thrust ramps to idle after ground contact (PX4 limits thrust during landing)
LANDED_DEBOUNCE = 0.25  # s of stillness at idle thrust before "landed"
STILL_XY = 0.5  # m/s
STILL_RATE = 0.5  # rad/s


class LandDetectorHost(Protocol):
    def set_landed(self, landed: bool, t: float) -> None: ...
    def spool_up(self, t: float, yaw: float) -> None: ...


class LandDetector:
    """Landed state (None until the first update) and the control phase."""

    def __init__(self) -> None:
        self.landed: Optional[bool] = None
        self.landed_since = 0.0
        self.still_timer = 0.0
        self.contact_timer = 0.0
        self.contact_t0 = 0.0
        self.contact_thrust0 = 0.0
        self.phase = "idle"
        self.tko_t0 = -math.inf  # sim time of the last spool-up (the smooth-takeoff ramp starts there)

    def forget(self) -> None:
        """The vehicle was moved: decide afresh on the next update."""
        self.landed = None
        self.still_timer = 0.0
        self.contact_timer = 0.0

    def initialise(self, t: float, hag: float, vz: float, armed: bool) -> None:
        self.landed = hag < CONTACT_HEIGHT and abs(vz) < CONTACT_VZ
        self.landed_since = t
        if armed:
            self.phase = "idle" if self.landed else "fly"

    @staticmethod
    def is_still(st: VehicleState) -> bool:
        vx, vy, vz = st.velocity
        return (abs(vz) < CONTACT_VZ and vx * vx + vy * vy < STILL_XY * STILL_XY
                and sum(w * w for w in st.angular_velocity) < STILL_RATE * STILL_RATE)

    def disarmed_step(self, t: float, dt: float, hag: float, still: bool, host: LandDetectorHost) -> None:
        self.phase = "idle"
        if self.landed:
            if hag > LIFTOFF_HEIGHT:  # e.g. the simulator moved the vehicle
                host.set_landed(False, t)
        elif hag < CONTACT_HEIGHT and still:
            self.still_timer += dt
            if self.still_timer >= LANDED_DEBOUNCE:
                host.set_landed(True, t)
        else:
            self.still_timer = 0.0

    def armed_step(self, t: float, dt: float, st: VehicleState, hag: float, climb: bool, still: bool,
                   vsp_z: float, thrust: float, yaw: float, host: LandDetectorHost) -> None:
        """climb: the mode asks to lift off; vsp_z: the vertical velocity setpoint (m/s); thrust: N."""
        vz = st.velocity[2]
        if self.phase == "idle":
            if climb:
                self.phase = "fly"
                self.tko_t0 = t
                host.spool_up(t, yaw)
        elif self.phase == "fly":
            if self.landed:
                if hag > LIFTOFF_HEIGHT or vz > 0.3:
                    host.set_landed(False, t)
                elif not climb:
                    self.phase = "idle"
            elif hag < CONTACT_HEIGHT and abs(vz) < CONTACT_VZ and vsp_z < -0.02:
                self.contact_timer += dt
                if self.contact_timer >= CONTACT_DEBOUNCE:
                    self.phase = "contact"
                    self.contact_t0 = t
                    self.contact_thrust0 = thrust
                    self.still_timer = 0.0
            else:
                self.contact_timer = 0.0
        if self.phase == "contact":
            self._contact_step(t, dt, hag, vz, climb, still, host)

    def _contact_step(self, t: float, dt: float, hag: float, vz: float, climb: bool, still: bool,
                      host: LandDetectorHost) -> None:
        if climb or hag > LIFTOFF_HEIGHT or abs(vz) > 2.0 * CONTACT_VZ:
            self.phase = "fly"  # not on the ground after all, or asked to climb again
            self.contact_timer = 0.0
        elif t - self.contact_t0 >= THRUST_CUT_TIME and still:
            self.still_timer += dt
            if self.still_timer >= LANDED_DEBOUNCE:
                host.set_landed(True, t)
                self.phase = "idle"
        else:
            self.still_timer = 0.0

    def contact_thrust(self, t: float) -> float:
        """Touchdown: the thrust at contact ramped to zero over THRUST_CUT_TIME (N)."""
        frac = max(0.0, 1.0 - (t - self.contact_t0) / THRUST_CUT_TIME)
        return self.contact_thrust0 * frac
