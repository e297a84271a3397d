"""`robot overhead`'s options, apart from the tracker so that `robot overhead --help` imports no OpenCV or numpy."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", nargs="?", default=None,
                   help="overhead config (default: the shipped configs/overhead/table.yaml)")
    p.add_argument("--sim", default=None, metavar="WORLD",
                   help="run on the simulated testbed of this world file (a shipped one by name: worlds/overhead/fleet7.yaml)")
    p.add_argument("--source", default=None, help="camera index, video file or folder (overrides camera.source)")
    p.add_argument("--names", default=None, help="comma-separated car names, left to right (overrides fleet)")
    p.add_argument("--csv", default=None, metavar="FILE", help="write name,t,x,y,heading,vx,vy,seen rows here")
    p.add_argument("--jsonl", default=None, metavar="FILE", help="write one JSON object per car per frame here")
    p.add_argument("--truth", default=None, metavar="FILE", help="with --sim: the ground truth, same columns")
    p.add_argument("--zenoh", action="store_true", help="turn the controller link on (link.zenoh)")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds of frames")
    p.add_argument("--record", default=None, metavar="FILE.mcap",
                   help="record every frame (JPEG), each car's report and the calibration to an MCAP file")
    p.add_argument("--view", default=None, metavar="[HOST:]PORT",
                   help="serve the live page: the frame with each car's outline, heading and name, and the cars' table")
