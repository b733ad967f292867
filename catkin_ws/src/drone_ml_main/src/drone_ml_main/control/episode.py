"""The control node's episode (thesis 5.1.3, 5.2.2; tables 5.1 and 5.3): phases, actions, reset, scan, done reasons.

Pure, no ROS: nodes/actuate_RL_choice.py feeds an :class:`Episode` one :class:`FrameInput` per frontal camera
frame (and the downward camera's altitude command), publishes the statuses it returns on RL_episode_status and
answers the frame with :meth:`Episode.setpoint`. What touches the world (moving the cubes after a reset, the true
UAV position the summary reports, the travel-leg log) goes through the :class:`EpisodeWorld` the node provides.

Phases (table 5.1 actions in brackets):
    IDLE   no episode yet: hold where the UAV is
    RESET  [100] fly to start_point; there, clear targ_LOC and the reached flags, move the cubes -> reset_done
    SCAN   [101] yaw right, left and back at yaw_rate_search -> scan_done (the episode clock starts at the first)
    CHASE  [0-4] guidance to targ_LOC row n -> reached, or unknown_target when the row turns out to be a phantom
    HOVER  between actions: hold x, y; z from the downward camera's PID
    DONE   the episode ended (done_reason, table 5.3 checks of :func:`drone_ml_main.rl.rewards.done_reason`)

Positions are map ENU (m), yaw ENU (rad), times sim s. The guidance runs on the *believed* position (the FCU
estimate plus the thesis 6.2.1 noise); the environment's own checks (reset reached, table 5.3 bounds) use the FCU
estimate without that added noise: the noise disturbs the guidance, it does not teleport the vehicle.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Protocol, Sequence, Tuple

import numpy as np

from drone_ml_main import params as P
from drone_ml_main import protocol
from drone_ml_main.control.guidance import TargetGuidance
from drone_ml_main.memory.allocation import TargetAllocator, filled_rows
from drone_ml_main.memory.target_memory import TargetMemory
from drone_ml_main.perception.projection import store_index
from drone_ml_main.rl.rewards import EpisodeRules, done_reason, inside_workspace_xy
from uav_common import frames


Vec3 = Tuple[float, float, float]

RESET_BOX_M = 0.1  # start_point reached: every coordinate within 0.1 m ...
RESET_BOX_SPEED = 0.1  # ... at most 0.1 m/s
# after this long in RESET (sim s) "at the start point" relaxes to pos_toll_RL at 0.5 m/s: with a noisy FCU
# estimate (the bridge's GPS noise) the believed position wanders and the tight box may never hold
RESET_PATIENCE_S = 30.0
RESET_RELAXED_SPEED = 0.5  # m/s
LOST_RADIUS_M = 1.5  # memory guidance this close to a stored row without seeing it counts towards forgetting it


class Phase(enum.Enum):
    """Where the episode is (see the module docstring)."""

    IDLE = "idle"
    RESET = "reset"
    SCAN = "scan"
    CHASE = "chase"
    HOVER = "hover"
    DONE = "done"


class SetpointKind(enum.Enum):
    """The three setpoints the node sends (mavros setpoint_raw/local; type masks in control/commander.py)."""

    POSITION_YAW = "position_yaw"  # local position (m) + yaw (rad)
    BODY_VELOCITY = "body_velocity"  # yaw-rotated FLU velocity (m/s) + yaw rate (rad/s)
    HOLD_XY_VZ = "hold_xy_vz"  # local x, y (m) + vertical velocity (m/s) + yaw (rad)


@dataclass(frozen=True)
class SetpointCommand:
    """One setpoint: what to send, in the frame its kind implies."""

    kind: SetpointKind
    position: Vec3 = (0.0, 0.0, 0.0)
    velocity: Vec3 = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    yaw_rate: float = 0.0


@dataclass(frozen=True)
class EpisodeConfig:
    """Table 2.1 / 5.4 values the episode needs (SI units), plus the node's scan amplitude and lost-row patience."""

    start_point: Vec3 = (0.0, 0.0, 2.5)
    start_yaw: float = 0.0
    yaw_rate_search: float = math.radians(20.0)
    scan_amplitude: float = math.radians(60.0)
    pos_toll_RL: float = 0.5
    lost_after: int = 30  # frames of memory guidance near a stored row without seeing it, then it is forgotten
    # (0: never, the thesis); the episode clock starts at the first scan's end, or at the reset (the thesis's)
    clock_from_reset: bool = False
    drop_reached_row: bool = True  # give up a followed row that now holds a reached target (False: the thesis)
    workspace_detections: bool = True  # only detections inside the table 5.4 workspace go to memory (False: all)
    rules: EpisodeRules = field(default_factory=EpisodeRules)

    def __post_init__(self) -> None:
        if not self.yaw_rate_search > 0.0:
            raise ValueError(f"yaw_rate_search must be > 0 rad/s, got {self.yaw_rate_search}")
        if self.lost_after < 0:
            raise ValueError(f"lost_after must be >= 0 frames (0: never), got {self.lost_after}")

    @classmethod
    def from_params(cls, scan_amplitude: float, lost_after: int, params: Optional[Dict[str, Any]] = None,
                    clock_from_reset: bool = False, drop_reached_row: bool = True,
                    workspace_detections: bool = True) -> "EpisodeConfig":
        """Values from Iris_param.yaml / the parameter server; scan amplitude (rad), lost_after, the clock and
        drop_reached_row and workspace_detections from the node (its switches)."""
        return cls(start_point=P.get_vec3("start_point", params), start_yaw=P.get_rad("start_yaw", params),
                   yaw_rate_search=P.get_rad("yaw_rate_search", params), scan_amplitude=scan_amplitude,
                   pos_toll_RL=P.get_float("pos_toll_RL", params), lost_after=lost_after,
                   clock_from_reset=clock_from_reset, drop_reached_row=drop_reached_row,
                   workspace_detections=workspace_detections, rules=EpisodeRules.from_params(params))


