"""PX4 v1.16 commander's failsafe state machine, for the failsafes this simulator can raise (pure, no ROS).

PX4 keeps the mode the user asked for (the *user intended mode*) apart from the mode it flies (the *navigation
state*). Each update, every failsafe check whose condition holds registers an action; the worst registered action
is flown (FallbackPosCtrl < FallbackAltCtrl < FallbackStab < Hold < RTL < Land < Descend < Disarm < Terminate), and
when none is left the intended mode is flown again. The checks here are the ones a simulated Iris can fail:

* manual-control loss (``NAV_RCL_ACT`` unless ``COM_RCL_EXCEPT`` or ``COM_RC_IN_MODE`` 4 excuses it; ignored until
  the sticks are seen once when there were none at arming),
* GCS connection loss (``NAV_DLL_ACT``; never while landing),
* the mode fallback: the intended mode cannot run (OFFBOARD without a setpoint within ``COM_OF_LOSS_T`` follows
  ``COM_OBL_RC_ACT``; AUTO.MISSION without a mission, AUTO.RTL without home: RTL, then Land).

Clear conditions: the mode fallback clears as soon as its condition does (OFFBOARD comes back by itself when the
setpoints resume); the link-loss actions clear only after the link is back *and* a mode change or a disarm
(``OnModeChangeOrDisarm``); Terminate never clears. Link-loss RTL / Land wait ``COM_FAIL_ACT_T`` in Hold first
(the "Hold first" delay, shortened for failsafes that toggle); a mode change during a Hold / RTL / Land failsafe is
a user takeover. Sources (PX4 v1.16.0): src/modules/commander/failsafe/framework.cpp (update, checkFailsafe,
getSelectedAction, the delay), failsafe.cpp (checkStateAndMode, checkModeFallback, fromNavDllOrRclActParam,
fromOffboardLossActParam), ModeUtil/mode_requirements.cpp. Stick takeover and deferring are not modelled.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum, IntEnum
from typing import Dict, Mapping, Optional

from .modes import FlightMode


class Action(IntEnum):
    """PX4's failsafe actions, mildest first (the worst active one wins)."""

    NONE = 0
    WARN = 1
    FALLBACK_POSCTL = 2
    FALLBACK_ALTCTL = 3
    FALLBACK_STAB = 4
    HOLD = 5
    RTL = 6
    LAND = 7
    DESCEND = 8
    DISARM = 9
    TERMINATE = 10


class Clear(Enum):
    """When a registered action goes away once its condition has cleared."""

    WHEN_CONDITION_CLEARS = 0
    ON_MODE_CHANGE_OR_DISARM = 1
    NEVER = 2


class Takeover(IntEnum):
    """Whether a mode change takes over from the action (most permissive first, as PX4 orders them)."""

    ALWAYS = 0
    MODE_SWITCH_ONLY = 1
    AUTO = 2
    NEVER = 3


class Cause(Enum):
    GENERIC = "generic"
    MANUAL_CONTROL_LOSS = "manual control loss"
    GCS_CONNECTION_LOSS = "GCS connection loss"


# The modes the actions fly; the others (None, Warn, Disarm, Terminate) keep the intended mode.
ACTION_MODES: Dict[Action, FlightMode] = {
    Action.FALLBACK_POSCTL: FlightMode.POSCTL, Action.FALLBACK_ALTCTL: FlightMode.ALTCTL,
    Action.HOLD: FlightMode.AUTO_LOITER, Action.RTL: FlightMode.AUTO_RTL, Action.LAND: FlightMode.AUTO_LAND,
}
# COM_OBL_RC_ACT -> action (failsafe.cpp fromOffboardLossActParam; an unknown value is Position)
_OFFBOARD_LOSS = {0: Action.FALLBACK_POSCTL, 1: Action.FALLBACK_ALTCTL, 2: Action.FALLBACK_STAB, 3: Action.RTL,
                  4: Action.LAND, 5: Action.HOLD, 6: Action.TERMINATE, 7: Action.DISARM}
