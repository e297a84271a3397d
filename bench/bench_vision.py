"""Vision tracking benchmark (issue 11): `robot track`'s tracker against OpenCV's KCF and CSRT, in one run.

Every sequence in the development set (`--sequences`, default
`../shared/data/sequences` beside the repository: real OTB frames with a
ground-truth box per frame) and the rendered sequences (bench/sequences.py)
are tracked by each tracker, initialised once on the first frame's box; the
trackers are stepped in turn, ten frames a turn (`run_interleaved`;
`--block N`: N frames a turn), so a burst of load from other jobs weighs on all of them
alike. Printed per sequence: success (the share of frames after the first whose
box has IoU >= 0.5 with the truth; on rendered frames only frames where the
ball is wholly in view and unoccluded count), median ms per frame (CPU
time of the update, `time.thread_time`, so other jobs on the machine weigh
less), and the ratios of CSRT's and KCF's median to ours; then the means
over the real sequences and the median step over all real frames pooled.
The real frames never lose the target, so each real sequence is also run
(ours only) with an occluder pasted over its target for a while
(`occluded_sequences`): the separation line says what share of the frames
with the target wholly hidden, there and in the rendered occlusion, the
confidence puts below `perception.model.lost`.

Ours is exactly what `robot track SOURCE --init x,y,w,h` runs: the default
perception config, `robot.track.make_pipeline`, `Pipeline.process` per
frame, the followed row's box (also on frames it reports lost, with a
confidence below `perception.model.lost`; those are counted too).

KCF and CSRT live in opencv-contrib, which must never become a dependency
of the robot. When this interpreter's cv2 lacks them, the script makes its
own environment, bench/.venv, with opencv-contrib-python-headless at the
project's opencv-python-headless version (plus numpy and pyyaml), and runs
itself there:

    .venv/bin/python bench/bench_vision.py             # ~3-5 min on 2 cores
    .venv/bin/python bench/bench_vision.py --quick     # 40 frames a sequence
    .venv/bin/python bench/bench_vision.py --micro     # also the synthetic speed/memory tables
    .venv/bin/python bench/bench_vision.py --wrong     # also every wrong real frame (centre error, sizes)
    .venv/bin/python bench/bench_vision.py --block 1   # frame by frame (default 10 frames a turn)

One OpenCV thread (cv2.setNumThreads(1)), as on a small robot computer.
Nothing here is a timed assertion; the numbers go into
docs/readme/vision-tracking.md (Speed and success).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import time
import tracemalloc
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from bench import confidence_fit  # noqa: E402
from bench.sequences import Ball, Occluder, Scene  # noqa: E402
from vision.acquire import TargetDetector  # noqa: E402
from vision.colour import ColourClassConfig  # noqa: E402
from vision.config import AttentionConfig, PerceptionConfig, TargetConfig  # noqa: E402
from vision.pipeline import Pipeline  # noqa: E402
from vision.types import Rect  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
BENCH_VENV = REPO / "bench" / ".venv"

SIZES = [(160, 120), (320, 240), (640, 480), (1280, 720)]
# The synthetic orange (BGR 20,110,235) in each space, OpenCV 8-bit units, wide for lighting drift.
CLASSES = {
    "lab": ColourClassConfig("orange", "lab", [147, 169, 195], [107, 11, 19], [108, 11, 20]),
    "hsv": ColourClassConfig("orange", "hsv", [13, 233, 215], [4, 30, 75], [4, 22, 40]),
    "yuv": ColourClassConfig("orange", "yuv", [64, 190], [16, 14], [20, 12]),
    "rgb": ColourClassConfig("orange", "rgb", [215, 110, 20], [55, 40, 15], [40, 40, 15]),
}


def median_ms(samples: list[float]) -> float:
    return statistics.median(samples) * 1e3


def timed(fn, *args) -> float:
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


def config(space: str, tracker: str = "kalman", **kw) -> PerceptionConfig:
    return PerceptionConfig(target=TargetConfig(colours=[CLASSES[space]]), tracker=tracker,
                            attention=AttentionConfig(persistence=0.0), **kw)


def speed_scene(w: int, h: int) -> Scene:
    return Scene(w, h, balls=[Ball(-0.6, 0.0, 2.0, vx=0.4)], light_drift=0.1)


def bare_lab(img: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
    lab = cv2.cvtColor(img, cv2.COLOR_BGR2Lab)
    mask = cv2.inRange(lab, lo, hi)
    cv2.connectedComponentsWithStats(mask)


def bench_acquisition(frames_n: int) -> list[tuple]:
    rows = []
    lab = CLASSES["lab"]
    lo = np.array([c - l for c, l in zip(lab.centre, lab.lower)], np.uint8)
    hi = np.array([min(255, c + u) for c, u in zip(lab.centre, lab.upper)], np.uint8)
    for w, h in SIZES:
        sc = speed_scene(w, h)
        frames = [sc.frame(i)[0] for i in range(frames_n)]
        base = [timed(bare_lab, f, lo, hi) for f in frames]
        row = [f"{w}x{h}", median_ms(base)]
        coarse = PerceptionConfig().acquire_coarse
        for space, k in [(s, coarse) for s in CLASSES] + [("lab", 1)]:
            det = TargetDetector(TargetConfig(colours=[CLASSES[space]]), coarse=k)
            det.detect(frames[0])
            row.append(median_ms([timed(det.detect, f) for f in frames]))
        rows.append(tuple(row))
    return rows


def bench_tracked(frames_n: int, trackers: list[str]) -> tuple[list[tuple], dict]:
    rows, mem = [], {}
    for w, h in SIZES:
        sc = speed_scene(w, h)
        frames = [sc.frame(i)[0] for i in range(frames_n + 5)]
        row = [f"{w}x{h}"]
        for tracker in trackers:
            for space in (["lab", "hsv", "yuv", "rgb"] if tracker == "kalman" else ["lab"]):
                p = Pipeline(config(space, tracker, acquire_every=10 ** 6), sc.intrinsics)
                for i in range(5):
                    p.process(frames[i], i / 30)
                times = []
                for i in range(5, frames_n + 5):
                    t0 = time.perf_counter()
                    p.process(frames[i], i / 30)
                    times.append(time.perf_counter() - t0)
                # Memory in a second pass on a fresh pipeline: tracemalloc slows every allocation, so
                # never while timing.
                p = Pipeline(config(space, tracker, acquire_every=10 ** 6), sc.intrinsics)
                for i in range(5):
                    p.process(frames[i], i / 30)
                tracemalloc.start()
                base, _ = tracemalloc.get_traced_memory()
                for i in range(5, frames_n + 5):
                    p.process(frames[i], i / 30)
                _, peak = tracemalloc.get_traced_memory()
                tracemalloc.stop()
                mem[(f"{w}x{h}", tracker, space)] = peak - base
                row.append(median_ms(times))
        rows.append(tuple(row))
    return rows, mem


def truth_box(tr) -> Rect:
    (u, v), r = tr.centre, tr.radius
    return Rect(int(round(u - r)), int(round(v - r)), int(round(2 * r + 1)), int(round(2 * r + 1)))


def sequences() -> dict[str, Scene]:
    occl = Scene(320, 240, balls=[Ball(-0.9, 0.0, 2.5, vx=0.4)])
    occl.occluders.append(Occluder((140, 0, 40, 240), 0.0, 99.0))
    return {
        "moving": Scene(320, 240, balls=[Ball(-0.8, -0.1, 2.5, vx=0.5, vy=0.05)]),
        "occlusion": occl,
        "panning": Scene(320, 240, balls=[Ball(-0.3, 0.0, 2.0, vx=0.1)], pan_rate=math.radians(10)),
        "twin-crossing": Scene(320, 240, balls=[Ball(-0.8, 0.0, 2.5, vx=0.6, name="target"),
                                                Ball(0.8, 0.05, 2.6, vx=-0.6, name="twin")]),
        "lighting": Scene(320, 240, balls=[Ball(-0.5, 0.1, 2.0, vx=0.3)], light_drift=0.25),
    }


def target_truth(truths):
    return next((t for t in truths if t.name in ("ball", "target")), truths[0])


def scored(tt, sc: Scene) -> bool:
    """Frames that count: the target is not behind an occluder and wholly inside the image."""
    (u, v), r = tt.centre, tt.radius
    return tt.visible and r <= u <= sc.width - 1 - r and r <= v <= sc.height - 1 - r


def table(title: str, head: list[str], rows: list[tuple]) -> None:
    print(f"\n### {title}\n")
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join(" --- " for _ in head) + "|")
    for r in rows:
        print("| " + " | ".join(f"{v:.3f}" if isinstance(v, float) else str(v) for v in r) + " |")


# -- issue 11: real and rendered sequences, ours against KCF and CSRT --------------------------------------

@dataclass
class Sequence:
    name: str
    frames: list[np.ndarray]
    truth: list[Rect | None]  # None: not scored on that frame (rendered ball hidden or cut by the edge)
    real: bool
    # frames on which the target is wholly hidden: the followed row must be reported lost there
    hidden: frozenset[int] = frozenset()


@dataclass
class Score:
    hits: int = 0
    total: int = 0
    times: list[float] = field(default_factory=list)
    lost: int = 0
    trusted: list[tuple[bool, bool]] = field(default_factory=list)  # per scored frame: (trusted, right)
    confidence: list[tuple[float, bool]] = field(default_factory=list)  # per scored frame: (confidence, right)
    features: list[tuple[list[float], bool]] = field(default_factory=list)  # per scored frame with a model step
    hidden: list[float] = field(default_factory=list)  # the followed row's confidence on each hidden frame
    misses: list[tuple] = field(default_factory=list)  # per wrong frame: miss_row(...)

    @property
    def success(self) -> float:
        return self.hits / max(1, self.total)

    @property
    def median_ms(self) -> float:
        return statistics.median(self.times) * 1e3 if self.times else float("nan")


def default_sequences() -> Path:
    for base in (REPO.parent, REPO.parent.parent):
        p = base / "shared" / "data" / "sequences"
        if p.is_dir():
            return p
    return REPO.parent / "shared" / "data" / "sequences"


def read_truth(path: Path) -> list[Rect]:
    """OTB ground truth: one `x,y,w,h` a line (commas or tabs), 1-based pixels -> 0-based Rects."""
    out = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            x, y, w, h = (float(v) for v in line.replace("\t", ",").replace(" ", ",").split(",") if v)
        except ValueError:
            raise SystemExit(f"{path}:{n}: expected x,y,w,h, got {line!r}") from None
        out.append(Rect(int(round(x - 1)), int(round(y - 1)), int(round(w)), int(round(h))))
    return out


def real_sequences(root: Path, limit: int | None) -> list[Sequence]:
    if not root.is_dir():
        raise SystemExit(f"{root}: no such folder (expected <name>/img/*.jpg and <name>/groundtruth.txt; "
                         "give --sequences)")
    out = []
    for d in sorted(p for p in root.iterdir() if (p / "groundtruth.txt").is_file() and (p / "img").is_dir()):
        files = sorted((d / "img").glob("*.jpg"))[:limit]
        truth = read_truth(d / "groundtruth.txt")[:len(files)]
        frames = []
        for f in files:
            img = cv2.imread(str(f), cv2.IMREAD_COLOR)
            if img is None:
                raise SystemExit(f"{f}: not a readable image")
            frames.append(img)
        out.append(Sequence(d.name, frames[:len(truth)], list(truth), True))
    if not out:
        raise SystemExit(f"{root}: no sequence folders (<name>/img/*.jpg with <name>/groundtruth.txt)")
    return out


def wholly_hidden(tt, sc: Scene, i: int) -> bool:
    """The rendered ball lies wholly behind an occluder shown at frame i."""
    (u, v), r = tt.centre, tt.radius
    t = i / sc.fps
    return any(oc.t0 <= t < oc.t1 and oc.box[0] <= u - r and u + r <= oc.box[0] + oc.box[2]
               and oc.box[1] <= v - r and v + r <= oc.box[1] + oc.box[3] for oc in sc.occluders)


def rendered_sequences(n: int) -> list[Sequence]:
    out = []
    for name, sc in sequences().items():
        frames, truth, hidden = [], [], set()
        for i in range(n):
            img, truths, _ = sc.frame(i)
            tt = target_truth(truths)
            frames.append(img)
            truth.append(truth_box(tt) if scored(tt, sc) or i == 0 else None)
            if i and wholly_hidden(tt, sc, i):
                hidden.add(i)
        out.append(Sequence(f"rendered {name}", frames, truth, False, frozenset(hidden)))
    return out


OCCLUDER_FRAMES = 20  # frames the pasted occluder stays
OCCLUDER_SIZE = 1.6  # its sides over the target's true box's at the first of them
OCCLUDER_COVER = 0.9  # share of the true box it must cover for the target to count as hidden


def occluded_sequences(real: list[Sequence], at: float = 0.5) -> list[Sequence]:
    """Each real sequence with an occluder pasted in: the real frames have the target in view throughout,
    so they cannot tell whether a confidence below `perception.model.lost` means the target is gone.

    A still rectangle, OCCLUDER_SIZE times the true box at the middle frame (by default; `at`: the frame
    that share of the way through instead, so the check can be repeated elsewhere in each sequence) and
    centred on it, is shown for OCCLUDER_FRAMES frames from there; its texture is the top-left third of
    another sequence's middle frame (real clutter, none of this target), resized. Frames on which it covers
    OCCLUDER_COVER of the true box are hidden (the followed row should be reported lost); the other
    frames it is shown on, the target partly covered, are not scored; the rest are scored as usual,
    so the success after it says whether the model found the target again.
    """
    if not 0.0 < at < 1.0:
        raise ValueError(f"occluder position {at}: expected a share of the sequence between 0 and 1")
    out = []
    for k, seq in enumerate(real):
        n = len(seq.frames)
        a = n // 2 if at == 0.5 else min(n - 1, max(1, int(round(at * n))))
        H, W = seq.frames[0].shape[:2]
        t = seq.truth[a]
        assert t is not None
        gw, gh = int(round(t.w * OCCLUDER_SIZE)), int(round(t.h * OCCLUDER_SIZE))
        occ = Rect(int(round(t.x + t.w / 2 - gw / 2)), int(round(t.y + t.h / 2 - gh / 2)), gw, gh).clip(W, H)
        other = real[(k + 1) % len(real)].frames
        src = other[len(other) // 2]
        patch = cv2.resize(src[:src.shape[0] // 3, :src.shape[1] // 3], (occ.w, occ.h), interpolation=cv2.INTER_AREA)
        frames, truth, hidden = list(seq.frames), list(seq.truth), set()
        for i in range(a, min(n, a + OCCLUDER_FRAMES)):
            img = frames[i].copy()
            img[occ.y:occ.y + occ.h, occ.x:occ.x + occ.w] = patch
            frames[i] = img
            tr = seq.truth[i]
            assert tr is not None
            tr = tr.clip(W, H)
            ix = max(0, min(tr.x + tr.w, occ.x + occ.w) - max(tr.x, occ.x))
            iy = max(0, min(tr.y + tr.h, occ.y + occ.h) - max(tr.y, occ.y))
            if ix * iy >= OCCLUDER_COVER * tr.w * tr.h:
                hidden.add(i)
            truth[i] = None
        out.append(Sequence(f"{seq.name} occluded", frames, truth, True, frozenset(hidden)))
    return out


class OursStepper:
    """`robot track FRAMES --init BOX` with the default perception config, one frame at a time (so the
    bench can step it in turn with the OpenCV trackers on the same frame)."""

    def __init__(self, seq: Sequence) -> None:
        from robot.track import make_pipeline

        self.seq, self.cfg, self.score = seq, PerceptionConfig(), Score()
        self.pipe = make_pipeline(self.cfg, seq.frames[0], seq.truth[0], 60.0, 0.0)
        self.prev = self.pipe.model.last if self.pipe.model is not None else None

    def step(self, i: int) -> None:
        from robot.track import is_lost

        seq, cfg, score, pipe = self.seq, self.cfg, self.score, self.pipe
        t0 = time.thread_time()
        per = pipe.process(seq.frames[i], i / 30.0, seq=i)
        score.times.append(time.thread_time() - t0)
        score.lost += is_lost(per, cfg.model.lost)
        f = per.followed
        if i in seq.hidden:
            score.hidden.append(0.0 if f is None or f.predicted else float(f.confidence))
        truth = seq.truth[i]
        if truth is None:
            return
        score.total += 1
        right = f is not None and f.box.iou(truth) >= 0.5
        score.hits += right
        if not right:
            score.misses.append(miss_row(i, None if f is None else f.box, truth,
                                         0.0 if f is None or f.predicted else float(f.confidence)))
        score.trusted.append((not is_lost(per, cfg.model.lost), right))
        score.confidence.append((0.0 if f is None or f.predicted else float(f.confidence), right))
        st = pipe.model.last if pipe.model is not None else None
        prev = self.prev
        if st is not None and prev is not None:
            size = math.sqrt(max(1, st.box.w * st.box.h))
            change = size / math.sqrt(max(1, prev.box.w * prev.box.h))
            step = math.hypot(st.centre[0] - prev.centre[0], st.centre[1] - prev.centre[1]) / size
            score.features.append((confidence_fit.features(st.psr_ratio, st.colour_ratio, st.peak, change, step),
                                   right))
        self.prev = st


class OpenCVStepper:
    """An OpenCV tracker (KCF, CSRT) initialised on the first box, one frame at a time."""

    def __init__(self, seq: Sequence, make) -> None:
        self.seq, self.score, self.tr = seq, Score(), make()
        b = seq.truth[0]
        self.tr.init(seq.frames[0], (b.x, b.y, b.w, b.h))

    def step(self, i: int) -> None:
        seq, score = self.seq, self.score
        t0 = time.thread_time()
        ok, box = self.tr.update(seq.frames[i])
        score.times.append(time.thread_time() - t0)
        score.lost += not ok
        truth = seq.truth[i]
        if truth is None:
            return
        score.total += 1
        score.hits += bool(ok) and Rect(*(int(round(v)) for v in box)).iou(truth) >= 0.5


def run_ours(seq: Sequence) -> Score:
    """`robot track FRAMES --init BOX` with the default perception config, alone."""
    s = OursStepper(seq)
    for i in range(1, len(seq.frames)):
        s.step(i)
    return s.score


def run_interleaved(seq: Sequence, makers: dict, block: int = 1) -> dict[str, Score]:
    """Ours and each OpenCV tracker on the same sequence, stepped in turn: each tracker gets `block` frames
    (default one), then the next tracker the same frames, before any of them goes on; the order rotates
    by one each block. Why: timed one whole sequence after another, a burst of load from other jobs on
    the machine could land on one tracker's run only and move the ratios; interleaved, a burst hits all
    of them alike, and none is always first on a frame (the first to read it also pays for bringing it
    into the cache). A block longer than one frame keeps each tracker's own data in the cache within the
    block (one frame at a time, each starts every frame on caches the others have just filled)."""
    if block < 1:
        raise ValueError(f"interleaving block {block}: expected at least 1 frame")
    steppers: list[tuple[str, object]] = [("ours", OursStepper(seq))]
    steppers += [(name, OpenCVStepper(seq, make)) for name, make in makers.items()]
    for n, start in enumerate(range(1, len(seq.frames), block)):
        frames = range(start, min(len(seq.frames), start + block))
        k = (n + 1) % len(steppers)
        for _, s in steppers[k:] + steppers[:k]:
            for i in frames:
                s.step(i)
    return {name: s.score for name, s in steppers}


def miss_row(frame: int, box: Rect | None, truth: Rect, confidence: float) -> tuple:
    """One wrong frame, for `--wrong`: frame, IoU, centre error x and y (px, ours minus the truth's, +y
    down), confidence, our box and the truth's (w x h), and the IoU our box would have at the truth's
    centre (near 1: the centre is what is wrong; low: the size or the aspect is)."""
    if box is None:
        return (frame, 0.0, float("nan"), float("nan"), confidence, "-", f"{truth.w}x{truth.h}", float("nan"))
    ex = (box.x + box.w / 2.0) - (truth.x + truth.w / 2.0)
    ey = (box.y + box.h / 2.0) - (truth.y + truth.h / 2.0)
    at = Rect(int(round(truth.x + truth.w / 2.0 - box.w / 2.0)), int(round(truth.y + truth.h / 2.0 - box.h / 2.0)),
              box.w, box.h)
    return (frame, box.iou(truth), ex, ey, confidence, f"{box.w}x{box.h}", f"{truth.w}x{truth.h}", at.iou(truth))


def ensure_contrib(argv: list[str]) -> int | None:
    """Re-run in bench/.venv (made if missing) when this cv2 has no CSRT; None to go on here."""
    if hasattr(cv2, "TrackerCSRT_create") and hasattr(cv2, "TrackerKCF_create"):
        return None
    if os.environ.get("ROBOT_BENCH_IN_VENV"):
        raise SystemExit("bench/.venv's cv2 has no TrackerCSRT_create: reinstall opencv-contrib-python-headless there")
    from importlib import metadata

    try:
        version = metadata.version("opencv-python-headless")
    except metadata.PackageNotFoundError:
        version = cv2.__version__
    py = BENCH_VENV / "bin" / "python"
    if not py.exists():
        print(f"(making {BENCH_VENV} with opencv-contrib-python-headless=={version} for KCF and CSRT)", flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(BENCH_VENV)], check=True)
        import scipy  # the pipeline's track assignment needs it there too

        subprocess.run([str(py), "-m", "pip", "install", "-q", f"opencv-contrib-python-headless=={version}",
                        f"numpy=={np.__version__}", f"scipy=={scipy.__version__}", "pyyaml"], check=True)
    env = dict(os.environ, ROBOT_BENCH_IN_VENV="1")
    return subprocess.call([str(py), str(Path(__file__).resolve()), *argv], env=env)


def bench_sequences(real: list[Sequence], rendered: list[Sequence], wrong: bool = False,
                    occluder_at: float = 0.5, makers: dict | None = None, block: int = 1) -> None:
    """Print the tables. `wrong`: also the table of every wrong real frame. `makers`: the OpenCV trackers
    by the names the tables give them (default: KCF and CSRT from opencv-contrib). `block`: frames each
    tracker steps in its turn (`run_interleaved`)."""
    makers = makers or {"KCF": cv2.TrackerKCF_create, "CSRT": cv2.TrackerCSRT_create}
    rows, pooled = [], {"ours": [], "KCF": [], "CSRT": []}
    means = {k: [] for k in pooled}
    lost_total = 0
    calib: list[tuple[bool, bool]] = []
    confs: list[tuple[float, bool]] = []
    feats: list[tuple[str, list[float], bool]] = []
    hidden_conf: dict[str, list[float]] = {}
    misses: list[tuple] = []
    for seq in real + rendered:
        h, w = seq.frames[0].shape[:2]
        scores = run_interleaved(seq, makers, block)
        o, k, c = scores["ours"], scores["KCF"], scores["CSRT"]
        hidden_conf[seq.name] = o.hidden
        rows.append((seq.name, f"{w}x{h}", len(seq.frames), o.success, o.median_ms, k.success, k.median_ms,
                     c.success, c.median_ms, c.median_ms / o.median_ms, k.median_ms / o.median_ms, o.lost))
        if seq.real:
            misses += [(seq.name, *m) for m in o.misses]
            lost_total += o.lost
            calib += o.trusted
            confs += o.confidence
            feats += [(seq.name, x, ok) for x, ok in o.features]
            for name, sc in scores.items():
                pooled[name] += sc.times
                means[name].append(sc.success)
        print(f"  {seq.name}: done", file=sys.stderr, flush=True)
    head = ["sequence", "size", "frames", "ours", "ours ms", "KCF", "KCF ms", "CSRT", "CSRT ms",
            "CSRT ms / ours", "KCF ms / ours", "ours lost"]
    table("Success (IoU >= 0.5, initialised once on the first box) and median ms per frame", head, rows)
    threshold = PerceptionConfig().model.lost
    hidden = {seq.name: hidden_conf[seq.name] for seq in real + rendered if seq.hidden}
    occ_rows = []
    for seq in occluded_sequences(real, occluder_at):
        o = run_ours(seq)
        plain = next(r for r in rows if r[0] == seq.name.removesuffix(" occluded"))
        occ_rows.append((seq.name, len(seq.hidden), sum(c < threshold for c in o.hidden), o.success, plain[3],
                         o.median_ms))
        hidden[seq.name] = o.hidden
        print(f"  {seq.name}: done", file=sys.stderr, flush=True)
    where = "the middle one" if occluder_at == 0.5 else f"the one {occluder_at:g} of the way through"
    table(f"Real sequences with an occluder pasted in ({OCCLUDER_FRAMES} frames from {where}; ours): hidden "
          f"frames reported lost, success on the frames it does not cover", [
              "sequence", "hidden frames", "reported lost", "success", "success without it", "ours ms"], occ_rows)
    med = {k: statistics.median(v) * 1e3 for k, v in pooled.items()}
    mean = {k: sum(v) / len(v) for k, v in means.items()}
    worst = min(r[3] / max(r[7], 1e-9) for r, s in zip(rows, real + rendered) if s.real)
    avg = {k: statistics.fmean(v) * 1e3 for k, v in pooled.items()}
    table("Real sequences: mean success and the median step over all their frames", [
        "tracker", "mean success", "median ms (all real frames)", "ratio to ours (ms)", "mean ms"], [
        ("ours", mean["ours"], med["ours"], 1.0, avg["ours"]),
        ("KCF", mean["KCF"], med["KCF"], med["KCF"] / med["ours"], avg["KCF"]),
        ("CSRT", mean["CSRT"], med["CSRT"], med["CSRT"] / med["ours"], avg["CSRT"])])
    print(f"\nOurs against CSRT on the real sequences: mean success {mean['ours']:.3f} vs {mean['CSRT']:.3f}, "
          f"worst sequence at {worst:.2f}x CSRT's; median step {med['CSRT'] / med['ours']:.1f}x faster than CSRT, "
          f"{med['KCF'] / med['ours']:.2f}x KCF's speed; {lost_total} real frames reported lost.")
    right_trusted = [tr for tr, ok in calib if ok]
    wrong_trusted = [tr for tr, ok in calib if not ok]
    print(f"Confidence threshold (perception.model.lost) on the real frames: {len(right_trusted)} right (IoU >= "
          f"0.5), {100 * sum(right_trusted) / max(1, len(right_trusted)):.1f} % of them trusted; "
          f"{len(wrong_trusted)} wrong, "
          f"{100 * (len(wrong_trusted) - sum(wrong_trusted)) / max(1, len(wrong_trusted)):.1f} % of them "
          "reported lost.")
    print(separation(confs, threshold, hidden))
    for line in learnt_confidence(feats):
        print(line)
    if wrong and misses:
        table("Wrong real frames (ours, IoU < 0.5): centre error in px (ours minus the truth's, +y down), and the "
              "IoU our box would have at the truth's centre", [
                  "sequence", "frame", "IoU", "centre error x", "centre error y", "confidence", "box", "truth",
                  "IoU at the truth's centre"], misses)


def learnt_confidence(feats: list[tuple[str, list[float], bool]]) -> list[str]:
    """A logistic combination of the model's per-frame features, fitted offline, validated by leaving
    each real sequence out in turn (bench/confidence_fit.py): what a learnt confidence would do on a
    sequence it was not fitted to."""
    names = [n for n, _, _ in feats]
    y = np.array([ok for _, _, ok in feats], np.float64)
    if len(set(names)) < 2 or y.min() == y.max():
        return ["Learnt confidence: needs right and wrong frames on two sequences or more."]
    x = np.array([v for _, v, _ in feats], np.float64)
    out = []
    for label, cols in (("PSR and colour ratios, peak", [0, 1, 2]), ("all five features", list(range(5)))):
        lo = confidence_fit.leave_one_sequence_out(x[:, cols], y, names)
        whole = confidence_fit.fit(x[:, cols], y)
        s_all = whole.score(x[:, cols])
        weights = ", ".join(f"{confidence_fit.FEATURES[c]} {w:+.2f}" for c, w in zip(cols, whole.w))
        out.append(f"Learnt confidence ({label}; logistic, leave one sequence out, {lo.folds} folds): held-out "
                   f"AUC {auc(list(lo.scores[lo.labels > 0]), list(lo.scores[lo.labels <= 0])):.3f}, at each "
                   f"fold's own threshold {100 * lo.right_kept:.1f} % of right frames kept, "
                   f"{100 * lo.wrong_flagged:.1f} % of wrong ones flagged; fitted on all: AUC "
                   f"{auc(list(s_all[y > 0]), list(s_all[y <= 0])):.3f} (standardised weights: {weights}).")
    return out


def auc(right: list[float], wrong: list[float]) -> float:
    """Probability that a right frame's confidence exceeds a wrong one's (ties count half): the area
    under the ROC curve, by ranks (Mann-Whitney U). 0.5: the confidence says nothing; nan: no pair."""
    if not right or not wrong:
        return float("nan")
    allv = np.asarray(right + wrong, np.float64)
    order = np.argsort(allv, kind="mergesort")
    ranks = np.empty(len(allv))
    sv = allv[order]
    i = 0
    while i < len(sv):  # average ranks over ties
        j = i
        while j + 1 < len(sv) and sv[j + 1] == sv[i]:
            j += 1
        ranks[order[i:j + 1]] = (i + j) / 2.0 + 1.0
        i = j + 1
    u = ranks[:len(right)].sum() - len(right) * (len(right) + 1) / 2.0
    return float(u / (len(right) * len(wrong)))


def separation(confs: list[tuple[float, bool]], threshold: float, hidden: dict[str, list[float]] | None = None) -> str:
    """How well the followed row's confidence separates right frames (IoU >= 0.5) from wrong ones on the
    real frames: the AUC, the shares split by `threshold`, and the threshold that would split them best
    (largest balanced accuracy) for comparison; then, per source, the share of frames with the target
    wholly hidden (`hidden`: their confidences) that are below `threshold`, i.e. reported lost."""
    right = [c for c, ok in confs if ok]
    wrong = [c for c, ok in confs if not ok]
    gone = ""
    if hidden:
        every = [c for v in hidden.values() for c in v]
        parts = ", ".join(f"{name} {sum(c < threshold for c in v)}/{len(v)}" for name, v in hidden.items())
        gone = (f" Target wholly hidden: {100 * sum(c < threshold for c in every) / max(1, len(every)):.1f} % "
                f"of {len(every)} frames below the threshold ({parts}).")
    if not right or not wrong:
        return (f"Confidence separation: {len(right)} right and {len(wrong)} wrong real frames (no AUC without "
                f"both).{gone}")

    def shares(t: float) -> tuple[float, float]:
        return sum(c >= t for c in right) / len(right), sum(c < t for c in wrong) / len(wrong)

    best = max(sorted(set(c for c, _ in confs)) + [threshold], key=lambda t: sum(shares(t)))
    ra, wb = shares(threshold)
    bra, bwb = shares(best)
    return (f"Confidence separation on the real frames: AUC {auc(right, wrong):.3f} (right vs wrong frames); at "
            f"the threshold {threshold:g}: {100 * ra:.1f} % of right frames above it, {100 * wb:.1f} % of wrong "
            f"frames below it; the best single threshold here ({best:.3f}) would split {100 * bra:.1f} % / "
            f"{100 * bwb:.1f} %.{gone}")


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="40 frames a sequence, fewer frames per median")
    ap.add_argument("--sequences", type=Path, default=None, help="folder of OTB-style sequences "
                    "(default: ../shared/data/sequences beside the repository)")
    ap.add_argument("--micro", action="store_true", help="also the synthetic acquisition/tracked-step/memory tables")
    ap.add_argument("--wrong", action="store_true", help="also list every wrong real frame (IoU < 0.5): centre "
                    "error, confidence, sizes")
    ap.add_argument("--occluder-at", type=float, default=0.5, metavar="SHARE", help="the pasted occluder "
                    "starts this share of the way through each real sequence (default 0.5, the middle frame)")
    # Default 10: a robot runs one tracker, so each tracker keeps its own data in the cache for most of its
    # frames (frame by frame, each starts every frame on the caches the others just filled: a cold-cache figure
    # that costs ours more than KCF); ten frames a turn still spread a burst of load over all three.
    ap.add_argument("--block", type=int, default=10, metavar="N", help="frames each tracker steps in its turn "
                    "before the next tracker gets the same frames (default 10; 1: frame by frame)")
    ap.add_argument("--here", action="store_true", help="never switch to bench/.venv (no KCF/CSRT without contrib)")
    args = ap.parse_args(argv)
    if not 0.0 < args.occluder_at < 1.0:
        ap.error(f"--occluder-at {args.occluder_at:g}: expected a share of the sequence between 0 and 1")
    if args.block < 1:
        ap.error(f"--block {args.block}: expected at least 1 frame")
    if not args.here:
        code = ensure_contrib(argv)
        if code is not None:
            return code
    cv2.setNumThreads(1)
    print(f"OpenCV {cv2.__version__}, numpy {np.__version__}, threads {cv2.getNumThreads()}; times are CPU ms "
          "per frame (median)")
    if hasattr(cv2, "TrackerCSRT_create"):
        root = args.sequences or default_sequences()
        limit = 40 if args.quick else None
        bench_sequences(real_sequences(root, limit), rendered_sequences(40 if args.quick else 120), args.wrong,
                        args.occluder_at, block=args.block)
    else:
        print("\n(OpenCV contrib trackers not in this environment: run without --here)")
    if args.micro:
        micro(15 if args.quick else 40)
    return 0


def micro(n: int) -> None:
    """The synthetic acquisition, tracked-step and memory tables (issue 5)."""
    acq = bench_acquisition(n)
    table("Full-frame acquisition (ms, median)", ["size", "cv bare Lab+inRange+CC", "ours lab", "ours hsv",
                                                  "ours yuv", "ours rgb", "ours lab, every pixel"], acq)
    trackers = ["kalman", "predictive", "mosse"]
    tracked, mem = bench_tracked(n, trackers)
    table("Tracked step, whole Pipeline.process (ms, median)",
          ["size", "kalman lab", "kalman hsv", "kalman yuv", "kalman rgb", "predictive lab", "mosse lab"], tracked)
    peaks = [(k[0], k[1], k[2], v / 1024.0) for k, v in mem.items() if k[2] == "lab"]
    table("Memory: tracemalloc peak over tracked steps after warm-up (KiB)", ["size", "tracker", "space", "KiB"],
          peaks)


if __name__ == "__main__":
    raise SystemExit(main())