@dataclass(frozen=True)
class FrameInput:
    """What one frontal frame tells the episode.

    :param position: believed UAV position (m): FCU estimate plus ``noise_xy``.
    :param noise_xy: the thesis 6.2.1 noise in ``position`` (m).
    :param velocity: UAV velocity (m/s, map ENU).
    :param seen_xy: (k, 2) target positions seen in this frame (m). :param pid_state: (k, 3) their PID_state.
    """

    t: float
    position: Vec3
    noise_xy: Tuple[float, float]
    roll: float
    pitch: float
    yaw: float
    velocity: Vec3
    armed: bool
    offboard: bool
    on_ground: bool
    seen_xy: np.ndarray
    pid_state: np.ndarray

    @property
    def fcu_position(self) -> Vec3:
        """The FCU's estimate, without the added noise (m)."""
        return (self.position[0] - self.noise_xy[0], self.position[1] - self.noise_xy[1], self.position[2])


class EpisodeWorld(Protocol):
    """What the episode asks of the world (the node implements it over ROS)."""

    def place_targets(self, episode: int) -> List[Tuple[float, float]]:
        """Move the cubes to the layout of episode ``episode`` (1, 2, ...); their (x, y) positions (m)."""

    def true_uav_xy(self) -> Optional[List[float]]:
        """The true UAV (x, y) (m) for the reach error of the summary, or None where there is no ground truth."""

    def log_leg(self, leg: Dict[str, Any]) -> None:
        """Record one travel leg (from_xy, from_yaw, to_xy, travel_time_s) for the travel-time model."""

    def log(self, level: str, message: str) -> None:
        """A log line (level: info | warn)."""


@dataclass
class FrameResult:
    """What a frame changed: statuses to publish (in order), whether OFFBOARD + arm should be asked now, and the
    guidance mode of the frame (None outside CHASE)."""

    statuses: List[Dict[str, Any]] = field(default_factory=list)
    engage: bool = False
    mode: Optional[str] = None


