"""`robot track`'s options, apart from robot/track.py so that declaring them imports no OpenCV or numpy.

The parser is built before any command runs; `robot track --help` and a
mistyped flag are answered from here in a fraction of a second, and the
pipeline (cv2, numpy, vision/) is imported only when frames are read.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The `track` subcommand's own options (robot/cli.py adds --set/--log-level/--log-file)."""
    parser.add_argument("source", help="video file, folder of numbered images, or camera index (0, 1, ...)")
    parser.add_argument("--out", default="-", metavar="FILE", help="CSV to write (default: standard output)")
    parser.add_argument("--init", default=None, metavar="X,Y,W,H",
                        help="start on this box (pixels) in the first frame; learns the colour if none is configured")
    parser.add_argument("--annotate", default=None, metavar="OUT.mp4", help="also write the video with boxes drawn")
    parser.add_argument("--config", default=None, help="platform config whose perception section is used")
    parser.add_argument("--perception", default=None, metavar="FILE",
                        help="a YAML file holding just a perception section (instead of --config)")
    parser.add_argument("--hfov", type=float, default=60.0, metavar="DEGREES",
                        help="the camera's horizontal field of view, for bearing and distance (default 60)")
    parser.add_argument("--fps", type=float, default=None,
                        help="frame rate for image folders and videos that do not say (default 30)")
    parser.add_argument("--max-frames", type=int, default=None, help="stop after this many frames")
