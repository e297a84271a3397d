"""Configuration of the follow behaviour (SI units; defaults from the seeds where they give one)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from behaviours.pid import PidGains
from core.schema import spec


@dataclass
class SearchConfig:
    """How to look for a target nobody has seen yet (or lost for good)."""

    mode: Literal["rotate", "circle", "sweep"] = spec(
        "rotate", doc="rotate in place (seed 001), drive a circle (seed 002), or sweep the PTZ head first and "
                      "turn the body only when a sweep is empty (seed 000)")
    rate: float = spec(0.62, gt=0.0, le=3.0, unit="rad/s", doc="turn rate while rotating (seed 001: 0.62)")
    circle_speed: float = spec(0.12, gt=0.0, le=1.0, unit="m/s", doc="forward speed on the search circle")
    circle_radius: float = spec(0.6, gt=0.05, le=10.0, unit="m", doc="radius of the search circle")
    sweep_range_deg: float = spec(90.0, gt=0.0, le=180.0, unit="deg", doc="head sweeps +/- this far")
    sweep_rate_deg: float = spec(60.0, gt=0.0, le=400.0, unit="deg/s", doc="head sweep speed")
    body_turn_deg: float = spec(180.0, gt=0.0, le=360.0, unit="deg", doc="body turn after an empty sweep")


@dataclass
class ObstacleConfig:
    """When to stop for something in the way, and when to go on."""

    stop_distance: float = spec(0.4, ge=0.0, le=5.0, unit="m", doc="stop when a range reading in the direction of travel is shorter")
    cone_deg: float = spec(35.0, gt=0.0, le=180.0, unit="deg", doc="half-angle around the direction of travel that counts")
    clear_hold: float = spec(1.0, ge=0.0, le=60.0, unit="s", doc="the way must be clear this long before resuming")
    clear_margin: float = spec(0.1, ge=0.0, le=2.0, unit="m", doc="hysteresis: clear means beyond stop_distance + this")
    back_off: float = spec(0.0, ge=0.0, le=1.0, unit="m", doc="after a bump, back off this far (0: do not)")
    back_off_speed: float = spec(0.08, gt=0.0, le=0.5, unit="m/s", doc="speed of the back-off")
    retrace_time: float = spec(10.0, ge=0.0, le=60.0, unit="s",
                               doc="a base with no ranger behind backs off a target coming at it faster than "
                                   "max_reverse (up to chase_reverse) only along its own path of the last this "
                                   "many s, braking to stop before that path ends (0: never faster than max_reverse)")


@dataclass
class FollowConfig:
    """Search, centre, follow, wait on an obstacle, re-acquire."""

    type: Literal["follow"] = "follow"
    distance: float = spec(1.0, gt=0.1, le=10.0, unit="m", doc="distance to hold (seed 002: 1 m)")
    max_v: float = spec(0.2, gt=0.0, le=2.0, unit="m/s", doc="cruise speed: the cap near the set distance (seed 001: 0.2 m/s); the target pulling away lifts it to chase_v")
    max_reverse: float = spec(0.1, ge=0.0, le=1.0, unit="m/s", doc="backing-up speed cap when too close")
    max_w: float = spec(1.2, gt=0.0, le=6.0, unit="rad/s", doc="turn rate cap")
    max_accel: float = spec(0.5, gt=0.0, le=10.0, unit="m/s^2")
    max_jerk: float = spec(4.0, gt=0.0, le=100.0, unit="m/s^3")
    max_angular_accel: float = spec(3.0, gt=0.0, le=50.0, unit="rad/s^2")
    max_angular_jerk: float = spec(30.0, gt=0.0, le=1000.0, unit="rad/s^3")
    centre_tolerance_deg: float = spec(8.0, gt=0.0, le=90.0, unit="deg", doc="centred when the bearing is within this")
    recentre_deg: float = spec(25.0, gt=0.0, le=120.0, unit="deg", doc="while following, go back to centring beyond this")
    lost_after: float = spec(0.25, ge=0.0, le=10.0, unit="s", doc="no sight of the target this long means lost")
    reacquire_time: float = spec(3.0, ge=0.0, le=60.0, unit="s", doc="look where the target should be this long before searching (seed 000)")
    reacquire_rate: float = spec(0.5, gt=0.0, le=3.0, unit="rad/s", doc="turn rate toward the predicted bearing")
    turn: PidGains = spec(default_factory=lambda: PidGains(kp=1.8, ki=0.0, kd=0.08), doc="body turn: rad/s per rad of bearing")
    distance_pid: PidGains = spec(default_factory=lambda: PidGains(kp=0.7, ki=0.0, kd=0.0, integral_limit=0.1),
                                   doc="forward speed: m/s per m of distance error")
    pan: PidGains = spec(default_factory=lambda: PidGains(kp=0.26, ki=0.2, kd=0.2, derivative_filter=0.0, integral_limit=0.5),
                          doc="PTZ pan, per tick: head step (rad) per rad of error (seed 000: P 0.26, I 0.2, D 0.2)")
    tilt: PidGains = spec(default_factory=lambda: PidGains(kp=0.26, ki=0.2, kd=0.2, derivative_filter=0.0, integral_limit=0.5),
                           doc="PTZ tilt, per tick (seed 000 gains)")
    feedforward: float = spec(1.0, ge=0.0, le=2.0, doc="share of the target's own motion (turn and approach rates, "
                               "estimated from successive percepts) added to the commands")
    feedforward_filter: float = spec(0.3, ge=0.0, le=5.0, unit="s", doc="smoothing time constant of the target-motion estimate")
    head_return_gain: float = spec(1.5, ge=0.0, le=20.0, unit="1/s", doc="with a PTZ head, body turn rate per rad of head pan")
    track_tilt: bool = spec(True, doc="with a PTZ head, also tilt to keep the target centred vertically")
    chase_v: float | None = spec(None, gt=0.0, le=5.0, unit="m/s",
                                 doc="top forward speed while the target pulls away (null: the base's own limit); "
                                     "max_v is then the cruise speed near the set distance, not a cap")
    chase_reverse: float | None = spec(None, ge=0.0, le=5.0, unit="m/s",
                                       doc="top backing-up speed while the target comes at the robot (null: "
                                           "max_reverse, no faster); below it max_reverse caps backing off a target "
                                           "standing too close. Ranges behind, where the base has them, brake it "
                                           "as ranges ahead brake the chase")
    chase_ramp: float = spec(0.4, gt=0.0, le=5.0, unit="m", doc="distance error over which the speed limit rises "
                             "from max_v to chase_v")
    predict_time: float = spec(2.0, ge=0.0, le=30.0, unit="s", doc="after losing a moving target, drive toward where "
                               "its track (odometry + bearing + range) predicts it this long, then look on")
    close_loss: float = spec(0.6, ge=0.0, le=1.0, doc="a moving target lost nearer than this share of the set "
                             "distance (under or beside the camera) is looked for by backing off and turning hard "
                             "toward the side it was going, not by its track's bearing")
    reacquire_look: float = spec(0.5, ge=0.0, le=30.0, unit="s", doc="re-acquiring a target lost while moving, past "
                                 "predict_time: once the body faces where the target should be and it is not there "
                                 "after this long, turn on at max_w toward the side it was going")
    moving_speed: float = spec(0.1, ge=0.0, le=5.0, unit="m/s", doc="the target counts as moving above this speed")
    reacquire_confidence: float = spec(0.3, ge=0.0, le=1.0, doc="search and re-acquire take only a candidate with "
                                       "at least this confidence (its match to the target's model)")
    reacquire_gate: float = spec(1.0, gt=0.0, le=50.0, unit="m", doc="re-acquire takes only a candidate within this "
                                 "of the predicted position (plus the target's speed times the time lost)")
    search: SearchConfig = spec(default_factory=SearchConfig)
    obstacle: ObstacleConfig = spec(default_factory=ObstacleConfig)
    speech: dict[str, str] = spec(default_factory=dict, doc="phrase to say on entering a state, e.g. {search: 'Where are you?'}")
