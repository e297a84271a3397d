"""Perception configuration: what the target is and how it is tracked.

Plain dataclasses whose fields are `core.schema.spec` fields (bounds, doc,
unit), so `robot/` validates a YAML `perception:` section with
`core.schema.load(PerceptionConfig, data)`; vision/ imports core/ only,
never drivers/. Every class also checks its bounds and its own cross-field
rules in `__post_init__` (raising ValueError, which the schema loader
reports under the section's path).

Colour classes, image filters and distance models are the detection modules'
own types (`vision.colour.ColourClassConfig`, `vision.filters.FilterConfig`,
`vision.distance.DistanceConfig`), so the block `robot colours` prints
pastes straight under `perception.target.colours`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from core.schema import check_bounds, spec
from vision.circles import CircleConfig
from vision.colour import ColourClassConfig
from vision.distance import DistanceConfig, SizeDistanceConfig
from vision.filters import FilterConfig
from vision.hue_follow import HueFollowConfig
from vision.motion import MotionConfig


@dataclass(frozen=True)
class TargetConfig:
    """What counts as a target (seed 000: defined by colours, size, shape and motion)."""

    colours: list[ColourClassConfig] = spec(default_factory=list, doc="colour classes (as `robot colours` prints them); empty: learn from --init")
    min_area: float = spec(12.0, ge=0.0, doc="smallest blob kept", unit="px")
    max_area: float = spec(1e9, gt=0.0, doc="largest blob kept", unit="px")
    shape: Literal["any", "round", "circle", "square", "tall", "wide"] = spec(
        "any", doc="box aspect / roundness required; circle: the circle detector (seed 001) on the colour mask")
    min_fill: float = spec(0.0, ge=0.0, le=1.0, doc="blob area over box area")
    moving: Literal["any", "moving", "still"] = spec("any", doc="require the target to move (or stay still)")
    min_speed: float = spec(20.0, ge=0.0, doc="speed above which a track counts as moving", unit="px/s")
    min_moving: float = spec(0.05, ge=0.0, le=1.0, doc="moving: share of a colour blob's box that must have moved "
                             "since the last frame for the blob to count (seed 000's motion-restricted search)")
    split_merged: bool = spec(False, doc="split a blob of about two tracked targets' area across its principal "
                              "axis into two (seed 003's merged 'superblob')")
    circle: CircleConfig = spec(default_factory=CircleConfig, doc="shape: circle: which round blobs are circles")
    height: list[float] = spec(default_factory=list, doc="[lowest, highest] height above the floor the target's "
                               "colour spans (a shirt: about 0.47-0.82 of the wearer's stature); with the robot "
                               "config's camera_mount, a candidate whose blob lies wholly below or above it at its "
                               "measured range is not followed; empty: not checked", unit="m")
    height_margin: float = spec(0.2, ge=0.0, le=2.0, doc="allowance on `height` for the range's and the blob's "
                                "error", unit="m")
    hue_follow: HueFollowConfig = spec(default_factory=HueFollowConfig, doc="an hsv class's hue window follows "
                                       "the followed target's measured hue within a bound (auto white balance)")

    def __post_init__(self) -> None:
        check_bounds(self)
        if self.min_area > self.max_area:
            raise ValueError(f"min_area {self.min_area} is above max_area {self.max_area}")
        if self.height and (len(self.height) != 2 or not all(math.isfinite(v) and v >= 0 for v in self.height)
                            or self.height[0] >= self.height[1]):
            raise ValueError(f"height {self.height}: expected [lowest, highest] in metres above the floor, "
                             "lowest below highest, both >= 0 (or [] for no check)")


@dataclass(frozen=True)
class WindowConfig:
    """Search windows (seed 000): predicted from the last two positions plus a margin."""

    margin: float = spec(0.1, ge=0.0, le=2.0, doc="error allowance on the motion estimate and box (0.1 = seed 000's 10 %)")
    widen: float = spec(1.5, ge=1.0, le=4.0, doc="window growth factor per frame the target is missed")
    max_misses: int = spec(10, ge=0, doc="frames a tracker coasts unseen before it gives up")
    min_size: int = spec(16, ge=1, doc="smallest window side", unit="px")

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class KalmanConfig:
    """Constant-velocity Kalman filter per target, with gated optimal assignment."""

    process_noise: float = spec(400.0, gt=0.0, doc="acceleration noise density", unit="px/s^2")
    measurement_noise: float = spec(1.5, gt=0.0, doc="centroid measurement noise (1 sigma)", unit="px")
    gate: float = spec(13.8, gt=0.0, doc="Mahalanobis squared-distance gate (chi-square, 2 dof; 13.8 = 99.9 %)")
    size_noise: float = spec(0.06, ge=0.0, le=1.0, doc="centroid uncertainty the gate adds per pixel of the "
                             "target's size (the square root of its area): a near target's centroid moves more "
                             "between frames (shading, blur, a turn's shift measured roughly) than a far one's",
                             unit="px/px")

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class MosseConfig:
    """MOSSE correlation filter (Bolme et al., CVPR 2010)."""

    learning_rate: float = spec(0.125, gt=0.0, le=1.0, doc="filter update rate (Bolme et al. use 0.125)")
    psr_lost: float = spec(7.0, gt=0.0, doc="peak-to-sidelobe ratio below which the target is lost (Bolme: 7)")
    sigma: float = spec(2.0, gt=0.0, doc="width of the desired Gaussian response", unit="px")
    padding: float = spec(0.5, ge=0.0, le=3.0, doc="context around the box, as a fraction of its size per side")
    max_patch: int = spec(64, ge=16, le=512, doc="largest correlation patch side; bigger targets are downscaled", unit="px")

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class AttentionConfig:
    """Which candidate the robot follows (seed 000) and when a candidate is trusted (seed 004)."""

    criterion: Literal["largest", "closest", "persistent", "colour"] = spec("closest", doc="how to pick among candidates")
    persistence: float = spec(0.2, ge=0.0, doc="time a new candidate must be seen before it is reported", unit="s")
    switch_margin: float = spec(1.5, ge=1.0, doc="a rival must beat the followed target's score by this factor to take over")

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class ModelConfig:
    """The followed target's appearance model (issue 11); defaults tuned on the development sequences."""

    enabled: bool = spec(True, doc="carry the followed target with the appearance model (off: colour blobs only)")
    template: int = spec(64, ge=32, le=256, doc="side of the fixed-size search window the frame is resized to", unit="px")
    cell: int = spec(4, ge=2, le=8, doc="HOG cell side in the template", unit="px")
    padding: float = spec(1.0, ge=0.2, le=4.0, doc="context around the target in the search window, per side, "
                          "as a fraction of the mean of its width and height")
    cf_rate: float = spec(0.02, gt=0.0, le=1.0, doc="correlation filter learning rate")
    colour_rate: float = spec(0.04, ge=0.0, le=1.0, doc="colour histogram learning rate (Staple: 0.04)")
    merge: float = spec(0.3, ge=0.0, le=1.0, doc="weight of the colour response in the merged one (Staple: 0.3)")
    lam: float = spec(1e-3, gt=0.0, doc="correlation filter regulariser (Staple: 1e-3)")
    sigma: float = spec(1.0 / 16.0, gt=0.0, le=1.0, doc="Gaussian label width over the target size (Staple: 1/16)")
    colour_centre: float = spec(0.0, ge=0.0, le=1.0, doc="share of the step to the colour mass centre inside the "
                                "box taken after the merged peak (a mean-shift step)")
    inner_padding: float = spec(0.2, ge=0.0, le=0.45, doc="object histogram from the box shrunk by this "
                                "fraction of its mean side (Staple: 0.2)")
    scales: int = spec(17, ge=1, le=65, doc="scale filter samples (1: fixed scale)")
    scale_step: float = spec(1.03, gt=1.0, le=1.2, doc="ratio between neighbouring scale samples")
    scale_rate: float = spec(0.025, gt=0.0, le=1.0, doc="scale filter learning rate (DSST: 0.025)")
    learn_every: int = spec(3, ge=1, le=10, doc="the filters and colour histograms learn every this many "
                            "confident frames (and on every scale step), at a compounded rate")
    scale_every: int = spec(3, ge=1, le=10, doc="estimate (and learn) the scale every this many tracked frames")
    extent_weight: float = spec(0.3, ge=0.0, le=1.0, doc="share of the colour extent's size measurement (the "
                                "box scale taking in the most pixels more likely target than background, "
                                "against its first measurement) in the reported box's size; the model's own "
                                "scale stays the scale filter's (0: the scale filter's size alone)")
    extent_rate: float = spec(0.2, gt=0.0, le=1.0, doc="rate at which the colour extent's measurement follows "
                              "the confident frames (measured on the frames the model learns, at the "
                              "compounded rate)")
    psr_full: float = spec(20.0, gt=0.0, doc="the usual PSR level is capped here (MOSSE: 20-60 when tracking)")
    psr_fall: float = spec(1.0, gt=0.0, le=1.0, doc="share of its usual PSR (and colour score) at which the "
                           "target counts as fully seen (1: the confidence falls as soon as either drops below "
                           "its usual level, so it ranks frames instead of saturating)")
    psr_drop: float = spec(0.35, gt=0.0, le=1.0, doc="a PSR that falls in one frame below this share of the "
                           "previous frame's (capped at twice `psr_full`; times the colour score's fall, capped at 1) "
                           "says the target is hidden: lost at once. An occluder arrives in one frame, blur and turns "
                           "take several (real sequences: right frames fall to 0.40 at most, a pasted occluder's "
                           "first frame to 0.16-0.29)")
    recover: float = spec(0.6, gt=0.0, le=1.0, doc="after a loss on such a fall, a re-detected candidate that is not "
                          "still the fall frame's pixels re-locks with this share of the usual PSR even when its "
                          "colours changed (the occluder itself, never learnt, scores 0.4-0.5)")
    confidence_rate: float = spec(0.05, gt=0.0, le=1.0, doc="rate at which the usual PSR and colour levels follow "
                                  "the confident frames")
    lost: float = spec(0.18, ge=0.0, le=1.0, doc="confidence below which the target is lost (one default for all "
                       "the development sequences; success holds from 0.14 to 0.22; its split of right and wrong "
                       "frames: bench/bench_vision.py)")
    relock: float = spec(0.32, ge=0.0, le=1.0, doc="confidence a re-detected candidate needs, twice in a row")
    reach: float = spec(0.1, gt=0.0, doc="a re-detected target must lie within this many of its larger sides per "
                        "lost frame (at least half a side) of where it was last seen")
    redetect_windows: int = spec(4, ge=1, le=64, doc="windows evaluated per frame while the target is lost")
    distractor_weight: float = spec(1.0, ge=0.0, doc="weight of look-alike regions near the target in the "
                                    "background histogram")
    give_up: int = spec(300, ge=1, doc="frames the model searches for a lost target before its track is dropped")
    warn_share: float = spec(0.1, ge=0.0, le=1.0, doc="warn when a new model's colours match more than this "
                             "share of the rest of the frame")

    def __post_init__(self) -> None:
        check_bounds(self)
        if self.relock < self.lost:
            raise ValueError(f"relock {self.relock} is below lost {self.lost}: a re-detected target would count as lost")