class Episode:
    """The episode state machine of the control node (see the module docstring).

    :param allocator: targ_LOC memory (thesis 4.2), updated with every frame's detections except during RESET.
    :param memory: reached flags and state_cam. :param guidance: the x / y / yaw guidance of thesis 5.1.2.
    :param world: cube placement, ground truth and logs. :param preinit_targets: after a reset, targ_LOC starts
        from the cube positions (thesis 6.3.1).
    """

    def __init__(self, config: EpisodeConfig, allocator: TargetAllocator, memory: TargetMemory,
                 guidance: TargetGuidance, world: EpisodeWorld, preinit_targets: bool = False) -> None:
        self.config = config
        self.allocator = allocator
        self.memory = memory
        self.guidance = guidance
        self.world = world
        self.preinit_targets = preinit_targets
        self.phase = Phase.IDLE
        self.target = -1  # the targ_LOC row being chased
        self.episode = 0  # number of the current episode (1 after the first reset)
        self.t_scan_end: Optional[float] = None  # the episode clock starts here
        self.scan_plan: List[Tuple[float, float]] = []  # (end time, yaw at the end) of each scan leg
        self.scan_from = (0.0, 0.0)  # (start time, start yaw) of the scan
        self.hold_xy = (0.0, 0.0)
        self.vz_cmd = 0.0  # the downward camera's z PID output (m/s), set by the node
        self.last_cmd = (0.0, 0.0, 0.0)  # guidance vx, vy (m/s), yaw rate (rad/s)
        self.seq = 0
        self.true_targets: List[List[float]] = []
        self.uav_xy: Tuple[float, float] = (0.0, 0.0)
        self._reset_from: Optional[float] = None
        self._engage_at: Optional[float] = None  # sim time to ask for OFFBOARD + arm (the stream runs by then)
        self._unseen_near = 0
        self._leg_start: Optional[Tuple[float, float, float, float]] = None  # t, x, y, yaw

    # --- statuses ------------------------------------------------------------------------------------------------

    def state_cam(self, uav_xy: Optional[Sequence[float]] = None) -> np.ndarray:
        """state_cam (6, 2): targ_LOC with reached rows flagged, and the UAV x, y (default: the last frame's)."""
        return self.memory.state_cam(self.allocator.targ_LOC, self.uav_xy if uav_xy is None else uav_xy)

    def status(self, t: float, action: int, result: str, **extra: Any) -> Tuple[Dict[str, Any], np.ndarray]:
        """(RL_episode_status body, state_cam after the event): the body carries the state too, rounded, so a
        policy never acts on a stale one."""
        self.seq += 1
        t_ep = (t - self.t_scan_end) if self.t_scan_end is not None else 0.0
        body = {"seq": self.seq, "action": action, "result": result, "t": round(t, 4), "t_episode": round(t_ep, 4),
                "targets_reached": self.memory.n_reached, "episode": self.episode, "done_reason": None}
        body.update(extra)
        state = self.state_cam()
        body["state_cam"] = np.round(state, 4).tolist()
        return body, state

    def done_reason(self, frame: FrameInput) -> Optional[str]:
        """The first table 5.3 check that holds for this frame (FCU position, episode clock), or None."""
        t_episode = frame.t - self.t_scan_end if self.t_scan_end is not None else 0.0
        reached = [i < self.memory.n_reached for i in range(protocol.N_TARGETS)]
        return done_reason(self.config.rules, t_episode, reached, frame.fcu_position, frame.roll, frame.pitch,
                           frame.armed, frame.on_ground)

    # --- one frontal frame -------------------------------------------------------------------------------------

    def on_frame(self, frame: FrameInput, action: Optional[int] = None) -> FrameResult:
        """Update the memory with the frame's detections, start ``action`` (if one came), advance the phase."""
        out = FrameResult()
        self.uav_xy = (frame.position[0], frame.position[1])
        if self.phase != Phase.RESET:
            self._update_memory(frame.seen_xy)
        if action is not None:
            self._start_action(action, frame, out)
        out.engage = self._engage_at is not None and frame.t >= self._engage_at - 1e-6
        if self.phase == Phase.RESET:
            self._check_reset(frame, out)
        elif self.phase == Phase.SCAN and frame.t >= self.scan_plan[-1][0]:
            self._end_scan(frame, out)
        elif self.phase == Phase.CHASE:
            self._chase(frame, out)
        if self.t_scan_end is not None and self.phase in (Phase.CHASE, Phase.HOVER):
            reason = self.done_reason(frame)
            if reason is not None and reason != protocol.ALL_TARGET_REACHED:
                self.phase = Phase.DONE
                out.statuses.append(self.status(frame.t, -1, protocol.RESULT_EPISODE_DONE, done_reason=reason))
        if self.phase == Phase.IDLE:
            self.hold_xy = (frame.position[0], frame.position[1]) if frame.armed else (0.0, 0.0)
        return out

    def engaged(self) -> None:
        """The node got OFFBOARD and arming: stop asking."""
        self._engage_at = None

    def _update_memory(self, seen_xy: np.ndarray) -> None:
        if self.config.workspace_detections and len(seen_xy):
            # no target lies outside the workspace, and chasing one there would end the episode (table 5.3):
            # such a detection is a phantom (a lit crown, a far edge), and would take over a full memory's row
            seen_xy = np.asarray(seen_xy)[inside_workspace_xy(seen_xy, self.config.rules)]
        self.allocator.update(seen_xy)
        for kept, freed in self.allocator.last_merges:
            if freed == self.target:
                # the followed row was one of two rows holding one target: follow the merged row
                self.world.log("info", f"target row {freed} merged into row {kept}")
                self.target = kept

    def _start_action(self, action: int, frame: FrameInput, out: FrameResult) -> None:
        if action not in protocol.ACTIONS:
            raise ValueError(f"unknown action {action}; valid: 0-{protocol.N_TARGETS - 1}, "
                             f"{protocol.ACTION_RESET}, {protocol.ACTION_SCAN}")
        if action == protocol.ACTION_RESET:
            self.episode += 1
            self._reset_from = frame.t
            self.phase = Phase.RESET
            self.target = -1
            if not (frame.armed and frame.offboard):
                # PX4 accepts OFFBOARD only once setpoints stream (> 2 Hz): every frame is answered from now on
                self._engage_at = frame.t + 0.3
        elif action == protocol.ACTION_SCAN:
            self._start_scan(frame.t, frame.yaw)
        else:
            self._choose_target(action, frame, out)

    def _start_scan(self, t: float, yaw: float) -> None:
        """Right (clockwise, negative ENU yaw) to start_yaw - amplitude, left to + amplitude, back to start_yaw."""
        self.phase = Phase.SCAN
        a, y0 = self.config.scan_amplitude, self.config.start_yaw
        per_rad = 1.0 / self.config.yaw_rate_search
        self.scan_from = (t, yaw)
        t1 = t + abs(frames.wrap_pi(y0 - a - yaw)) * per_rad
        t2 = t1 + 2.0 * a * per_rad
        t3 = t2 + a * per_rad
        self.scan_plan = [(t1, y0 - a), (t2, y0 + a), (t3, y0)]

    def _choose_target(self, row: int, frame: FrameInput, out: FrameResult) -> None:
        targ_LOC = self.allocator.targ_LOC
        if self.memory.is_reached(row, targ_LOC):
            out.statuses.append(self.status(frame.t, row, protocol.RESULT_ALREADY_REACHED, target=row))
            return
        if not filled_rows(targ_LOC)[row]:
            out.statuses.append(self.status(frame.t, row, protocol.RESULT_UNKNOWN_TARGET, target=row))
            return
        self.target = row
        self._leg_start = (frame.t, frame.position[0], frame.position[1], frame.yaw)
        self._unseen_near = 0
        self.guidance.reset()
        self.phase = Phase.CHASE

    def _check_reset(self, frame: FrameInput, out: FrameResult) -> None:
        """At start_point (FCU estimate within RESET_BOX_M, at most RESET_BOX_SPEED; relaxed after
        RESET_PATIENCE_S): clear the memory, move the cubes, hover."""
        near = max(abs(c - s) for c, s in zip(frame.fcu_position, self.config.start_point))
        speed = math.sqrt(sum(v * v for v in frame.velocity))
        patient = self._reset_from is not None and frame.t - self._reset_from >= RESET_PATIENCE_S
        if not ((near <= RESET_BOX_M and speed <= RESET_BOX_SPEED)
                or (patient and near <= self.config.pos_toll_RL and speed <= RESET_RELAXED_SPEED)):
            return
        self.allocator.reset()
        self.memory.reset()
        self.guidance.reset()
        self.t_scan_end = frame.t if self.config.clock_from_reset else None  # the episode clock's start
        positions = self.world.place_targets(self.episode)
        self.true_targets = [[round(x, 4), round(y, 4)] for x, y in positions]
        if self.preinit_targets:
            self.allocator.preinitialise(np.array(positions))
        self.phase = Phase.HOVER
        self.hold_xy = (self.config.start_point[0], self.config.start_point[1])
        out.statuses.append(self.status(frame.t, protocol.ACTION_RESET, protocol.RESULT_RESET_DONE,
                                        true_targets=self.true_targets))

    def _end_scan(self, frame: FrameInput, out: FrameResult) -> None:
        if self.t_scan_end is None:  # the episode clock starts at the first scan's end, not at a rescan
            self.t_scan_end = frame.t
        self.phase = Phase.HOVER
        self.hold_xy = (frame.position[0], frame.position[1])
        out.statuses.append(self.status(frame.t, protocol.ACTION_SCAN, protocol.RESULT_SCAN_DONE))

    def _chase(self, frame: FrameInput, out: FrameResult) -> None:
        """One guidance step toward the chosen row; forget it when it is not where memory says, end at reach."""
        targ_LOC = self.allocator.targ_LOC
        if self.config.drop_reached_row and self.memory.is_reached(self.target, targ_LOC):
            self._followed_row_reached(frame, out)
            return
        row = store_index(targ_LOC, frame.seen_xy)[self.target]
        cmd = self.guidance.command(self.target, targ_LOC, frame.position[:2], frame.yaw,
                                    frame.pid_state[row] if row >= 0 else None, frame.velocity[:2])
        out.mode = cmd.mode.value
        self.last_cmd = (cmd.vx, cmd.vy, cmd.yaw_rate)
        stored = targ_LOC[self.target]
        near = math.hypot(stored[0] - frame.position[0], stored[1] - frame.position[1]) < LOST_RADIUS_M
        self._unseen_near = self._unseen_near + 1 if near and not cmd.mode.is_visual else 0
        if self.config.lost_after and self._unseen_near >= self.config.lost_after:
            self._forget_target(frame, stored, out)
        if cmd.reached:
            self._target_reached(frame, out)

    def _followed_row_reached(self, frame: FrameInput, out: FrameResult) -> None:
        """The followed row now holds a target reached before (state_cam shows it reached): its row was merged
        into that target's, or its estimate drifted onto it (position noise, 6.2). Flying on would count that
        target a second time and end the episode with a cube never visited; hover and let the policy choose
        again, as for a phantom row. The flag is TargetMemory's, nearest first within targ_LOC_toll: the same one
        the policy sees, so a row given up here is one it would not choose."""
        self._give_up_target(frame, out, f"target row {self.target} now holds a target already reached; "
                                         "choose again")

    def _forget_target(self, frame: FrameInput, stored: np.ndarray, out: FrameResult) -> None:
        """Over the stored position and still nothing in view: a phantom row (noise), forget it."""
        self.allocator.forget(self.target)
        self._give_up_target(frame, out, f"target row {self.target} not found at its stored position "
                                         f"({stored[0]:.1f}, {stored[1]:.1f}); forgetting it")

    def _give_up_target(self, frame: FrameInput, out: FrameResult, why: str) -> None:
        """Stop chasing the followed row: warn ``why``, hover, answer the policy ``unknown_target`` (lost)."""
        self.world.log("warn", why)
        self._hover_here(frame)
        self.last_cmd = (0.0, 0.0, 0.0)
        out.statuses.append(self.status(frame.t, self.target, protocol.RESULT_UNKNOWN_TARGET, target=self.target,
                                        lost=True))

    def _target_reached(self, frame: FrameInput, out: FrameResult) -> None:
        target_xy = self.allocator.targ_LOC[self.target]
        self._log_leg(frame.t, target_xy)
        self.memory.mark_reached(self.target, target_xy)
        truth = self.world.true_uav_xy()
        self._hover_here(frame)
        reason = self.done_reason(frame)
        out.statuses.append(self.status(frame.t, self.target, protocol.RESULT_REACHED, target=self.target,
                                        uav_xy=[round(frame.position[0], 4), round(frame.position[1], 4)],
                                        uav_true_xy=truth, target_xy=[round(float(c), 4) for c in target_xy],
                                        done_reason=reason))
        if reason is not None:
            self.phase = Phase.DONE

    def _hover_here(self, frame: FrameInput) -> None:
        self.phase = Phase.HOVER
        self.hold_xy = (frame.position[0], frame.position[1])

    def _log_leg(self, t: float, target_xy: Sequence[float]) -> None:
        if self._leg_start is None:
            return
        t0, x0, y0, yaw0 = self._leg_start
        self.world.log_leg({"from_xy": [round(x0, 4), round(y0, 4)], "from_yaw": round(yaw0, 5),
                            "to_xy": [round(float(target_xy[0]), 4), round(float(target_xy[1]), 4)],
                            "travel_time_s": round(t - t0, 3)})
        self._leg_start = None

    # --- the answer ---------------------------------------------------------------------------------------------

    def setpoint(self, t: float, yaw: float) -> SetpointCommand:
        """The setpoint of the current phase at sim time ``t`` (``yaw``: the UAV's, held while hovering)."""
        c = self.config
        if self.phase in (Phase.IDLE, Phase.RESET):
            target = c.start_point if self.phase == Phase.RESET else (self.hold_xy[0], self.hold_xy[1],
                                                                       c.start_point[2])
            return SetpointCommand(SetpointKind.POSITION_YAW, position=tuple(target), yaw=c.start_yaw)
        if self.phase == Phase.SCAN:
            return SetpointCommand(SetpointKind.POSITION_YAW, position=tuple(c.start_point), yaw=self.scan_yaw(t))
        if self.phase == Phase.CHASE:
            vx, vy, yaw_rate = self.last_cmd
            return SetpointCommand(SetpointKind.BODY_VELOCITY, velocity=(vx, vy, self.vz_cmd), yaw_rate=yaw_rate)
        # HOVER / DONE: hold x, y; z from the downward camera's PID
        return SetpointCommand(SetpointKind.HOLD_XY_VZ, position=(self.hold_xy[0], self.hold_xy[1], 0.0),
                               velocity=(0.0, 0.0, self.vz_cmd), yaw=yaw)

    def scan_yaw(self, t: float) -> float:
        """Yaw (rad) of the scan at sim time ``t``: linear along each leg of the plan, then its last yaw."""
        t0, yaw0 = self.scan_from
        for t_end, yaw_end in self.scan_plan:
            if t <= t_end:
                frac = (t - t0) / max(t_end - t0, 1e-6)
                return yaw0 + frac * (yaw_end - yaw0)
            t0, yaw0 = t_end, yaw_end
        return self.scan_plan[-1][1] if self.scan_plan else yaw0
