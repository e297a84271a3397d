"""The follow behaviour: search, centre, follow, wait on an obstacle, re-acquire, as a `transitions` machine.

The machine is declared as data (STATES, TRANSITIONS) so it can be printed
and tested trigger by trigger. Each tick, `step()` derives events from the
percept and the base state, fires at most the triggers that apply (safety
first: an obstacle is checked against the command about to go out), and
computes the command for the state it ends in. Every change is logged with
its reason and kept in `changes` for the run summary.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace

from transitions import Machine

from behaviours.decoys import DecoyMemory
from behaviours.follow_config import FollowConfig
from behaviours.pid import Pid
from behaviours.retrace import BodyTrail
from behaviours.shaping import Shaper
from behaviours.target_track import TargetTrack, TrackPoint
from behaviours.types import Behaviour, Command
from core.types import BaseState, DriveLimits, PanTiltLimits, PanTiltState
from vision.types import Percept, TargetEstimate

log = logging.getLogger(__name__)

STATES = ["search", "centre", "follow", "wait_on_obstacle", "reacquire"]

TRANSITIONS = [
    {"trigger": "obstacle", "source": ["search", "centre", "follow", "reacquire"], "dest": "wait_on_obstacle"},
    {"trigger": "way_clear", "source": "wait_on_obstacle", "dest": "centre", "conditions": "target_visible"},
    {"trigger": "way_clear", "source": "wait_on_obstacle", "dest": "reacquire", "conditions": "target_recent"},
    {"trigger": "way_clear", "source": "wait_on_obstacle", "dest": "search"},
    {"trigger": "target_found", "source": "reacquire", "dest": "follow", "conditions": "is_centred"},
    {"trigger": "target_found", "source": ["search", "reacquire"], "dest": "centre"},
    {"trigger": "centred", "source": "centre", "dest": "follow"},
    {"trigger": "off_centre", "source": "follow", "dest": "centre"},
    {"trigger": "target_lost", "source": ["centre", "follow"], "dest": "reacquire"},
    {"trigger": "give_up", "source": "reacquire", "dest": "search"},
]


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class StateChange:
    time: float
    source: str
    dest: str
    reason: str


class FollowBehaviour(Behaviour):
    """Percept and base state in, command out; no I/O, no globals."""

    def __init__(self, config: FollowConfig, rate: float, head_limits: PanTiltLimits | None = None,
                 drive_limits: DriveLimits | None = None) -> None:
        self.cfg = config
        self.rate = rate
        self.head_limits = head_limits
        self.machine = Machine(model=self, states=STATES, transitions=TRANSITIONS, initial="search",
                               auto_transitions=False, ignore_invalid_triggers=True,
                               after_state_change="_after_change", send_event=True)
        c = config
        self.turn_pid = Pid(c.turn, -c.max_w, c.max_w)
        self.dist_pid = Pid(c.distance_pid, -c.max_reverse, c.max_v)
        step_lim = (head_limits.max_pan_rate / rate) if head_limits else math.inf
        tilt_lim = (head_limits.max_tilt_rate / rate) if head_limits else math.inf
        self.pan_pid = Pid(c.pan, -step_lim, step_lim)
        self.tilt_pid = Pid(c.tilt, -tilt_lim, tilt_lim)
        self.v_shaper = Shaper(c.max_accel, c.max_jerk)
        self.w_shaper = Shaper(c.max_angular_accel, c.max_angular_jerk)
        self.changes: list[StateChange] = []
        self._now = 0.0
        self._tick = 0
        self._target: TargetEstimate | None = None
        self._last_seen = -math.inf
        self._last_bearing = 0.0
        self._heading_at_seen = 0.0
        self._heading = 0.0
        self._entered = 0.0
        self._clear_since: float | None = None
        self._back_off_from: tuple[float, float] | None = None
        self._reason = ""
        self._say: str | None = None
        self._sweep_dir = 1.0
        self._sweep_pan: float | None = None
        self._pan_cmd: float | None = None
        self._tilt_cmd: float | None = None
        self._percept: Percept | None = None
        self._predicted: TargetEstimate | None = None
        self._sweeps_empty = 0
        self._body_turn_left = 0.0
        self._last_cmd = Command()
        self._motion_prev: tuple[float, float, float] | None = None  # (time, world bearing, range)
        self.target_turn_rate = 0.0  # rad/s, the target's bearing rate seen from a still robot
        self.target_range_rate = 0.0  # m/s, how fast the target moves away
        self.track = TargetTrack(velocity_filter=max(0.2, c.feedforward_filter))
        self._label: str | None = None  # the followed target's class: re-acquire only the same
        self._lost_side = 0.0  # +1 left, -1 right: where the target was heading when last seen
        self._lost_moving = False
        self.decoys = DecoyMemory()  # still look-alikes seen while the target moved: never re-acquired
        # tracks turned down this tick (another class, where a decoy stands, outside the gate), for attention
        self._declined: frozenset[int] = frozenset()
        self._swept = 0.0  # rad the re-acquire sweep has turned
        self._looked_at: float | None = None  # when re-acquiring first faced where the target should be
        self._last_distance = math.inf  # m, the followed target's range when last seen
        self._range_stop = False  # the present wait began on a range reading, not on contact
        # where the body has just been: a base with no ranger behind backs up fast only along it
        self.trail = BodyTrail(window=c.obstacle.retrace_time)
        self.drive_limits: DriveLimits | None = None
        self.chase_v = c.max_v
        self.set_drive_limits(drive_limits)

    def set_drive_limits(self, limits: DriveLimits | None) -> None:
        """The base's own limits (known once it is open): the chase speed and the braking distance come from them."""
        self.drive_limits = limits
        c = self.cfg
        top = limits.max_v if limits is not None else None
        if c.chase_v is not None:
            top = c.chase_v if top is None else min(c.chase_v, top)
        self.chase_v = max(c.max_v, top) if top is not None else c.max_v
        self.dist_pid.out_max = self.chase_v
        rev = c.max_reverse if c.chase_reverse is None else max(c.max_reverse, c.chase_reverse)
        if limits is not None:
            rev = min(rev, max(c.max_reverse, limits.max_v))
        self.chase_reverse = rev
        self.track.max_speed = 1.5 * self.chase_v  # faster than this the base could not follow anyway
        self.dist_pid.out_min = -rev

    # ---- conditions (named in TRANSITIONS) -------------------------------
    def target_visible(self, event=None) -> bool:
        return self._target is not None

    def target_recent(self, event=None) -> bool:
        return self._now - self._last_seen <= self.cfg.reacquire_time

    def is_centred(self, event=None) -> bool:
        return self._target is not None and abs(self._target.bearing) <= math.radians(self.cfg.centre_tolerance_deg)

    def _after_change(self, event) -> None:
        src = event.transition.source
        change = StateChange(self._now, src, self.state, self._reason)
        self.changes.append(change)
        log.info("state %s -> %s at %.2f s: %s", src, self.state, self._now, self._reason)
        self._entered = self._now
        if self.state in ("centre", "follow"):
            self.dist_pid.reset()
            self.turn_pid.reset()
        else:
            self._pan_cmd = self._tilt_cmd = None  # other states move the head themselves
        if self.state == "wait_on_obstacle":
            self._clear_since = None
        self._looked_at = None
        self._swept = 0.0
        if self.state == "search":
            self._sweeps_empty, self._body_turn_left, self._sweep_pan = 0, 0.0, None
            self._sweep_dir = self._search_direction()
        phrase = self.cfg.speech.get(self.state)
        if phrase:
            self._say = phrase

    def _fire(self, trigger: str, reason: str) -> bool:
        self._reason = reason
        before = self.state
        getattr(self, trigger)()
        return self.state != before

    @property
    def state_name(self) -> str:
        return self.state

    # ---- perception memory ----------------------------------------------
    def _observe(self, percept: Percept | None, state: BaseState) -> None:
        self._heading = state.pose.theta
        self.trail.add(self._now, state.pose.x, state.pose.y)
        t = percept.followed if percept is not None else None
        # a target the tracker only predicts is not seen, but it says where to look (re-acquire, seed 000)
        self._predicted = t if t is not None and t.predicted else None
        if t is not None and t.predicted:
            t = None
        self._declined = frozenset()
        if percept is not None and self.state in ("search", "reacquire"):
            # every candidate, not only the one attention follows: attention then passes over the ones
            # turned down, from the next frame on, for as long as they are (a confidence may still rise)
            self._declined = frozenset(o.id for o in percept.targets if not o.predicted
                                       and self._mismatch(o, state) not in (None, "confidence"))
        if t is not None and self.state in ("search", "reacquire") and not self._matches(t, state):
            t = None  # not the target's model (or far from where it should be): clutter, a twin
        if t is not None and t.distance is not None and not self.track.observe(
                percept.timestamp, state.pose.x, state.pose.y, state.pose.theta, t.bearing, t.distance):
            # a range the target could not have reached (a half-hidden or frame-cut target's): the bearing
            # stands, the range is the track's, so nothing downstream (distance loop, range rate, prediction)
            # drives at a person 0.5 m away as if 15 m off
            p = self.track.predict(percept.timestamp, self.cfg.predict_time)
            t = replace(t, distance=max(0.0, math.hypot(p.x - state.pose.x, p.y - state.pose.y)))
        self._target = t
        if t is not None:
            self._estimate_motion(percept.timestamp, t, state)
        else:
            self._motion_prev = None
        if t is not None:
            self._last_seen = self._now
            self._last_bearing = t.bearing
            self._heading_at_seen = state.pose.theta
            if self.state in ("centre", "follow") and t.label:
                self._label = t.label
            if t.distance is not None:
                # the smoothed track's range, not the last reading: a half-hidden target's range jumps
                self._last_distance = math.hypot(self.track.x - state.pose.x, self.track.y - state.pose.y)
                self._note_heading(state)
                if self.state in ("centre", "follow") and self._moving():
                    self._note_decoys(percept, t, state)

    def _note_decoys(self, percept: Percept, t: TargetEstimate, state: BaseState) -> None:
        """Other candidates of the target's class in a frame where the followed target moves."""
        for o in percept.targets:
            if o.id == t.id or o.predicted or o.distance is None or (t.label and o.label and o.label != t.label):
                continue
            ox, oy = self._world(o, state)
            self.decoys.observe(o.id, ox, oy, o.distance, self.track.x, self.track.y, percept.timestamp)

    @staticmethod
    def _world(t: TargetEstimate, state: BaseState) -> tuple[float, float]:
        a = state.pose.theta + t.bearing
        d = t.distance or 0.0
        return state.pose.x + d * math.cos(a), state.pose.y + d * math.sin(a)

    @property
    def declined_tracks(self) -> frozenset[int]:
        """Track ids found not to be the target in this tick's percept, for the perception's attention to
        pass over (the loop hands them on): searching and re-acquiring only, never while following."""
        return self._declined

    def _matches(self, t: TargetEstimate, state: BaseState) -> bool:
        return self._mismatch(t, state) is None

    def _mismatch(self, t: TargetEstimate, state: BaseState) -> str | None:
        """Why a candidate seen while searching is not the target (None: it is): too little confidence,
        another class, where a still look-alike stood, or (while re-acquiring a track) far from where the
        track says the target is."""
        c = self.cfg
        if t.confidence < c.reacquire_confidence:
            return "confidence"
        if self._label is not None and t.label and t.label != self._label:
            return "class"
        if t.distance is not None and self.decoys.decoys:
            cx, cy = self._world(t, state)
            if self.decoys.near(cx, cy, t.distance):
                return "decoy"  # where a look-alike stood still while the target moved
        if self.state == "reacquire" and self.track.valid and t.distance is not None:
            lost_for = max(0.0, self._now - self._last_seen)
            p = self.track.predict(self._now, c.predict_time)
            cx, cy = self._world(t, state)
            # Whichever way it turned since, the target is no farther from where it was last seen than its
            # speed times the time lost (a disc round the last sighting: one round the prediction would
            # reach twice as far ahead); the range of a half-hidden target reads long, so the gate grows
            # with the range as well
            gate = c.reacquire_gate + p.speed * lost_for + 0.2 * t.distance
            if math.hypot(cx - self.track.x, cy - self.track.y) > gate:
                return "gate"
        return None

    def _note_heading(self, state: BaseState) -> None:
        """Which side the target is moving toward, seen from the robot (for the search's first turn). A track
        just restarted (a gap in the sightings) has no velocity yet: what was known before it stands."""
        if self.track.samples < 3:
            return
        p = self.track.predict(self._now, 0.0)
        self._lost_moving = p.speed > self.cfg.moving_speed
        rx, ry = p.x - state.pose.x, p.y - state.pose.y
        r = math.hypot(rx, ry)
        lateral = (rx * p.vy - ry * p.vx) / r if r > 1e-6 else 0.0  # > 0: moving round the robot to its left
        self._lost_side = math.copysign(1.0, lateral) if abs(lateral) > self.cfg.moving_speed / 2 else 0.0

    def _search_direction(self) -> float:
        """Start the search on the side the target left the frame by (last seen beyond recentre_deg off
        centre), else the side it was last moving toward; else where it was last seen."""
        if abs(self._last_bearing) > math.radians(self.cfg.recentre_deg):
            return 1.0 if self._last_bearing > 0 else -1.0
        if self._lost_side:
            return self._lost_side
        return 1.0 if self._last_bearing >= 0 else -1.0

    def _estimate_motion(self, stamp: float, t: TargetEstimate, state: BaseState) -> None:
        """The target's own motion (world bearing rate, range rate), for feedforward: the loops then only correct."""
        world_bearing = state.pose.theta + t.bearing
        prev = self._motion_prev
        if t.distance is None:
            self._motion_prev = None
            return
        if prev is not None and stamp > prev[0]:
            dt = stamp - prev[0]
            raw_turn = _wrap(world_bearing - prev[1]) / dt
            raw_range = (t.distance - prev[2]) / dt + state.v * math.cos(t.bearing)
            tau = self.cfg.feedforward_filter
            a = dt / (tau + dt) if tau > 0 else 1.0
            self.target_turn_rate += a * (raw_turn - self.target_turn_rate)
            self.target_range_rate += a * (raw_range - self.target_range_rate)
        elif prev is None:
            self.target_turn_rate = self.target_range_rate = 0.0
        if prev is None or stamp > prev[0]:
            self._motion_prev = (stamp, world_bearing, t.distance)

    def predicted_bearing(self) -> float:
        """Where the target should be now when the tracker has given up predicting it: the last bearing
        less the body's turn since."""
        return _wrap(self._last_bearing - _wrap(self._heading - self._heading_at_seen))

    # ---- safety -----------------------------------------------------------
    def _hazard(self, state: BaseState, v: float, margin: float = 0.0) -> str | None:
        if state.bumped:
            return "bumper pressed"
        if state.cliff:
            return "cliff detected"
        if state.wheel_dropped:
            return "wheel dropped"
        if any(state.stalled):
            return "motor stalled (pushing against something the sensors did not see)"
        if abs(v) < 1e-3:
            return None
        heading = 0.0 if v > 0 else math.pi
        cone = math.radians(self.cfg.obstacle.cone_deg)
        limit = self.cfg.obstacle.stop_distance + margin
        for r in state.ranges:
            if r.distance is not None and abs(_wrap(r.angle - heading)) <= cone and r.distance < limit:
                return f"range {r.distance:.2f} m at {math.degrees(r.angle):+.0f} deg in the direction of travel"
        return None

    def _rear_hazard(self, state: BaseState) -> str | None:
        """What stops a back-off: a cliff, a wheel drop or a range behind (the front bumper is what we back away from)."""
        if state.cliff:
            return "cliff detected"
        if state.wheel_dropped:
            return "wheel dropped"
        cone = math.radians(self.cfg.obstacle.cone_deg)
        for r in state.ranges:
            if r.distance is not None and abs(_wrap(r.angle - math.pi)) <= cone and r.distance < self.cfg.obstacle.stop_distance:
                return f"range {r.distance:.2f} m behind"
        return None

    def _clamp_head(self, pan: float | None, tilt: float | None) -> tuple[float | None, float | None]:
        lim = self.head_limits
        if lim is None:
            return pan, tilt
        if pan is not None:
            pan = min(max(pan, lim.pan_min), lim.pan_max)
        if tilt is not None:
            tilt = min(max(tilt, lim.tilt_min), lim.tilt_max)
        return pan, tilt

    # ---- the step ---------------------------------------------------------
    def step(self, percept: Percept | None, state: BaseState, now: float,
             head: PanTiltState | None = None) -> Command:
        self._now = now
        self._tick += 1
        self._say = None
        self._percept = percept
        self._observe(percept, state)
        self._events(state)
        cmd = self._command(state, head)
        if self.state != "wait_on_obstacle":
            why = self._hazard(state, cmd.v)
            if why is not None:
                # a range reading (nothing touched): turning in place stays clear of it (the rule is about
                # the direction of travel), so the wait may turn to look for a target out of sight
                self._range_stop = why.startswith("range")
                self._fire("obstacle", why)
                cmd = self._command(state, head)
        return self._finish(cmd, now)

    def _events(self, state: BaseState) -> None:
        c = self.cfg
        s = self.state
        if s == "wait_on_obstacle":
            wanted_v = 0.1 if self._target is not None else 0.0
            blocked = self._hazard(state, wanted_v if wanted_v else 0.1, margin=c.obstacle.clear_margin)
            if self._back_off_from is not None:
                return
            if blocked is None:
                if self._clear_since is None:
                    self._clear_since = self._now
                if self._now - self._clear_since >= c.obstacle.clear_hold:
                    self._fire("way_clear", f"clear for {c.obstacle.clear_hold:.1f} s")
            else:
                self._clear_since = None
            return
        seen = self._target is not None
        lost_for = self._now - self._last_seen
        if s in ("search", "reacquire") and seen:
            self._fire("target_found", f"target at {math.degrees(self._target.bearing):+.1f} deg")
        elif s in ("centre", "follow") and not seen and lost_for > c.lost_after:
            self._fire("target_lost", f"not seen for {lost_for:.2f} s")
        elif s == "reacquire" and lost_for > c.reacquire_time and (
                not 0.0 < self._swept < 2.0 * math.pi or lost_for > c.reacquire_time + 2.0 * math.pi / c.max_w + 1.0):
            # a sweep once begun goes on round once: a target circling the robot is not outrun by the
            # search's slower turn in the same direction
            self._fire("give_up", f"not found within {max(c.reacquire_time, lost_for):.1f} s")
        s = self.state
        if s == "centre" and seen and self.is_centred():
            self._fire("centred", f"bearing {math.degrees(self._target.bearing):+.1f} deg within tolerance")
        elif s == "follow" and seen and abs(self._target.bearing) > math.radians(c.recentre_deg):
            self._fire("off_centre", f"bearing {math.degrees(self._target.bearing):+.1f} deg")

    def _command(self, state: BaseState, head: PanTiltState | None) -> Command:
        s = self.state
        if s == "wait_on_obstacle":
            return self._wait_command(state)
        if s == "search":
            return self._search_command(state, head)
        if s == "reacquire":
            if self._chasing_track():
                return self._predict_command(state, head, "re-acquiring")
            return self._look_command(state, head)
        return self._track_command(state, head)

    def _look_command(self, state: BaseState, head: PanTiltState | None) -> Command:
        """Re-acquiring past the prediction's horizon (or for a target lost standing): turn toward where the
        target should be. A target lost while moving that is not there once the body faces that way (or
        that was lost close by, where no bearing means much) has gone on: sweep toward the side it was
        going, at the body's top turn rate, rather than stare at empty floor until the search starts."""
        c = self.cfg
        if self._lost_moving and self.track.valid:  # past the prediction's horizon: look where it ended
            b = self._track_bearing(state)
        else:
            b = self._predicted.bearing if self._predicted is not None else self.predicted_bearing()
        pan = self._head_hold(head)
        if self._lost_moving or self._last_distance < c.close_loss * c.distance:
            close = self._last_distance < c.close_loss * c.distance
            if self._looked_at is None and (close or abs(b) <= math.radians(c.centre_tolerance_deg)):
                self._looked_at = self._now
            if self._looked_at is not None and self._now - self._looked_at >= (0.0 if close else c.reacquire_look):
                cand = self._predicted
                if cand is not None and abs(cand.bearing) < math.pi / 2:  # a candidate the tracker does not trust yet
                    w = math.copysign(min(c.max_w, abs(cand.bearing) * c.turn.kp), cand.bearing)
                    return Command(0.0, w, pan=pan, reason=f"re-acquiring: turning toward a candidate "
                                                           f"({math.degrees(cand.bearing):+.0f} deg)")
                side = self._search_direction()
                self._swept += abs(self.w_shaper.value) / self.rate
                return Command(0.0, side * c.max_w, pan=pan, reason="re-acquiring: not where it should be, "
                                                                    f"sweeping {'left' if side > 0 else 'right'}")
        w = math.copysign(min(c.reacquire_rate, abs(b) * c.turn.kp), b) if abs(b) > 0.02 else 0.0
        return Command(0.0, w, pan=pan, reason=f"looking where the target should be ({math.degrees(b):+.0f} deg)")

    def _track_command(self, state: BaseState, head: PanTiltState | None) -> Command:
        c, t, now = self.cfg, self._target, self._now
        if t is None:  # briefly unseen but not yet lost: go on toward a moving target's track, else hold still
            if self.state == "follow" and self._chasing_track():
                return self._predict_command(state, head, "target briefly unseen")
            return Command(0.0, 0.0, reason="target briefly unseen")
        pan = tilt = None
        if head is not None and self.head_limits is not None:
            # the target's angle in the image, from the head's pose when the frame was taken
            cap_pan, cap_tilt = (self._percept.pan, self._percept.tilt) if self._percept is not None else (head.pan, head.tilt)
            pan = self._head_base("pan", head.pan) + self.pan_pid.update(0.0, -(t.bearing - cap_pan), float(self._tick))
            self._pan_cmd = pan
            if c.track_tilt:
                tilt = self._head_base("tilt", head.tilt) + self.tilt_pid.update(
                    0.0, -(t.elevation - cap_tilt), float(self._tick))
                self._tilt_cmd = tilt
            w = max(-c.max_w, min(c.max_w, c.head_return_gain * head.pan))
        else:
            w = self.turn_pid.update(0.0, -t.bearing, now)
        ff = c.feedforward if self.state == "follow" else 0.0
        w = max(-c.max_w, min(c.max_w, w + ff * self.target_turn_rate))
        if t.distance is None or (self.state == "centre" and not self._moving()):
            return Command(0.0, w, pan=pan, tilt=tilt, reason="centring")
        # a moving target is not waited for while centring: its distance is kept all along (a target
        # walking round the robot close by would otherwise come under the camera before it is centred)
        ff = c.feedforward if self._moving() else ff
        error = t.distance - c.distance
        rate = self.target_range_rate
        if rate > 0 and error < 0:
            # already inside the set distance: the receding-rate estimate lags a target turning back at the
            # robot (a sharp turn), so its feedforward fades out over one tolerance band and the base brakes
            rate *= max(0.0, 1.0 + error / self.cfg.chase_ramp)
        v = self.dist_pid.update(0.0, -error, now) + ff * rate
        v = max(-self._reverse_cap(error, state), min(self._speed_cap(error, state), v)) * max(0.0, math.cos(t.bearing))
        why = "centring" if self.state == "centre" else "following"
        return Command(v, w, pan=pan, tilt=tilt, reason=f"{why} at {t.distance:.2f} m")

    def _moving(self) -> bool:
        """The target is moving now (its track's speed), not just seen once."""
        return self.track.valid and self.track.predict(self._now, 0.0).speed > self.cfg.moving_speed

    def _reverse_cap(self, error: float, state: BaseState) -> float:
        """Backing-up speed limit: max_reverse for a target standing too close, rising to chase_reverse as a
        target comes at the robot (a sharp-turning path folding back); braked by any range behind where a
        ranger covers the rear. A base that cannot see behind it backs up faster than max_reverse only
        along its own path of the last `obstacle.retrace_time` s (ground the body has just covered, seen
        ahead on the way in), braked to stop before that path ends; elsewhere never faster than max_reverse."""
        c = self.cfg
        if self.chase_reverse <= c.max_reverse or self.target_range_rate >= -c.moving_speed:
            return c.max_reverse
        share = min(1.0, max(0.0, -error / c.chase_ramp))
        cap = c.max_reverse + share * (self.chase_reverse - c.max_reverse)
        cap = max(cap, min(self.chase_reverse, -self.target_range_rate + c.distance_pid.kp * max(0.0, -error)))
        if self._sees_behind(state):
            return self._braked(cap, c.max_reverse, self._nearest_in_cone(state, math.pi))
        if c.obstacle.retrace_time <= 0:
            return c.max_reverse  # no ranger covers the rear and no retracing: never back up blind faster
        decel = self.drive_limits.max_accel if self.drive_limits is not None else c.max_accel
        room = self.trail.room_behind(state.pose.x, state.pose.y, state.pose.theta,
                                      limit=cap * cap / (2.0 * decel) + 0.1)
        return self._brake_within(cap, c.max_reverse, room)

    def _sees_behind(self, state: BaseState) -> bool:
        """A ranger points into the rear cone (with or without an echo now): backing up is not blind."""
        cone = math.radians(self.cfg.obstacle.cone_deg)
        return any(abs(_wrap(r.angle - math.pi)) <= cone for r in state.ranges)

    def _nearest_in_cone(self, state: BaseState, heading: float) -> float | None:
        """The nearest echo within the obstacle cone about `heading` (0 ahead, pi behind), if any."""
        cone = math.radians(self.cfg.obstacle.cone_deg)
        near = [r.distance for r in state.ranges
                if r.distance is not None and abs(_wrap(r.angle - heading)) <= cone]
        return min(near) if near else None

    def _braked(self, cap: float, floor: float, nearest: float | None) -> float:
        """`cap`, lowered so the base can still brake (at its own deceleration) before the stop distance from
        `nearest`; never below `floor`, the speed the obstacle rules themselves govern."""
        if nearest is None:
            return cap
        c = self.cfg
        return self._brake_within(cap, floor, nearest - c.obstacle.stop_distance - c.obstacle.clear_margin)

    def _brake_within(self, cap: float, floor: float, room: float) -> float:
        """`cap`, lowered so the base can stop (at its own deceleration) within `room` m; never below `floor`."""
        c = self.cfg
        decel = self.drive_limits.max_accel if self.drive_limits is not None else c.max_accel
        return min(cap, max(floor, math.sqrt(2.0 * decel * max(0.0, room))))

    def _speed_cap(self, error: float, state: BaseState) -> float:
        """Forward speed limit: the cruise speed (max_v) near the set distance or for a target that is not
        moving away, rising to the chase speed as the target pulls away or outruns the cruise speed; above cruise, never faster than lets the base
        brake (at its own deceleration) before the obstacle stop distance."""
        c = self.cfg
        if self.chase_v <= c.max_v or self.target_range_rate <= c.moving_speed:
            return c.max_v  # a target standing (or coming back) is approached at the cruise speed
        share = min(1.0, max(0.0, error / c.chase_ramp))
        cap = c.max_v + share * (self.chase_v - c.max_v)
        if error > 0:
            cap = max(cap, min(self.chase_v, self.target_range_rate + c.distance_pid.kp * error))
        return self._braked(cap, c.max_v, self._nearest_in_cone(state, 0.0))


    def _chasing_track(self) -> bool:
        """Whether to drive toward the predicted track: the target was moving when last seen, not long ago."""
        c = self.cfg
        return (c.predict_time > 0 and self._lost_moving and self.track.valid
                and self._now - self._last_seen <= c.predict_time)

    def _track_bearing(self, state: BaseState) -> float:
        p = self.track.predict(self._now, self.cfg.predict_time)
        return _wrap(math.atan2(p.y - state.pose.y, p.x - state.pose.x) - state.pose.theta)

    def _predict_command(self, state: BaseState, head: PanTiltState | None, why: str) -> Command:
        """Turn (head and body) and drive toward where the target's track says it is now."""
        c = self.cfg
        p: TrackPoint = self.track.predict(self._now, c.predict_time)
        pose = state.pose
        rx, ry = p.x - pose.x, p.y - pose.y
        b = _wrap(math.atan2(ry, rx) - pose.theta)
        d = math.hypot(rx, ry)
        pan = None
        if head is not None and self.head_limits is not None:
            pan = b  # the head looks straight at the prediction (clamped to its range on the way out)
        # the prediction's own bearing rate (its speed across the line of sight over its range) as feedforward:
        # a target passing close by sweeps round faster than the bearing error alone would turn the body
        across = (rx * p.vy - ry * p.vx) / (d * max(d, c.distance / 2)) if d > 1e-6 else 0.0
        w = max(-c.max_w, min(c.max_w, c.turn.kp * b + c.feedforward * across))
        if self._last_distance < c.close_loss * c.distance:
            # lost close by: under the camera or passing beside it, where the bearing of a point this near
            # means little; back off to widen the view and turn hard toward the side it was going
            side = self._search_direction()
            w = side * c.max_w
            return Command(-self._reverse_cap(-c.distance, state), w, pan=pan,
                           reason=f"{why}: lost close by, backing off and turning {'left' if side > 0 else 'right'}")
        along = (p.vx * rx + p.vy * ry) / d if d > 1e-6 else 0.0  # the target's speed away from the robot
        v = c.distance_pid.kp * (d - c.distance) + along
        # too close (a target that came at the robot and went under the camera): back off to see it again
        v = max(-self._reverse_cap(d - c.distance, state), min(self._speed_cap(d - c.distance, state), v)) \
            * max(0.0, math.cos(b))
        return Command(v, w, pan=pan, reason=f"{why}: toward the predicted track ({math.degrees(b):+.0f} deg, {d:.1f} m)")

    def _head_base(self, axis: str, reported: float) -> float:
        """Where the head was last told to go: the next step adds to that, not to a reported position
        that lags the head (VISCA answers position inquiries every poll interval). Re-synced from the
        report when the two part by more than 0.2 rad (the head was clipped at a limit or moved by hand)."""
        cmd = self._pan_cmd if axis == "pan" else self._tilt_cmd
        if cmd is None or abs(cmd - reported) > 0.2:
            return reported
        return cmd

    def _head_hold(self, head: PanTiltState | None) -> float | None:
        return None if head is None else head.pan

    def _search_command(self, state: BaseState, head: PanTiltState | None) -> Command:
        sc = self.cfg.search
        direction = self._search_direction()
        cand = self._predicted
        if cand is not None and sc.mode != "sweep" and abs(cand.bearing) < math.pi / 2:
            # a candidate the tracker has but does not trust yet (too new, or just slipped out of the frame's
            # edge): turning on past it would lose it; turn toward it, no faster than the search turns
            b = cand.bearing
            w = math.copysign(min(sc.rate, abs(b) * self.cfg.turn.kp), b)
            return Command(0.0, w, reason=f"searching: turning toward a candidate ({math.degrees(b):+.0f} deg)")
        if sc.mode == "circle":
            return Command(sc.circle_speed, direction * sc.circle_speed / sc.circle_radius, reason="searching: circle")
        if sc.mode == "sweep" and head is not None and self.head_limits is not None:
            if self._body_turn_left > 0:
                dw = sc.rate / self.rate
                self._body_turn_left -= dw
                self._sweep_pan = 0.0
                return Command(0.0, direction * sc.rate, pan=0.0, reason="searching: turning the body after an empty sweep")
            lim = min(math.radians(sc.sweep_range_deg), self.head_limits.pan_max, -self.head_limits.pan_min)
            step = math.radians(sc.sweep_rate_deg) / self.rate
            if self._sweep_pan is None:  # start from where the head is; then integrate our own command,
                self._sweep_pan = head.pan  # since a reported position lags and would slow the sweep
            pan = self._sweep_pan + self._sweep_dir * step
            if abs(pan) >= lim:
                pan = math.copysign(lim, pan)
                self._sweep_dir = -self._sweep_dir
                self._sweeps_empty += 1
                if self._sweeps_empty % 2 == 0:  # one full left-right sweep was empty
                    self._body_turn_left = math.radians(sc.body_turn_deg)
            self._sweep_pan = pan
            return Command(0.0, 0.0, pan=pan, tilt=0.0, reason="searching: sweeping the head")
        return Command(0.0, direction * sc.rate, reason="searching: rotating")

    def _wait_command(self, state: BaseState) -> Command:
        ob = self.cfg.obstacle
        if state.bumped and ob.back_off > 0 and self._back_off_from is None:
            self._back_off_from = (state.pose.x, state.pose.y)
        if self._back_off_from is not None:
            x0, y0 = self._back_off_from
            behind = self._rear_hazard(state)
            if behind is None and math.hypot(state.pose.x - x0, state.pose.y - y0) < ob.back_off:
                return Command(-ob.back_off_speed, 0.0, reason="backing off after a bump")
            if behind is not None:
                log.info("back-off cut short at %.2f s: %s", self._now, behind)
            self._back_off_from = None
        contact = state.bumped or state.cliff or state.wheel_dropped or any(state.stalled)
        if (self._range_stop and not contact and self._target is None and self._now > self._entered
                and self._now - self._last_seen > self.cfg.lost_after):
            # stopped short of something ahead with the target out of sight: waiting facing it would wait
            # for ever for a wall or a box to go; turning in place (no travel toward it) looks for the
            # target, and once the front is clear the wait ends as ever
            side = self._search_direction()
            return Command(0.0, side * self.cfg.search.rate,
                           reason=f"waiting: {self._reason}; turning {'left' if side > 0 else 'right'} to look")
        return Command(0.0, 0.0, reason=f"waiting: {self._reason}")

    def _finish(self, cmd: Command, now: float) -> Command:
        if self.state == "wait_on_obstacle":
            # a safety stop is not ramped: forward motion and turning end in this tick
            if self.v_shaper.value > 0 or cmd.v >= 0:
                self.v_shaper.reset_to(0.0, now)
            v = self.v_shaper(cmd.v, now) if cmd.v < 0 else 0.0
            # turning stops at once too; only a later tick's turn in place to look (never the stop's own
            # tick) ramps up again
            w = self.w_shaper(cmd.w, now) if cmd.w != 0.0 and now > self._entered else self.w_shaper.reset_to(0.0, now)
        else:
            v = self.v_shaper(cmd.v, now)
            w = self.w_shaper(cmd.w, now)
        pan, tilt = self._clamp_head(cmd.pan, cmd.tilt)
        out = Command(v, w, pan=pan, tilt=tilt, say=self._say, reason=cmd.reason)
        self._last_cmd = out
        return out
