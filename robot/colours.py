"""`robot colours IMAGE --box x,y,w,h`: learn a colour class from a box and print its config block."""

from __future__ import annotations

import argparse
import sys

import cv2

from core.errors import ConfigError, RobotError


def colours(args: argparse.Namespace) -> int:
    from vision.acquire import learn_target_colour
    from vision.colour_learn import colour_class_yaml
    from vision.colour_model import learn_from_box
    from vision.config import PerceptionConfig

    image = cv2.imread(args.image, cv2.IMREAD_COLOR)
    if image is None:
        raise RobotError(f"{args.image}: cannot read the image (missing file or not an image format OpenCV knows)")
    from robot.track import parse_box

    box = parse_box(args.box, "--box")
    x, y, w, h = box.x, box.y, box.w, box.h
    if x < 0 or y < 0:
        raise ConfigError(f"--box {args.box}: x and y must be 0 or more")
    H, W = image.shape[:2]
    if x + w > W or y + h > H:
        raise ConfigError(f"--box {args.box}: reaches outside the {W}x{H} image (it ends at x {x + w}, y {y + h}); "
                          "give a box inside the image")
    # the same robust learning as robot track --init: the box's core, its majority colour, widened
    # tolerances; a box drawn round a ball holds background in its corners
    cls = learn_target_colour(image, box, space=args.space, name=getattr(args, "name", None) or "target")
    sys.stdout.write(colour_class_yaml(cls))
    # the tracker's own colour model (object against its surroundings), learnt the same way from this box
    share = learn_from_box(image, box).frame_share(image, (x, y, w, h))
    limit = PerceptionConfig().model.warn_share
    if share > limit:
        sys.stderr.write(f"robot colours: warning: the target's colours match {100 * share:.0f} % of the rest of "
                         f"the image (over {100 * limit:.0f} %): colour alone will not tell it from the "
                         "background; the tracker's correlation filter has to\n")
    else:
        sys.stderr.write(f"robot colours: the target's colours match {100 * share:.0f} % of the rest of the image\n")
    return 0
