"""PX4 commander's half of the flight controller: mode intention, arming checks, links and failsafes, STATUSTEXT.

FlightController inherits from :class:`PX4Commander`. As in PX4 v1.16, a mode change sets the *intended* mode
(UserModeIntention.cpp: always accepted while disarmed; armed, only a mode that can run) and the failsafe state
machine (:mod:`.failsafe`) decides the mode flown. Arming runs the health and arming checks whatever the force flag
(Commander.cpp arm(): a command from outside always runs them); a mode that prevents arming (RTL, Land), OFFBOARD
without a setpoint, POSCTL / ALTCTL without manual control, AUTO.MISSION without a valid mission and, with
NAV_DLL_ACT set, no GCS are refused with PX4's text. Refusals carry ``temporary`` (PX4's
MAV_RESULT_TEMPORARILY_REJECTED). The texts PX4 sends as STATUSTEXT keep its wording and trailing tab; they queue
in :meth:`texts_since` (eight deep, as PX4's mavlink_log queue).
"""
from __future__ import annotations

import math
from collections import deque
from typing import Deque, List, Optional, Tuple

from .failsafe import ACTION_MODES, Action, Conditions, Decision, Failsafe, RC_IN_MODE_DISABLED
from .links import GCS_HEARTBEAT_TIMEOUT, LinkClock, LinkTimer
from .mission import infeasible_reason
from . import modes
from .modes import MANUAL_MODES, PREVENTS_ARMING, PX4_MODE_NAMES, UNSUPPORTED_PX4_MODES, FlightMode

SEVERITY_CRITICAL, SEVERITY_WARNING, SEVERITY_INFO = 2, 4, 6  # MAV_SEVERITY (mavros StatusText has the same)
TEXT_QUEUE = 8  # PX4's mavlink_log uORB queue: a consumer that falls further behind loses the oldest
RC_IN_MODE_RC_ONLY = 0  # COM_RC_IN_MODE 0: RC only, a MAVLink joystick is not manual control
REJECT_TEXT_PERIOD = 1.0  # s: printRejectMode says it at most once a second
NO_GCS = "no connection to the ground control station (NAV_DLL_ACT > 0)"


class Refusal(str):
    """Why a request was refused; ``temporary`` when PX4 answers MAV_RESULT_TEMPORARILY_REJECTED (the vehicle's
    state is at fault, the same request may pass later) rather than MAV_RESULT_DENIED."""

    temporary: bool

    def __new__(cls, text: str, temporary: bool = False) -> "Refusal":
        obj = super().__new__(cls, text)
        obj.temporary = temporary
        return obj