# NAV_RCL_ACT / NAV_DLL_ACT -> action (failsafe.cpp fromNavDllOrRclActParam; 0 and unknown values: none)
_LINK_LOSS = {1: Action.HOLD, 2: Action.RTL, 3: Action.LAND, 5: Action.TERMINATE, 6: Action.DISARM}
RCL_EXCEPT_MISSION, RCL_EXCEPT_HOLD, RCL_EXCEPT_OFFBOARD = 1, 2, 4  # COM_RCL_EXCEPT / COM_DLL_EXCEPT bits
RC_IN_MODE_DISABLED = 4  # COM_RC_IN_MODE: stick input disabled
# The fallback chain when an action's mode cannot run (getSelectedAction): each falls to the next.
_CHAIN = (Action.FALLBACK_POSCTL, Action.FALLBACK_ALTCTL, Action.FALLBACK_STAB, Action.HOLD, Action.RTL,
          Action.LAND, Action.DESCEND, Action.TERMINATE)


@dataclass(frozen=True)
class Conditions:
    """What the checks see this update (PX4's failsafe_flags): True = that requirement fails."""

    offboard_lost: bool = True
    manual_lost: bool = True
    gcs_lost: bool = True
    mission_missing: bool = True
    home_missing: bool = True


def mode_can_run(mode: FlightMode, c: Conditions) -> bool:
    """PX4's modeCanRun for the simulated vehicle (attitude and position are always valid; manual control is
    checked separately, as in PX4). STABILIZED and DESCEND are not flown here, so they never run."""
    if mode is FlightMode.OFFBOARD:
        return not c.offboard_lost
    if mode is FlightMode.AUTO_MISSION:
        return not c.mission_missing
    if mode is FlightMode.AUTO_RTL:
        return not c.home_missing
    return True


def _action_can_run(action: Action, c: Conditions) -> bool:
    mode = ACTION_MODES.get(action)
    return mode is not None and mode_can_run(mode, c)


@dataclass
class _Entry:
    action: Action
    clear: Clear
    takeover: Takeover
    cause: Cause
    failing: bool = True
    activated: bool = True


@dataclass(frozen=True)
class Decision:
    """The outcome of one update.

    :param action: the selected action (after the delay, takeover and fallbacks)
    :param mode: the mode to fly (the action's, else the intended mode)
    :param delayed: the action the "Hold first" delay holds back (NONE without one)
    :param notice: the STATUSTEXT PX4 sends for this update ("Failsafe activated\\t", ...), None if none
    """

    action: Action
    mode: FlightMode
    delayed: Action = Action.NONE
    notice: Optional[str] = None

    @property
    def active(self) -> bool:
        """PX4's vehicle_status.failsafe: an action beyond a warning (HEARTBEAT then says MAV_STATE_CRITICAL)."""
        return self.action not in (Action.NONE, Action.WARN)


