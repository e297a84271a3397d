"""The perception pipeline: one BGR frame in, one `Percept` out.

Per frame: (1) ego-motion (seed 000): the share of pixels that moved since
the last frame, on a subsample; above `motion.ego_fraction` the frame is
marked `ego_motion` and its global shift is measured (phase correlation).
A shift that explains the frame (a pure head or body turn) moves every
tracker's prediction and the frame is used, so a robot searching or
centring by turning keeps its percepts; a frame nothing explains does not
update the trackers, which coast on their predictions (moved by the
pan/tilt change) for up to `window.max_misses` such frames without being
charged a miss. With no ego motion the predictions move by the pan/tilt
change; (2) detect (circles for `shape: circle`, merged blobs split for
`split_merged`, only blobs that moved for `moving: moving`): in the trackers' predicted
search windows, or in the whole frame when nothing is tracked and every
`acquire_every` frames (to pick up new candidates); (3) track: optimal gated
assignment of detections to trackers (Kalman / seed 000 predictive), MOSSE
correlation for trackers colour missed, new trackers for unclaimed blobs,
expiry; the followed target's appearance model (vision.target_model, issue
11) steps every frame: with no colour class it alone gives that target's
box, centre and confidence, with colour classes it is aligned to the
target's own blob and carries the box where colour misses; (4) attention
picks the followed target (a newly followed one gets a model learnt from
its box); (5) estimate bearing,
elevation and distance for every trusted target. Each stage's wall time is
in `Percept.stage_times` (seconds).

Same-coloured targets crossing: a blob cut by its search window is measured
again in a larger one, so a tracker sees the whole of what it is offered. A
blob much bigger than the track's target was a moment ago (or holding
another track too) is two targets merged, typically a twin passing in front
and hiding this one: its centroid belongs to neither, so the track is not
updated with it but coasts on its prediction (reported there as seen, its
colour being where it should be, with a confidence falling each such frame),
keeps its identity and its last measured range, and takes up its own blob
again when the two part; attention never swaps it for a rival meanwhile.

Never assumes one target. No module globals: all state is in the instance,
so two pipelines (two cameras) run side by side.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Sequence

import numpy as np

from core.types import Intrinsics
from vision.acquire import Detector, TargetDetector, learn_target_colour
from vision.attention import Attention
from vision.config import PerceptionConfig
from vision.distance import DistanceEstimator, SizeDistanceConfig, apparent_size, cut_disc_diameter
from vision.geometry import bearing_elevation
from vision.height_check import height_consistent
from vision.hue_follow import HueFollower
from vision.kalman import KalmanTrack, assign, cost_matrix
from vision.mosse import MosseTrack
from vision.motion import EgoEstimate, EgoMotion, MotionDetector, MotionResult, is_moving
from vision.predictive import PredictiveTracker, Track
from vision.target_model import ModelStep, TargetModel
from vision.types import Detection, Percept, Rect, TargetEstimate
from vision.window import camera_shift, merge_windows, touches_inner_edge, union

log = logging.getLogger(__name__)

_MERGE_AREA = 1.15  # a blob this much bigger than a track's own area, holding another track too, is two targets
# A whole blob this much bigger than the track's last sighting one frame before is not the same
# target grown: approaching at 0.5 m/s from 0.5 m at 10 Hz grows a target's area by a quarter.
_SWALLOWED = 1.6
_MIN_HITS_TO_COAST = 3  # a track born on a fragment takes up the whole blob instead of coasting
_PEAK_MEMORY = 1.0  # s over which a track's peak area is forgotten while it is seen
_HEIGHT_FRAMES = 3  # seen frames in a row that change a track's height verdict (vision.height_check)
_HUE_HITS = 10  # frames a followed track must have been seen before its hue is trusted to move the colour class
_WHOLE = 0.7  # a lost target's blob this share of its remembered area is the whole target again
_GROW_ROUNDS = 3  # re-measurements of a blob cut by its window (each grows the window about 3x)


class Pipeline:
    """Frames to percepts for one camera. `camera` is the pinhole `core.types.Intrinsics`."""

    def __init__(self, config: PerceptionConfig, camera: Intrinsics, detector: Detector | None = None,
                 lens_height: float | None = None, mount_tilt: float = 0.0) -> None:
        """`lens_height` (m above the floor) and `mount_tilt` (rad, up positive): the robot config's
        camera_mount, for `perception.target.height` (None: heights are not judged)."""
        self.cfg = config
        self.camera = camera
        self.lens_height = lens_height
        self.mount_tilt = mount_tilt
        self._height_votes: dict[int, int] = {}  # per track: +n consistent / -n inconsistent seen frames in a row
        self.detector: Detector = detector or TargetDetector(config.target, config.filters,
                                                              coarse=config.acquire_coarse)
        self._distance_model = DistanceEstimator(config.distance)
        # the colour classes' hue windows following the followed target (auto white balance; vision.hue_follow)
        self._hue = HueFollower(config.target.colours, config.target.hue_follow) \
            if isinstance(self.detector, TargetDetector) and config.target.colours else None
        self.attention = Attention(config.attention, config.target)
        self.tracks: list[Track] = []
        self._next_id = 1
        self._frame = 0
        self._pan: float | None = None
        self._tilt: float | None = None
        self._ranges: dict[int, float | None] = {}  # last range (m) measured while each track was seen
        self._peaks: dict[int, tuple[float, float]] = {}  # per track: recent peak area (px^2), time (s)
        m = config.motion
        self._ego = EgoMotion(m) if m.enabled else None
        # A target defined as moving needs the full-resolution motion mask every frame.
        self._motion = MotionDetector(m) if config.target.moving == "moving" else None
        self.last_ego: EgoEstimate | None = None
        self._ego_coasts: dict[int, int] = {}  # per track: ego-motion frames coasted in a row
        # The followed target's appearance model (issue 11) and the id of the track it carries.
        self.model: TargetModel | None = None
        self._model_id: int | None = None
        self._model_step: ModelStep | None = None
        self._model_cut = False
        self.colour_share: float | None = None  # share of the rest of the frame the new model's colours match

    # -- set-up --------------------------------------------------------------------------
    def start(self, image_bgr: np.ndarray, box: Rect, timestamp: float) -> int:
        """Start tracking the target inside `box` (tracking-benchmark style `--init`); returns its id.

        With no colour configured, the colour class is learnt from the box first.
        """
        model = self.cfg.model.enabled
        if not model and isinstance(self.detector, TargetDetector) and not self.detector.colours:
            colour = learn_target_colour(image_bgr, box)
            self.detector = TargetDetector(self.cfg.target, self.cfg.filters, [colour], coarse=self.cfg.acquire_coarse)
        dets = self.detector.detect(image_bgr, box.expand(0.1))
        if model:
            h, w = image_bgr.shape[:2]
            box = box.clip(w, h)
            det = Detection(box=box, centroid=box.centre, area=float(box.area))
        else:
            det = max(dets, key=lambda d: d.area) if dets else Detection(box=box, centroid=box.centre, area=float(box.area))
        tr = self._new_track(det, timestamp, image_bgr)
        tr.born = timestamp - self.cfg.attention.persistence  # given by the user: trusted at once
        self.attention.followed = tr.id
        if model:
            self._attach_model(tr, image_bgr, box)
        return tr.id

    def _attach_model(self, tr: Track, image_bgr: np.ndarray, box: Rect) -> None:
        """Learn the appearance model of the newly followed target from its box and surroundings.

        Warns when its colours still match much of the rest of the frame
        (then the correlation filter carries the target nearly alone).
        """
        self.model = TargetModel(self.cfg.model, image_bgr, box)
        self._model_id = tr.id
        self._model_cut = self._cut(box)  # learnt on a part of the target the frame's edge cut
        self._model_step = None
        share = self.model.colour.frame_share(image_bgr, (box.x, box.y, box.w, box.h))
        self.colour_share = share
        if share > self.cfg.model.warn_share:
            log.warning("target %s: its colour model matches %.0f %% of the rest of the frame (more than %.0f %%); "
                        "tracking leans on its shape and texture", tr.id, 100 * share, 100 * self.cfg.model.warn_share)

    def _drop_model(self) -> None:
        self.model = None
        self._model_id = None
        self._model_step = None

    def decline(self, track_ids: frozenset[int]) -> None:
        """The tracks the consumer found not to be the target: attention follows none of them from the next
        frame on (see vision.attention)."""
        self.attention.declined = frozenset(track_ids)

    def reset(self) -> None:
        """Forget every tracker (e.g. after the camera was moved by hand)."""
        self.tracks.clear()
        self._ranges.clear()
        self._peaks.clear()
        self._ego_coasts.clear()
        self._height_votes.clear()
        self.attention.implausible = frozenset()
        self.attention.followed = None
        self.attention.last_position = None
        self._drop_model()
        if self._hue is not None and self._hue.enabled:
            self._hue = HueFollower(self.cfg.target.colours, self.cfg.target.hue_follow)
            assert isinstance(self.detector, TargetDetector)
            self.detector.set_colours(self._hue.classes())
        if self._ego is not None:
            self._ego.reset()
        if self._motion is not None:
            self._motion.reset()

    def _new_track(self, det: Detection, t: float, image_bgr: np.ndarray) -> Track:
        h, w = image_bgr.shape[:2]
        c = self.cfg
        if c.tracker == "predictive":
            tr: Track = PredictiveTracker(self._next_id, det, t, w, h, c.window)
        elif c.tracker == "mosse":
            tr = MosseTrack(self._next_id, det, t, w, h, c.window, c.kalman, c.mosse, image_bgr)
        else:
            tr = KalmanTrack(self._next_id, det, t, w, h, c.window, c.kalman)
        self._next_id += 1
        self.tracks.append(tr)
        log.debug("new track %s at %s", tr.id, det.box)
        return tr

    # -- the frame -----------------------------------------------------------------------
    def process(self, image_bgr: np.ndarray, timestamp: float, pan: float = 0.0, tilt: float = 0.0,
                camera_moving: bool = False, depth: np.ndarray | None = None, seq: int = -1) -> Percept:
        """One frame. `pan`/`tilt` (rad) are the camera's pose at capture; `depth` (m) is optional."""
        if image_bgr.ndim != 3 or image_bgr.shape[2] != 3:
            raise ValueError(f"pipeline: expected a BGR image of shape (h, w, 3), got {image_bgr.shape}")
        times: dict[str, float] = {}
        t0 = time.perf_counter()
        t = timestamp
        # 1. ego-motion: the view moved (head or body turning); move the predictions with it
        est = self._ego.update(image_bgr) if self._ego is not None else None
        self.last_ego = est
        ego = camera_moving or (est is not None and est.ego_motion)
        # Not usable for the trackers (seed 000): too much moved, and no single shift explains it.
        unusable = est is not None and est.ego_motion and not est.explained
        if est is not None and est.shift is not None:
            for tr in self.tracks:  # measured: covers a body turn, and the pan/tilt change too
                tr.shift(*est.shift)
            if self.model is not None:
                self.model.shift(*est.shift)
        elif self._pan is not None and (pan != self._pan or tilt != self._tilt):
            dx, dy = camera_shift(pan - self._pan, tilt - self._tilt, self.camera)
            for tr in self.tracks:
                tr.shift(dx, dy)
            if self.model is not None:
                self.model.shift(dx, dy)
        self._pan, self._tilt = pan, tilt
        for tr in self.tracks:
            tr.predict(t)
        motion = None
        if self._motion is not None:
            motion = self._motion.update(image_bgr, shift=est.shift if est is not None and est.explained else None)
        t1 = time.perf_counter()
        times["ego"] = t1 - t0
        skip = camera_moving and self.cfg.drop_moving_frames
        # 2. the followed target's model, then colour blobs for the other tracks (capped at max_targets).
        # Without colour classes (`robot track --init`) the model alone carries the followed target; with
        # them, the target's own blob stays the measurement and the model, stepped and aligned to it every
        # frame, carries the track's box through the frames colour misses.
        colours = isinstance(self.detector, TargetDetector) and bool(self.detector.colours)
        mtr = self._model_track()
        self._model_step = None
        # The model searches its own window round the last position, so it steps through ego-motion frames
        # that no single shift explains too (a shift that does explain them has already moved it).
        step_model = mtr is not None and not skip
        if step_model and not colours:
            assert self.model is not None and mtr is not None
            self._model_step = self.model.step(image_bgr, [mtr.centroid])
        bridge = self.model.step(image_bgr) if step_model and colours and self.model is not None else None
        dets: list[Detection] = []
        full = False
        if not skip:
            self._set_split_area()
            searched = [tr for tr in self.tracks if tr is not mtr] if self._model_step is not None else self.tracks
            windows = [tr.window() for tr in searched]
            full = (not searched and self._model_step is None) or self._frame % self.cfg.acquire_every == 0 \
                or any(w is None for w in windows)
            if full:
                dets = self.detector.detect(image_bgr, None)
            else:
                dets = self._detect_windows(image_bgr, [w for w in windows if w is not None])
            if motion is not None:
                dets = self._moving_only(dets, motion)
        t2 = time.perf_counter()
        times["detect"] = t2 - t1
        # 3. track
        if mtr is not None and self._model_step is not None:
            dets = self._follow_model(mtr, self._model_step, dets, image_bgr, t)
        if not skip and unusable and self.tracks:
            self._coast_ego(dets, t, image_bgr, exclude=mtr if self._model_step is not None else None)
        elif not skip:
            self._ego_coasts.clear()
            self._associate(dets, t, image_bgr, full, exclude=mtr if self._model_step is not None else None)
        if mtr is not None and bridge is not None and not mtr.expired:
            self._bridge(mtr, bridge, image_bgr, t)
        self.tracks = [tr for tr in self.tracks if not tr.expired]
        if len(self._ranges) > len(self.tracks) or len(self._peaks) > len(self.tracks):
            alive = {tr.id for tr in self.tracks}
            self._ranges = {k: v for k, v in self._ranges.items() if k in alive}
            self._peaks = {k: v for k, v in self._peaks.items() if k in alive}
        t3 = time.perf_counter()
        times["track"] = t3 - t2
        # 4. attention (not to a candidate at a height the target cannot be at); a newly followed target gets
        # its own model
        if self.lens_height is not None and self.cfg.target.height:
            self._judge_heights(t, depth)
        followed = self.attention.choose(self.tracks, t)
        if self.cfg.model.enabled and followed is not None and followed != self._model_id:
            tr = next(tr for tr in self.tracks if tr.id == followed)
            if _on_own_blob(tr, t):
                h, w = image_bgr.shape[:2]
                self._attach_model(tr, image_bgr, tr.box.clip(w, h))
        if self._hue is not None and self._hue.enabled and not skip:
            self._follow_hue(image_bgr, followed, bridge, t)
        t4 = time.perf_counter()
        times["attend"] = t4 - t3
        # 5. estimates
        targets = tuple(self._estimate(tr, t, depth) for tr in self.tracks if self.attention.trusted(tr, t))
        window = None
        for tr in self.tracks:
            if tr.id == followed:
                window = tr.window()
        t5 = time.perf_counter()
        times["estimate"] = t5 - t4
        times["total"] = t5 - t0
        self._frame += 1
        return Percept(timestamp=t, frame_seq=seq, targets=targets, followed_id=followed,
                       ego_motion=ego, search_window=window, stage_times=times)

    def _judge_heights(self, t: float, depth: np.ndarray | None) -> None:
        """Mark the tracks whose own blob lies wholly below or above the target's height span (vision.height_check).

        Judged on the frames a track is seen on its own blob; `_HEIGHT_FRAMES`
        in a row either way change the verdict, so one bad range neither
        drops the followed target nor clears a floor box.
        """
        assert self.lens_height is not None
        tgt = self.cfg.target
        span = (tgt.height[0], tgt.height[1])
        tilt = self.mount_tilt + (self._tilt or 0.0)
        off = set(self.attention.implausible)
        alive = set()
        for tr in self.tracks:
            alive.add(tr.id)
            if not _on_own_blob(tr, t):
                continue
            ok = height_consistent(tr.detection.box, self._distance(tr, depth), self.camera, self.lens_height,
                                   tilt, span, tgt.height_margin)
            v = self._height_votes.get(tr.id, 0)
            v = (max(v, 0) + 1) if ok else (min(v, 0) - 1)
            self._height_votes[tr.id] = v
            if v <= -_HEIGHT_FRAMES and tr.id not in off:
                log.info("track %s: at a height the target cannot be at; not followed", tr.id)
                off.add(tr.id)
            elif v >= _HEIGHT_FRAMES:
                off.discard(tr.id)
        self._height_votes = {k: v for k, v in self._height_votes.items() if k in alive}
        self.attention.implausible = frozenset(off & alive)

    def _follow_hue(self, image_bgr: np.ndarray, followed: int | None, step: ModelStep | None, t: float) -> None:
        """Move the hsv classes' hue toward the followed target's own blob while it is surely the target.

        Surely: seen on its own blob this frame (not coasted, not hidden in a
        merge), established (`_HUE_HITS`) and, with an appearance model, the
        model confident; otherwise the hue settles back (vision.hue_follow).
        """
        assert self._hue is not None
        tr = next((x for x in self.tracks if x.id == followed), None) if followed is not None else None
        box = None
        if tr is not None and _on_own_blob(tr, t) \
                and tr.hits >= _HUE_HITS and (step is None or (not step.lost and step.confidence >= self.cfg.model.relock)):
            box = tr.detection.box
        if self._hue.update(image_bgr, box):
            assert isinstance(self.detector, TargetDetector)
            self.detector.set_colours(self._hue.classes())

    def _coast_ego(self, dets: list[Detection], t: float, image_bgr: np.ndarray, exclude: Track | None = None) -> None:
        """Seed 000: an ego-motion frame does not update the trackers; they coast on their
        (shift-compensated) predictions, not charged a miss, and no rival track is started."""
        for tr in self.tracks:
            if tr is exclude:
                continue
            n = self._ego_coasts.get(tr.id, 0) + 1
            self._ego_coasts[tr.id] = n
            if n > self.cfg.window.max_misses:
                tr.miss(t)  # a long turn: the view has moved on, give up as for any miss
                continue
            tr.box = tr._box_at_centroid(tr.box)
            tr.seen_now = False

    def _moving_only(self, dets: list[Detection], motion: MotionResult) -> list[Detection]:
        """A target defined as moving: only colour blobs that overlap moved pixels (seed 000, 002)."""
        if motion.ego_motion:
            return []
        return [d for d in dets if is_moving(d, motion, self.cfg.target.min_moving)]

    def _set_split_area(self) -> None:
        """Tell a splitting detector one target's area: the median of the established tracks' own areas."""
        if not self.cfg.target.split_merged or not hasattr(self.detector, "split_area"):
            return
        areas = sorted(self._reference_area(tr) for tr in self.tracks if tr.hits >= _MIN_HITS_TO_COAST)
        self.detector.split_area = areas[len(areas) // 2] if areas else None

    def _detect_windows(self, image_bgr: np.ndarray, windows: list[Rect]) -> list[Detection]:
        """Blobs in the search windows, each measured whole: a blob cut by its window is found again
        in a window grown round it (a twin merging with the target reaches far past the window)."""
        h, w = image_bgr.shape[:2]
        todo = merge_windows(windows)
        done: list[tuple[Rect, list[Detection]]] = []
        cuts: list[tuple[float, float]] = []  # centroids of the cut blobs, in the frame
        for rnd in range(_GROW_ROUNDS + 1):
            grown: list[Rect] = []
            for win in todo:
                found = self._detect_grown(image_bgr, win, cuts) if rnd else self.detector.detect(image_bgr, win)
                cut = [d for d in found if touches_inner_edge(d.box, win, w, h)] if rnd < _GROW_ROUNDS else []
                if not cut:
                    done.append((win, found))
                    continue
                for d in cut:
                    win = union(win, d.box.expand(1.0))
                    cuts.append(d.centroid)
                grown.append(win.clip(w, h))
            if not grown:
                break
            # A grown window may now overlap a finished one: measure that area once, in the grown window.
            todo = merge_windows(grown)
            for _ in range(2):
                keep = []
                for win, found in done:
                    hit = next((i for i, g in enumerate(todo) if g.iou(win) > 0.0), None)
                    if hit is None:
                        keep.append((win, found))
                    else:
                        todo[hit] = union(todo[hit], win)
                done = keep
                todo = merge_windows(todo)
        out: list[Detection] = []
        for _, found in done:
            out.extend(found)
        return out

    def _detect_grown(self, image_bgr: np.ndarray, win: Rect, cuts: list[tuple[float, float]]) -> list[Detection]:
        """Detections in a grown window, plus the whole of each cut blob whatever its shape.

        The shape test (round, fill) judged only the cut part before; the whole
        may fail it by a hair (a shaded rim) or for real (two targets merged),
        and either way the trackers must see it to judge it by its size.
        """
        found = self.detector.detect(image_bgr, win)
        any_shape = getattr(self.detector, "detect_any_shape", None)
        if any_shape is None:
            return found
        for d in any_shape(image_bgr, win):
            if any(_inside(c, d.box) for c in cuts) and not any(_inside(d.centroid, f.box) for f in found):
                found.append(d)
        return found

    def _model_track(self) -> Track | None:
        """The track the model carries; the model is dropped when its track has gone."""
        if self.model is None:
            return None
        tr = next((tr for tr in self.tracks if tr.id == self._model_id), None)
        if tr is None:
            self._drop_model()
        return tr

    def _follow_model(self, tr: Track, st: ModelStep, dets: list[Detection], image_bgr: np.ndarray,
                      t: float) -> list[Detection]:
        """Move the followed track to the model's box (or coast it while the model searches).

        Without colour classes (with them see `_bridge`). The area for the
        distance model is the box's (a size model with `measure: area` then
        reads a box-filling target). Returns the detections left for the
        other tracks: none that lie on the followed target.
        """
        cfg = self.cfg.model
        if st.lost:
            # Searching: the track coasts, reported as predicted; it is given up only with the model.
            tr.seen_now = False
            tr.box = st.box
            if self.model is not None and self.model.lost_frames > cfg.give_up:
                self._drop_model()
                tr.search.misses = tr.search.max_misses + 1
            return [d for d in dets if not _inside(d.centroid, st.box)] if dets else dets
        det = Detection(box=st.box, centroid=st.centre, area=float(st.box.area), label=tr.label,
                        aspect=st.box.w / max(1, st.box.h), score=st.confidence)
        tr.update(det, t)
        self._note_size(tr, det, t)
        tr.box = st.box
        return [d for d in dets if not _inside(d.centroid, st.box)]

    def _bridge(self, tr: Track, st: ModelStep, image_bgr: np.ndarray, t: float) -> None:
        """With colour classes: align the model to the followed target's own blob, or let it carry the box.

        A frame the track took its own whole blob (not a merge, not a sliver)
        re-centres and re-scales the model there (by one scale step a frame at
        most) and the track's box is the model's box at that place: the box
        always comes from the model, never from a blob's bounds. A frame colour found
        nothing for it, the confident model moves the track's box to where it
        sees the target; that still counts as a miss (reported predicted), as
        a correlation filter locks happily onto an occluder's edge. A lost
        model is learnt afresh on the next whole blob.
        """
        assert self.model is not None
        own = _on_own_blob(tr, t)
        if own and tr.detection.area >= _WHOLE * self._reference_area(tr):
            if self.model.lost or (self._model_cut and not self._cut(tr.detection.box)):
                # (learnt on the sliver the frame's edge showed: the whole target is in view now)
                h, w = image_bgr.shape[:2]
                self._attach_model(tr, image_bgr, tr.box.clip(w, h))
                return
            self.model.centre = tr.centroid
            self.model.rescale_to(tr.detection.box.w, tr.detection.box.h)
            tr.box = self.model.box  # issue 11 item 3: the box is the model's (aligned to the blob), clipped
        elif not own and not tr.search.occluded_frames and not st.lost:
            tr.box = st.box

    def _associate(self, dets: list[Detection], t: float, image_bgr: np.ndarray, full: bool,
                   exclude: Track | None = None) -> None:
        tracks = [tr for tr in self.tracks if tr is not exclude]
        pairs = assign(cost_matrix(tracks, dets)) if tracks and dets else []
        claimed = {j for _, j in pairs}
        matched = {i for i, _ in pairs}
        for i, j in pairs:
            tr, d = tracks[i], dets[j]
            if self._swallowed(d, tr):
                _coast(tr, d, t)
            else:
                tr.update(d, t)
                self._note_size(tr, d, t)
        for i, tr in enumerate(tracks):
            if i in matched:
                continue
            # Hidden in a bigger blob of its colour that its prediction lies in (claimed by a neighbour,
            # or gated out: the merged centroid is far from this target's): coast, do not start a track on it.
            host = next((j for j, d in enumerate(dets) if _inside(tr.centroid, d.box)
                         and d.area > _MERGE_AREA * self._reference_area(tr)), None)
            if host is not None and tr.hits >= _MIN_HITS_TO_COAST:
                _coast(tr, dets[host], t)
                claimed.add(host)
                continue
            if isinstance(tr, MosseTrack):
                d = tr.correlate(image_bgr)
                if d is not None:
                    tr.follow(d, t)
                    continue
            tr.miss(t)
        for j, d in enumerate(dets):
            if j in claimed or len(self.tracks) >= self.cfg.max_targets:
                continue
            if any(_inside(d.centroid, tr.box.expand(0.25)) for tr in self.tracks):
                continue  # a fragment of a tracked target, not a new one
            self._new_track(d, t, image_bgr)
        for tr in tracks:  # (a filter would learn the twin's look from a merged blob)
            if isinstance(tr, MosseTrack) and _on_own_blob(tr, t):
                tr.filter.learn(image_bgr, tr.centroid, (tr.box.w, tr.box.h))

    def _swallowed(self, d: Detection, tr: Track) -> bool:
        """`d` is this track's target merged with another same-coloured object, not a measurement of it."""
        if tr.hits < _MIN_HITS_TO_COAST:
            return False
        ref = self._reference_area(tr)
        # A track last seen cut by the frame's edge saw only part of its target: the whole of it, coming
        # into view, is much bigger and still the same target (sim world 4 of --seed 1: a ball met at the
        # edge coasted 3 s beside itself). Merged with another track's target it is still a merge.
        if d.area > _SWALLOWED * ref and not self._cut(tr.detection.box):
            return True
        return d.area > _MERGE_AREA * ref and any(o is not tr and _inside(o.centroid, d.box) for o in self.tracks)

    def _cut(self, b: Rect) -> bool:
        """The box touches the frame's edge: what it bounds may go on outside the view."""
        cam = self.camera
        return b.x <= 0 or b.y <= 0 or b.x + b.w >= cam.width or b.y + b.h >= cam.height

    def _note_size(self, tr: Track, d: Detection, t: float) -> None:
        old = self._peaks.get(tr.id)
        peak = d.area if old is None else max(d.area, old[0] * math.exp(-(t - old[1]) / _PEAK_MEMORY))
        self._peaks[tr.id] = (peak, t)

    def _reference_area(self, tr: Track) -> float:
        """The track's target's area (px^2) when last seen on its own, none of which moves while it coasts.

        The smoothed area lags a real change and the last detection's does not;
        the recent peak (forgotten over _PEAK_MEMORY s of sightings) keeps a
        target that shrank to a sliver behind an occluder from being "merged"
        when it comes back whole.
        """
        peak = self._peaks.get(tr.id)
        return max(tr.area, tr.detection.area, peak[0] if peak else 0.0)

    def _estimate(self, tr: Track, t: float, depth: np.ndarray | None) -> TargetEstimate:
        st = self._model_step if tr.id == self._model_id else None
        if st is not None:
            return self._estimate_model(tr, st, t, depth)
        x, y = tr.centroid
        # Relative to the robot's forward axis: the head's pan/tilt at capture plus the in-image angle.
        bearing, elevation = bearing_elevation(x, y, self.camera, self._pan or 0.0, self._tilt or 0.0)
        sw = tr.search
        conf = tr.score * (1.0 - sw.misses / (sw.max_misses + 1.0)) * (1.0 - sw.occluded_frames / (sw.max_occluded + 1.0))
        seen = tr.seen_now and tr.last_seen == t
        # Unseen, or merged with a same-coloured twin (whose depth would read as the target's): the
        # range is the last one measured on the target itself.
        if (seen and not sw.occluded_frames) or tr.id not in self._ranges:
            self._ranges[tr.id] = self._distance(tr, depth)
        return TargetEstimate(id=tr.id, box=tr.box, centroid=(x, y), area=float(tr.detection.area),
                              bearing=bearing, elevation=elevation, distance=self._ranges[tr.id],
                              confidence=max(0.0, min(1.0, conf)), age=tr.age(t), label=tr.label,
                              predicted=not seen)

    def _estimate_model(self, tr: Track, st: ModelStep, t: float, depth: np.ndarray | None) -> TargetEstimate:
        """The followed target as its model sees it: the model's box and centre and its confidence."""
        x, y = st.centre
        bearing, elevation = bearing_elevation(x, y, self.camera, self._pan or 0.0, self._tilt or 0.0)
        if not st.lost or tr.id not in self._ranges:
            self._ranges[tr.id] = self._distance(tr, depth)
        return TargetEstimate(id=tr.id, box=st.box, centroid=(x, y), area=float(tr.detection.area),
                              bearing=bearing, elevation=elevation, distance=self._ranges[tr.id],
                              confidence=max(0.0, min(1.0, st.confidence)), age=tr.age(t), label=tr.label,
                              predicted=st.lost)

    def _distance(self, tr: Track, depth: np.ndarray | None) -> float | None:
        dc = self.cfg.distance
        det = tr.detection
        if not isinstance(dc, SizeDistanceConfig):
            return self._distance_model.estimate(det, self.camera, depth)
        size_px = apparent_size(det, dc.measure)
        cam = self.camera
        if dc.measure in ("area", "diameter"):
            cut = cut_disc_diameter(det.box, cam.width, cam.height)
            size_px = cut if cut is not None else size_px
        if size_px <= 0:
            return None
        if dc.measure in ("area", "diameter"):
            # Off the optical axis by angle theta a sphere's image stretches by 1/cos^2 radially and
            # 1/cos tangentially (area by 1/cos^3): undo that before the on-axis model.
            x, y = tr.centroid
            u, v = (x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy
            size_px *= (1.0 + u * u + v * v) ** -0.75
            # A sphere of radius R at range d subtends 2 asin(R / d); its image disc has diameter
            # 2 f R / sqrt(d^2 - R^2), so d = sqrt((2 f R / s)^2 + R^2) (range to the centre).
            r = dc.size_m / 2.0
            f = math.sqrt(cam.fx * cam.fy)
            return math.sqrt((2.0 * f * r / size_px) ** 2 + r * r)
        f = cam.fy if dc.measure == "height" else cam.fx
        rng = f * dc.size_m / size_px
        b = det.box
        cut = (b.y <= 0 or b.y + b.h >= cam.height) if dc.measure == "height" else \
            (b.x <= 0 or b.x + b.w >= cam.width)
        last = self._ranges.get(tr.id)
        if cut and last is not None:
            # The frame's edge cuts the measured side: the target is at least that wide, so no farther than
            # this range, and no farther than it last was either (pwm world 2: a shirt leaving by the side
            # read 3-14 m at 0.6 m, and the follower drove at it).
            return min(rng, last)
        return rng


def _coast(tr: Track, host: Detection, t: float) -> None:
    """Merged into `host`, a bigger blob of its colour: keep the prediction, the identity and the size.

    When the prediction lies inside the host blob the target counts as seen
    (its colour is where it should be; reported with `predicted` False, at
    the predicted position and a lowered confidence), so a follower keeps
    going through a crossing; otherwise it is a plain coast.
    """
    tr.box = tr._box_at_centroid(tr.box)
    tr.search.occluded(tr.box)
    tr.seen_now = _inside(tr.centroid, host.box)
    if tr.seen_now:
        tr.last_seen = t


def _overlap(a: Rect, b: Rect) -> int:
    """Pixels two boxes share."""
    return max(0, min(a.x + a.w, b.x + b.w) - max(a.x, b.x)) * max(0, min(a.y + a.h, b.y + b.h) - max(a.y, b.y))


def _on_own_blob(tr: Track, t: float) -> bool:
    """Seen this frame (`t`) on a blob of its own: not coasted, not hidden in a merge or behind an occluder,
    so what its detection says is about its target alone."""
    return tr.seen_now and tr.last_seen == t and not tr.search.occluded_frames


def _inside(p: tuple[float, float], box: Rect) -> bool:
    return box.x <= p[0] < box.x + box.w and box.y <= p[1] < box.y + box.h