class PX4Commander:
    """Mode intention, arming, link timing and failsafes of FlightController (see the module docstring)."""

    def _init_commander(self) -> None:
        """State that survives a reset: the loss clock, the GCS link, the STATUSTEXT queue."""
        self.link_clock = LinkClock()
        self._gcs = LinkTimer()
        self._gcs_connected = False
        self._gcs_ever = False
        self._texts: Deque[Tuple[int, int, str]] = deque(maxlen=TEXT_QUEUE)
        self._text_serial = 0

    def _init_commander_runtime(self) -> None:
        """Boot state: PX4 intends Hold, no failsafe, no stream, no sticks."""
        self._intent = FlightMode.AUTO_LOITER
        self._intent_changed = False
        self._ever_mode_change = False
        self._after_disarm = FlightMode.AUTO_LOITER
        self._fs = Failsafe()
        self._fs_decision = Decision(Action.NONE, FlightMode.AUTO_LOITER)
        self._off_link = LinkTimer()
        self._man_link = LinkTimer()
        self._reject_t = -math.inf
        self._mission_checked: Tuple[int, Optional[str]] = (-1, None)  # (mission_version, why it cannot fly)
        self._terminated = False  # a Terminate failsafe ran: no arming until the reboot (reset), as PX4

    # --- links --------------------------------------------------------------------------------------------

    def set_link_clock(self, clock) -> None:
        """Time the loss timeouts on ``clock`` (a callable returning s, e.g. time.monotonic), None = sim time."""
        self.link_clock = LinkClock(clock)
        for timer in (self._gcs, self._off_link, self._man_link):
            timer.forget()

    def gcs_heartbeat(self, t: float) -> None:
        """A HEARTBEAT from a ground station (MAV_TYPE_GCS) arrived at sim time t."""
        self._gcs.heard(self.link_clock.now(t))

    def _offboard_lost(self, now: float) -> bool:
        return self._off_link.lost(now, float(self._params["COM_OF_LOSS_T"]))

    def _manual_lost(self, now: float) -> bool:
        if int(self._params["COM_RC_IN_MODE"]) in (RC_IN_MODE_RC_ONLY, RC_IN_MODE_DISABLED):
            return True
        return self._man_link.lost(now, float(self._params["COM_RC_LOSS_T"]))

    def _gcs_lost(self, now: float) -> bool:
        return self._gcs.lost(now, GCS_HEARTBEAT_TIMEOUT + float(self._params["COM_DL_LOSS_T"]))

    def manual_control_ok(self, t: float) -> bool:
        """Manual control (MAVLink MANUAL_CONTROL, a joystick) within COM_RC_LOSS_T, as COM_RC_IN_MODE allows."""
        return not self._manual_lost(self.link_clock.now(t))

    def _mission_problem(self) -> Optional[str]:
        """Why the uploaded mission cannot be flown (None when it can); checked once per upload, not per step."""
        version, why = self._mission_checked
        if version != self.mission_version:
            items = self._mis.items
            why = "no mission uploaded" if not items else infeasible_reason(items)
            self._mission_checked = (self.mission_version, why)
        return why

    def _conditions(self, t: float) -> Conditions:
        now = self.link_clock.now(t)
        return Conditions(offboard_lost=self._offboard_lost(now), manual_lost=self._manual_lost(now),
                          gcs_lost=self._gcs_lost(now), mission_missing=self._mission_problem() is not None,
                          home_missing=self._home is None)

    # --- STATUSTEXT ---------------------------------------------------------------------------------------

    def _px4_text(self, t: float, severity: int, text: str, log: bool = True) -> None:
        """Queue a STATUSTEXT as PX4 words it (trailing tab included), and log it unless ``log`` is False."""
        self._text_serial += 1
        self._texts.append((self._text_serial, severity, text))
        if log:
            self._log(t, f"PX4: {text.rstrip()}")

    def setpoint_refused(self, t: float, px4_text: str) -> None:
        """A setpoint message PX4 refuses with a STATUSTEXT (mavlink_receiver: one per message, no throttle; the
        receiver logs them throttled, so not into the event log)."""
        self._px4_text(t, SEVERITY_CRITICAL, px4_text, log=False)

    def texts_since(self, cursor: int) -> Tuple[int, List[Tuple[int, str]]]:
        """(new cursor, [(MAV_SEVERITY, text)]) queued after ``cursor`` (0 = since boot); each consumer keeps its
        own cursor. At most the last TEXT_QUEUE texts are kept."""
        return self._text_serial, [(sev, text) for serial, sev, text in self._texts if serial > cursor]

    # --- modes --------------------------------------------------------------------------------------------

    def _refuse(self, t: float, what: str, reason: str, temporary: bool = False) -> Tuple[bool, str]:
        self._log(t, f"{what} refused: {reason}")
        return False, Refusal(reason, temporary)

    def _cannot_run(self, mode: FlightMode, t: float) -> Optional[str]:
        """Why ``mode`` cannot run now (PX4's canRun, manual control included), None when it can."""
        now = self.link_clock.now(t)
        p = self._params
        if mode is FlightMode.OFFBOARD and self._offboard_lost(now):
            return f"no offboard setpoint within COM_OF_LOSS_T ({float(p['COM_OF_LOSS_T']):g} s)"
        if mode is FlightMode.AUTO_MISSION:
            return self._mission_problem()
        if mode is FlightMode.AUTO_RTL and self._home is None:
            return "no home position"
        if mode in MANUAL_MODES and self._manual_lost(now):
            return (f"no manual control (MANUAL_CONTROL within COM_RC_LOSS_T {float(p['COM_RC_LOSS_T']):g} s, "
                    f"COM_RC_IN_MODE={int(p['COM_RC_IN_MODE'])})")
        return None

    def _set_intent(self, mode: FlightMode) -> None:
        self._intent = mode
        self._intent_changed = True
        self._ever_mode_change = True
        if mode not in PREVENTS_ARMING:
            self._after_disarm = mode

    def _enter_mode(self, mode: FlightMode, t: float, why: str = "", restart: bool = True) -> None:
        """Make ``mode`` the intended mode and, unless a failsafe flies another one, the mode flown now.
        ``restart`` False: a request for the mode already flown changes nothing (PX4's navigator activates a mode
        only when it changes); internal transitions and new targets (reposition, takeoff) restart it."""
        self._set_intent(mode)
        if not self._fs_decision.active and (restart or mode is not self._mode):
            self._fly_mode(mode, t, why)

    def _fly_mode(self, mode: FlightMode, t: float, why: str) -> None:
        if mode is not self._mode:
            self._log(t, f"mode {self._mode.value} -> {mode.value}" + (f" ({why})" if why else ""))
            if mode is FlightMode.AUTO_TAKEOFF:
                self._tko_said = ("", math.nan)  # a new takeoff says its altitude again
        self._mode = mode
        self._mode_init = True
        self._next_outer = -math.inf  # run the mode logic on the next update

    def set_mode(self, mode_str: str, t: float) -> Tuple[bool, str]:
        """A mode change request (mavros SetMode custom_mode string, case-insensitive): PX4's UserModeIntention.

        Always accepted while disarmed; armed, refused (temporarily) when the mode cannot run, with PX4's
        "Switching to <mode> is currently not available". Modes this simulator does not fly are refused.
        """
        if not isinstance(mode_str, str):
            return self._refuse(t, "mode change", f"mode must be a string, got {type(mode_str).__name__}")
        name = mode_str.strip().upper()
        valid = ", ".join(m.value for m in FlightMode)
        if name in UNSUPPORTED_PX4_MODES:
            return self._refuse(t, f"mode {name}", f"mode {name} is not supported by this simulator "
                                                   f"(supported: {valid})")
        try:
            mode = FlightMode(name)
        except ValueError:
            return self._refuse(t, "mode change", f"unknown mode {mode_str!r}; valid modes: {valid}")
        self._ever_mode_change = True  # a request counts, accepted or not (UserModeIntention _ever_had_mode_change)
        why = self._cannot_run(mode, t) if self._armed else None
        if why is not None:
            if t - self._reject_t >= REJECT_TEXT_PERIOD:
                self._reject_t = t
                name = PX4_MODE_NAMES[mode]
                self._px4_text(t, SEVERITY_CRITICAL, f"Switching to {name} is currently not available\t")
            return self._refuse(t, f"mode {mode.value}", why, temporary=True)
        if mode is FlightMode.AUTO_MISSION and self._mode is not FlightMode.AUTO_MISSION:
            self._mis.restart_if_finished()
        self._enter_mode(mode, t, "commanded", restart=False)
        return True, f"mode {mode.value}"

    # --- arming -------------------------------------------------------------------------------------------

    def _arming_failure(self, t: float) -> Optional[str]:
        """PX4's canArm for the intended mode: why arming would be refused (None when it passes)."""
        now = self.link_clock.now(t)
        if self._terminated:
            return "flight terminated (a Terminate failsafe): reboot (reset) to arm again"
        if int(self._params["NAV_DLL_ACT"]) > 0 and self._gcs_lost(now):
            return NO_GCS
        if self._intent in PREVENTS_ARMING:
            return f"mode {self._intent.value} is not suitable for arming"
        return self._cannot_run(self._intent, t)

    def arm(self, t: float, force: bool = False) -> Tuple[bool, str]:
        """Arm. PX4's checks always run (a command from outside cannot skip them, 21196 or not); ``force`` only
        allows arming in the air (which then counts as flying)."""
        if self._armed:
            return True, "already armed"
        if self.ld.landed is None:
            return self._refuse(t, "arming", "no vehicle state yet", temporary=True)
        if not force and not self.ld.landed:
            return self._refuse(t, "arming", "not landed", temporary=True)
        why = self._arming_failure(t)
        if why is not None:
            if why == NO_GCS:  # PX4's legacy preflight text for this check
                self._px4_text(t, SEVERITY_WARNING, "Preflight Fail: No connection to the ground control station\t")
            self._px4_text(t, SEVERITY_CRITICAL, "Arming denied: Resolve system health failures first\t")
            return self._refuse(t, "arming", why, temporary=True)
        self._do_arm(t, force)
        self._px4_text(t, SEVERITY_INFO, "Armed by external command\t")
        return True, "armed"

    def disarm(self, t: float, force: bool = False) -> Tuple[bool, str]:
        """Disarm; only when landed unless force (21196)."""
        if not self._armed:
            return True, "already disarmed"
        if not force and not self.ld.landed:
            self._px4_text(t, SEVERITY_CRITICAL, "Disarming denied: not landed\t")
            return self._refuse(t, "disarming", "not landed (use force to disarm in the air)", temporary=True)
        self._do_disarm(t, "forced" if force else "commanded", "external command")
        return True, "disarmed"

    def _disarmed_intent(self) -> None:
        """PX4 onDisarm: the intended mode goes back to the last one that allows arming (after Land or RTL)."""
        self._intent = self._after_disarm
        if self._mode is not self._intent:
            self._mode = self._intent
            self._mode_init = True

    # --- the failsafe step --------------------------------------------------------------------------------

    def _failsafes(self, t: float) -> None:
        """Links, the failsafe state machine and the mode it flies (once per outer step)."""
        c = self._conditions(t)
        self._gcs_notices(t, not c.gcs_lost)
        if not self._armed and not c.manual_lost and not self._ever_mode_change:
            self._enter_mode(FlightMode.POSCTL, t, "manual control while disarmed")  # Commander.cpp, sticks seen
        d = self._fs.update(t, self._armed, self._intent, self._intent_changed, c, self._params)
        self._intent_changed = False
        if d.notice:
            self._px4_text(t, SEVERITY_CRITICAL, d.notice)
        if d.action is Action.TERMINATE:
            self._terminated = True
        if d.action in (Action.DISARM, Action.TERMINATE) and self._armed:
            self._do_disarm(t, f"failsafe: {d.action.name.lower()} ({self._failsafe_why(c)})", "failsafe")
            self._fs_decision = d
            return  # disarmed: the mode is the one PX4 goes back to after disarming
        if d.mode is not self._mode:
            why = (f"failsafe: {self._failsafe_why(c)}" if d.mode is ACTION_MODES.get(d.action)
                   else "failsafe cleared" if self._fs_decision.active else "intended mode")
            self._fly_mode(d.mode, t, why)
        self._fs_decision = d

    def _failsafe_why(self, c: Conditions) -> str:
        p, now = self._params, self.link_clock.now(self._t_prev or 0.0)
        parts = []
        if c.offboard_lost and self._intent is FlightMode.OFFBOARD:
            parts.append(f"offboard setpoints lost for {self._off_link.age(now):.2f} s, "
                         f"COM_OBL_RC_ACT={int(p['COM_OBL_RC_ACT'])}")
        if c.manual_lost and self._man_link.last is not None:
            parts.append(f"manual control lost, NAV_RCL_ACT={int(p['NAV_RCL_ACT'])}")
        if c.gcs_lost and int(p["NAV_DLL_ACT"]):
            parts.append(f"GCS connection lost, NAV_DLL_ACT={int(p['NAV_DLL_ACT'])}")
        if not parts:
            parts.append(f"mode {self._intent.value} cannot run")
        delay = self._fs.delay_remaining
        return "; ".join(parts) + (f" (Hold first, {delay:.1f} s)" if self._fs_decision.delayed or delay else "")

    def _gcs_notices(self, t: float, connected: bool) -> None:
        if connected and not self._gcs_connected and self._gcs_ever:
            self._px4_text(t, SEVERITY_INFO, "GCS connection regained\t")
        elif self._gcs_connected and not connected:
            self._px4_text(t, SEVERITY_INFO, "Connection to ground station lost\t")
        self._gcs_ever |= connected
        self._gcs_connected = connected

    # --- what the HEARTBEAT says --------------------------------------------------------------------------

    @property
    def intended_mode(self) -> str:
        """PX4's user intended mode (the mode asked for; the failsafe may fly another)."""
        return self._intent.value

    @property
    def failsafe_active(self) -> bool:
        """A failsafe flies the vehicle (PX4 vehicle_status.failsafe; HEARTBEAT MAV_STATE_CRITICAL when armed)."""
        return self._armed and self._fs_decision.active

    def heartbeat(self, t: float) -> Tuple[int, int, int]:
        """(base_mode, custom_mode, system_status) of PX4's HEARTBEAT for the mode flown (mavros State too)."""
        off = self._off
        stabilized = off.attitude.orientation is not None if off.attitude is not None else off.last is not None
        status = (modes.MAV_STATE_FLIGHT_TERMINATION if self._terminated else
                  modes.system_status(self._armed, self.failsafe_active, self._armed or self.preflight_ok(t)))
        return (modes.base_mode(self._mode.value, self._armed, stabilized), modes.mode_to_custom(self._mode.value),
                status)

    def preflight_ok(self, t: float) -> bool:
        """Arming in the intended mode would pass its checks (HEARTBEAT MAV_STATE_STANDBY when disarmed)."""
        return self._arming_failure(t) is None