@dataclass
class Failsafe:
    """The failsafe state machine; :meth:`update` once per commander cycle with the time in seconds."""

    _entries: Dict[str, _Entry] = field(default_factory=dict)
    _selected: Action = Action.NONE
    _takeover: bool = False
    _delay: float = 0.0
    _start_delay: Optional[float] = None
    _last_t: Optional[float] = None
    _last_armed: bool = False
    _last_intent: Optional[FlightMode] = None
    _manual_lost_at_arming: bool = True
    _warn_added: bool = False

    def reset(self) -> None:
        """Reboot: forget every action."""
        self.__init__()  # type: ignore[misc]

    def update(self, t: float, armed: bool, intent: FlightMode, intent_changed: bool, c: Conditions,
               p: Mapping[str, float]) -> Decision:
        """One commander cycle. :param intent_changed: a mode change was accepted since the last update (also to
        the same mode). :param p: the parameters (COM_OBL_RC_ACT, NAV_RCL_ACT, NAV_DLL_ACT, COM_RCL_EXCEPT,
        COM_DLL_EXCEPT, COM_RC_IN_MODE, COM_FAIL_ACT_T)."""
        dt = 0.0 if self._last_t is None else max(0.0, t - self._last_t)
        act_t = max(0.0, float(p["COM_FAIL_ACT_T"]))
        if self._start_delay is None:
            self._start_delay = act_t
        if armed != self._last_armed:
            self._remove({Clear.ON_MODE_CHANGE_OR_DISARM})
            self._takeover = False
        intent_changed = intent_changed or intent is not self._last_intent
        if intent_changed or self._takeover:
            self._remove({Clear.ON_MODE_CHANGE_OR_DISARM})
        self._delay = max(0.0, self._delay - dt)
        self._check_all(armed, intent, c, p, act_t)
        for entry in self._entries.values():  # a check not run this cycle counts as passed
            if not entry.activated:
                self._passed(entry)
            entry.activated = False
        self._entries = {k: e for k, e in self._entries.items() if e.action is not Action.NONE}
        if self._selected > Action.HOLD or not mode_can_run(FlightMode.AUTO_LOITER, c) or self._takeover:
            self._delay = 0.0
        action, delayed, takeover = self._select(armed, intent, intent_changed, c, int(p["COM_OBL_RC_ACT"]))
        self._update_start_delay(dt, delayed is not Action.NONE, act_t)
        notice = None
        if action > self._selected or (action is not Action.NONE and self._warn_added):
            notice = (f"Failsafe activated: entering Hold for {int(round(self._delay))} seconds\t"
                      if action is Action.HOLD and delayed is not Action.NONE else "Failsafe activated\t")
        self._warn_added = False
        self._takeover, self._selected = takeover, action
        self._last_t, self._last_armed, self._last_intent = t, armed, intent
        return Decision(action, ACTION_MODES.get(action, intent), delayed, notice)

    # --- checks -------------------------------------------------------------------------------------------

    def _check_all(self, armed: bool, intent: FlightMode, c: Conditions, p: Mapping[str, float],
                   act_t: float) -> None:
        if not c.manual_lost or not armed:  # arming without sticks makes them optional until they are seen
            self._manual_lost_at_arming = c.manual_lost if not armed else False
        rcl_ex = int(p["COM_RCL_EXCEPT"])
        if int(p["COM_RC_IN_MODE"]) != RC_IN_MODE_DISABLED and not (
                self._manual_lost_at_arming or _excepted(intent, rcl_ex)):
            self._check("manual_control", c.manual_lost, _link_loss(int(p["NAV_RCL_ACT"]), Cause.MANUAL_CONTROL_LOSS),
                        act_t)
        landing = intent is FlightMode.AUTO_LAND
        if int(p["NAV_DLL_ACT"]) != 0 and not (landing or _excepted(intent, int(p["COM_DLL_EXCEPT"]))):
            self._check("gcs", c.gcs_lost, _link_loss(int(p["NAV_DLL_ACT"]), Cause.GCS_CONNECTION_LOSS), act_t)
        fallback = mode_fallback(intent, c, int(p["COM_OBL_RC_ACT"]))
        self._check("mode_fallback", fallback is not Action.NONE,
                    _Entry(fallback, Clear.WHEN_CONDITION_CLEARS, Takeover.ALWAYS, Cause.GENERIC), act_t)

    def _check(self, key: str, failing: bool, options: _Entry, act_t: float) -> None:
        """PX4's checkFailsafe: register (or refresh) the action while failing, else mark it passed."""
        entry = self._entries.get(key)
        if not failing:
            if entry is not None:
                self._passed(entry)
                entry.activated = True
            return
        if entry is not None:
            entry.failing = entry.activated = True
            entry.action = options.action  # the action may change (a parameter set), the rest is kept
            return
        if options.takeover is Takeover.AUTO:
            if act_t > 0.1:
                if options.action is not Action.WARN and self._delay == 0.0:
                    self._delay = self._start_delay or 0.0
                options.takeover = Takeover.ALWAYS
            else:
                options.takeover = Takeover.MODE_SWITCH_ONLY
        if options.action is Action.WARN:
            self._warn_added = True
        if options.action >= Action.HOLD:
            self._takeover = False
        self._entries[key] = options

    def _passed(self, entry: _Entry) -> None:
        if entry.clear is Clear.WHEN_CONDITION_CLEARS:
            entry.action = Action.NONE  # dropped at the end of the checks
        entry.failing = False

    def _remove(self, clears) -> None:
        self._entries = {k: e for k, e in self._entries.items() if e.failing or e.clear not in clears}

    # --- selection ----------------------------------------------------------------------------------------

    def _select(self, armed: bool, intent: FlightMode, intent_changed: bool, c: Conditions, obl_act: int):
        """(action, delayed action, takeover active): PX4's getSelectedAction."""
        if self._selected is Action.TERMINATE:
            return Action.TERMINATE, Action.NONE, False
        if not armed:
            return Action.NONE, Action.NONE, False
        action, allow = Action.NONE, Takeover.ALWAYS
        for e in self._entries.values():
            allow = max(allow, e.takeover)
            action = max(action, e.action)
        delayed = Action.NONE
        # A delay left over from an action that went (e.g. one registered while disarmed) holds nothing here;
        # PX4 would hold for its remainder (docs/px4_compatibility.md, deliberate differences).
        if (self._delay > 0.0 and not self._takeover and allow <= Takeover.MODE_SWITCH_ONLY
                and action not in (Action.DISARM, Action.TERMINATE, Action.HOLD, Action.NONE)):
            delayed, action, allow = action, Action.HOLD, Takeover.MODE_SWITCH_ONLY
        switch = intent_changed and self._selected == action
        takeover = False
        if action in (Action.HOLD, Action.RTL, Action.LAND, Action.DESCEND) and allow <= Takeover.MODE_SWITCH_ONLY \
                and (self._takeover or switch):
            action, delayed, takeover = Action.WARN, Action.NONE, True
            action = max(action, mode_fallback(intent, c, obl_act))  # the intent may not run either
        if action in _CHAIN:
            action = next((a for a in _CHAIN[_CHAIN.index(action):] if _action_can_run(a, c)), Action.TERMINATE)
        if ((intent is FlightMode.AUTO_LAND and Action.RTL in (action, delayed))
                or (intent is FlightMode.AUTO_RTL and Action.RTL in (action, delayed) and mode_can_run(intent, c))):
            action, delayed = Action.WARN, Action.NONE  # already landing / returning: no RTL on top
        return action, delayed, takeover

    def _update_start_delay(self, dt: float, delay_active: bool, act_t: float) -> None:
        """The next delay shrinks while one runs and recovers at a quarter of the rate, so a toggling failsafe
        still acts in the end."""
        start = self._start_delay or 0.0
        self._start_delay = max(0.0, start - dt) if delay_active else min(act_t, start + dt / 4.0)

    @property
    def delay_remaining(self) -> float:
        """s of the "Hold first" delay left (0 without one)."""
        return self._delay