@dataclass(frozen=True)
class PerceptionConfig:
    """The `perception:` section of a robot config (`type: tracking`)."""

    type: Literal["tracking"] = spec("tracking", doc="selects this pipeline in the robot config")
    target: TargetConfig = spec(default_factory=TargetConfig, doc="what the target looks like")
    tracker: Literal["predictive", "kalman", "mosse"] = spec("kalman", doc="tracker per candidate")
    window: WindowConfig = spec(default_factory=WindowConfig, doc="search windows")
    kalman: KalmanConfig = spec(default_factory=KalmanConfig, doc="Kalman filter settings")
    mosse: MosseConfig = spec(default_factory=MosseConfig, doc="MOSSE settings")
    attention: AttentionConfig = spec(default_factory=AttentionConfig, doc="attention between candidates")
    distance: DistanceConfig = spec(default_factory=lambda: SizeDistanceConfig(size_m=0.2, measure="area"),
                                    doc="distance model: size (pinhole, sphere-corrected), table or depth")
    filters: FilterConfig = spec(default_factory=FilterConfig, doc="image smoothing and mask clean-up before blobs")
    max_targets: int = spec(8, ge=1, le=64, doc="most candidate trackers at once")
    acquire_every: int = spec(15, ge=1, doc="a full-frame scan for new candidates every this many frames, even while tracking")
    acquire_coarse: int = spec(2, ge=1, le=4, doc="whole-frame scans segment every n-th pixel, then refine each "
                               "blob at full resolution (1 = off; only for frames at least 320 px wide)")
    drop_moving_frames: bool = spec(False, doc="seed 000: skip detection on frames taken while the camera moves")
    motion: MotionConfig = spec(default_factory=MotionConfig, doc="frame differencing: ego-motion frames "
                                "(seed 000) and the moving-region search for a target that moves")
    model: ModelConfig = spec(default_factory=ModelConfig, doc="the followed target's appearance model (correlation "
                              "filter, colour against background, scale): carries it while it is sure")

    def __post_init__(self) -> None:
        check_bounds(self)
