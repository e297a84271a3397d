"""How real the rendered camera looks: image statistics of rendered frames against real video (issue 12 point 1).

The real frames are the development set (`../shared/data/sequences/`, OTB
sequences with a ground-truth box per frame): the box is the target region,
the frame outside the box grown by half its size is the background. For
every sampled frame, of each region:

- per-channel mean and standard deviation (RGB), the HSV value's mean, and
  the saturation's mean and 90th percentile (its distribution's body and
  tail);
- of the whole frame: a noise level (Immerkaer 1996, "Fast noise variance
  estimation": the mean absolute response to a Laplacian-difference mask,
  which cancels edges and flat shading, scaled to a Gaussian sigma), the
  sharpness (variance of the Laplacian over the background) and the JPEG
  blockiness (mean absolute step across 8-pixel block edges over the mean
  step elsewhere: 1 for an uncompressed frame).

The spread of the real set is the range of the per-frame values over every
sampled frame of every sequence. Rendered frames of the default world
(robot driving and turning, camera as configured) under several lighting
levels are measured the same way, and each statistic's median over the
frames is compared with that range.

    .venv/bin/python bench/camera_realism.py                  # table: real spread, rendered per light level
    .venv/bin/python bench/camera_realism.py --set camera.jpeg_quality=0 --set room.floor.grain=0
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

LIGHT_LEVELS = (0.4, 0.55, 1.0, 1.5)  # the randomised scenarios' range (issue 12 point 2) and the dim room's 0.55
_IMMERKAER = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float32)


def noise_level(grey: np.ndarray) -> float:
    """Immerkaer's noise sigma estimate (grey levels) of a single-channel image."""
    h, w = grey.shape
    r = cv2.filter2D(grey.astype(np.float32), cv2.CV_32F, _IMMERKAER)[1:-1, 1:-1]
    return float(math.sqrt(math.pi / 2.0) * np.abs(r).sum() / (6.0 * (w - 2) * (h - 2)))


def blockiness(grey: np.ndarray) -> float:
    """Mean absolute step across 8 x 8 block edges / elsewhere, both directions (1: no block structure)."""
    g = grey.astype(np.float32)
    dx, dy = np.abs(np.diff(g, axis=1)), np.abs(np.diff(g, axis=0))
    at_x = (np.arange(dx.shape[1]) % 8) == 7
    at_y = (np.arange(dy.shape[0]) % 8) == 7
    edge = dx[:, at_x].mean() + dy[at_y].mean()
    rest = dx[:, ~at_x].mean() + dy[~at_y].mean()
    return float(edge / max(rest, 1e-6))


def frame_stats(bgr: np.ndarray, box: tuple[int, int, int, int]) -> dict[str, float]:
    """The statistics of one frame; `box` (x, y, w, h, 0-based pixels) is the target."""
    h, w = bgr.shape[:2]
    x, y, bw, bh = (int(round(v)) for v in box)
    tgt = np.zeros((h, w), bool)
    tgt[max(0, y):y + bh, max(0, x):x + bw] = True
    bg = np.ones((h, w), bool)
    m = max(bw, bh) // 2
    bg[max(0, y - m):y + bh + m, max(0, x - m):x + bw + m] = False
    grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
    out: dict[str, float] = {"noise": noise_level(grey), "blockiness": blockiness(grey)}
    lap = cv2.Laplacian(grey, cv2.CV_32F)
    out["sharpness"] = float(lap[bg].var()) if bg.any() else float(lap.var())
    for name, mask in (("target", tgt), ("background", bg)):
        if not mask.any():
            continue
        px = bgr[mask].astype(np.float64)
        s = hsv[:, :, 1][mask].astype(np.float64)
        for c, ch in zip((2, 1, 0), "rgb"):
            out[f"{name} mean {ch}"] = float(px[:, c].mean())
            out[f"{name} std {ch}"] = float(px[:, c].std())
        out[f"{name} value"] = float(hsv[:, :, 2][mask].mean())
        out[f"{name} saturation"] = float(s.mean())
        out[f"{name} saturation p90"] = float(np.percentile(s, 90))
    return out