def _excepted(intent: FlightMode, bits: int) -> bool:
    """COM_RCL_EXCEPT / COM_DLL_EXCEPT: the link loss is ignored in this intended mode."""
    return bool((intent is FlightMode.AUTO_MISSION and bits & RCL_EXCEPT_MISSION)
                or (intent in (FlightMode.AUTO_LOITER, FlightMode.AUTO_TAKEOFF) and bits & RCL_EXCEPT_HOLD)
                or (intent is FlightMode.OFFBOARD and bits & RCL_EXCEPT_OFFBOARD))


def _link_loss(value: int, cause: Cause) -> _Entry:
    action = _LINK_LOSS.get(value, Action.NONE)
    if action is Action.TERMINATE:
        return _Entry(action, Clear.NEVER, Takeover.NEVER, cause)
    if action is Action.DISARM:
        return _Entry(action, Clear.WHEN_CONDITION_CLEARS, Takeover.NEVER, cause)
    return _Entry(action, Clear.ON_MODE_CHANGE_OR_DISARM, Takeover.AUTO, cause)


def mode_fallback(intent: FlightMode, c: Conditions, offboard_loss_act: int) -> Action:
    """PX4's checkModeFallback: the action when the intended mode cannot run (NONE when it can). OFFBOARD without
    a signal follows COM_OBL_RC_ACT (``offboard_loss_act``); any other mode that cannot run is RTL (which falls to
    Land without home)."""
    if intent is FlightMode.OFFBOARD and c.offboard_lost:
        action = _OFFBOARD_LOSS.get(offboard_loss_act, Action.FALLBACK_POSCTL)
        if action is Action.DISARM:
            return action
        return action  # in the fallback chain (or Disarm): getSelectedAction falls from there
    return Action.NONE if mode_can_run(intent, c) else Action.RTL