def default_sequences() -> Path:
    for base in (ROOT.parent, ROOT.parent.parent):
        p = base / "shared" / "data" / "sequences"
        if p.is_dir():
            return p
    return ROOT.parent / "shared" / "data" / "sequences"


def real_stats(root: Path, per_sequence: int = 20) -> list[dict[str, float]]:
    """Statistics of `per_sequence` evenly spaced frames of each sequence under `root`."""
    out = []
    for seq in sorted(p for p in root.iterdir() if (p / "groundtruth.txt").is_file()):
        frames = sorted((seq / "img").glob("*.jpg"))
        boxes = [[float(v) for v in line.replace("\t", ",").split(",")]
                 for line in (seq / "groundtruth.txt").read_text().splitlines() if line.strip()]
        step = max(1, len(frames) // per_sequence)
        for i in range(0, min(len(frames), len(boxes)), step):
            img = cv2.imread(str(frames[i]), cv2.IMREAD_COLOR)
            if img is None:
                raise OSError(f"{frames[i]}: not a readable image")
            x, y, w, h = boxes[i]
            out.append(frame_stats(img, (x - 1, y - 1, w, h)))  # OTB boxes are 1-based
    if not out:
        raise FileNotFoundError(f"{root}: no sequence (a folder with groundtruth.txt and img/*.jpg)")
    return out


def rendered_stats(brightness: float, overrides: tuple[str, ...] = (), frames: int = 40,
                   width: int = 320, height: int = 240) -> list[dict[str, float]]:
    """Statistics of frames of the default world at `brightness`, the robot (sim.yaml's camera mount)
    driving and turning, so motion blur and the exposure loop act as they do in a run."""
    from fakes.render import Renderer
    from fakes.world import World
    from fakes.world_file import DEFAULT_WORLD, load_world

    w = World(load_world(DEFAULT_WORLD, [f"lighting.brightness={brightness}", *overrides]))
    w.head.height, w.head.forward, w.head.tilt = 0.4, 0.1, math.radians(-15)
    r = Renderer(w, width, height, math.radians(60))
    out = []
    for i in range(frames + 20):
        w.body.command(0.2, 0.4 * math.sin(i / 8.0))
        w.step(0.05)
        img, _, truth = r.render(w.time)
        box = truth.target(0).box
        if i >= 20 and box is not None:  # the exposure loop has settled
            out.append(frame_stats(img, box))
    return out


@dataclass
class Comparison:
    key: str
    low: float
    high: float
    rendered: dict[float, float]

    def inside(self, level: float) -> bool:
        return self.low <= self.rendered[level] <= self.high


def compare(real: list[dict[str, float]], rendered: dict[float, list[dict[str, float]]]) -> list[Comparison]:
    keys = [k for k in real[0] if all(k in s for s in real)]
    out = []
    for k in keys:
        vals = [s[k] for s in real if k in s]
        med = {lv: float(np.median([s[k] for s in ss if k in s])) for lv, ss in rendered.items()}
        out.append(Comparison(k, float(min(vals)), float(max(vals)), med))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sequences", type=Path, default=default_sequences())
    ap.add_argument("--set", action="append", default=[], help="world override key=value (repeatable)")
    args = ap.parse_args(argv)
    real = real_stats(args.sequences)
    rendered = {lv: rendered_stats(lv, tuple(args.set)) for lv in LIGHT_LEVELS}
    rows = compare(real, rendered)
    print(f"real: {len(real)} frames of {args.sequences}; rendered: default world, 320 x 240\n")
    print("| statistic | real min | real max | " + " | ".join(f"brightness {lv}" for lv in LIGHT_LEVELS) + " |")
    print("|---|---|---|" + "---|" * len(LIGHT_LEVELS))
    for c in rows:
        cells = [f"{c.rendered[lv]:.2f}" + ("" if c.inside(lv) else " (out)") for lv in LIGHT_LEVELS]
        print(f"| {c.key} | {c.low:.2f} | {c.high:.2f} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
