"""Seed 004's evaluation on the simulated building (issue 16): detection, speed, neighbourhood, routes, recovery.

    .venv/bin/python bench/bench_network.py            # ~5 min on 2 shared cores
    .venv/bin/python bench/bench_network.py --json out.json

One run of the acceptance story (network.story) on the in-process network
with the building's five cameras and two robots: learn the neighbourhood
(share of true links found and false links against time), a call at C,
camera B killed (time until no live camera keeps a link to it), a call at E
that keeps one robot busy, a call at C again that must go around B. Every
frame of every camera is scored against the truth (seed's Table 1: TP, TN,
FP_RS the wrong thing taken for a robot in view, FP_NRS a robot reported
with none in view, FN; frames where a marker is only partly in view are not
scored), by the agents' detector (persistence 10 frames) and by a shadow
detector without persistence, and printed beside the seed's Table 2.

Speed: CPU time (`time.thread_time`, one OpenCV thread) of the detector per
640x480 image against the number of markers in view (0-4; copies of the two
robots' markers rendered where they stand), given also as a ratio to one
BGR->HSV conversion of the same frame, so the figure survives a loaded
machine; and the per-step cost of the whole network with 1, 3 and 5
cameras. The load average is printed with them. No assertion here: the
acceptance test is tests/network/test_story.py.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import cv2

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.network_metrics import metrics  # noqa: E402
from fakes.building.render import CameraView  # noqa: E402
from fakes.building.spec import load_building  # noqa: E402
from fakes.building.world import BuildingWorld  # noqa: E402
from network import story  # noqa: E402
from network.sim import NetworkSim, markers_of  # noqa: E402
from vision.markers.detector import MarkerDetector  # noqa: E402

WORLD = ROOT / "worlds" / "network" / "building.yaml"
SEED_TABLE2_BEST = {"TPR": 0.897, "PPV": 0.969, "MCC": 0.879}  # seed 004, Table 2, best row (<= 20 m)
SEED_MS_PER_ROBOT = 16.0  # seed 004, section 6.1: ms per 640x480 image per robot, linear in robots


def speed_vs_markers(frames: int = 60) -> list[dict]:
    spec = load_building(WORLD, ["people.1.wave_from=1000"])
    cam = next(c for c in spec.cameras if c.name == "B")
    rows = []
    base = spec.robots[0]
    for n in range(0, 5):
        robots = tuple(dataclasses.replace(spec.robots[i % 2], name=f"m{i}",
                                           waypoints=((4.5 + 1.3 * i, 1.5 + (0.9 if i % 2 else 0.0)),))
                       for i in range(n))
        s = dataclasses.replace(spec, robots=robots or (dataclasses.replace(base, waypoints=((30.0, 30.0),)),))
        w = BuildingWorld(s)
        view = CameraView(s, cam)
        imgs = []
        for _ in range(frames):
            w.step(0.1)
            imgs.append(view.render(w.state()))
        det = MarkerDetector(markers_of(s), cam.width, cam.height, persistence=10)
        t0 = time.thread_time()
        seen = 0
        for k, img in enumerate(imgs):
            seen += len(det.process(img, 0.1 * k))
        t_det = (time.thread_time() - t0) / frames
        t0 = time.thread_time()
        for img in imgs:
            cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
        t_hsv = (time.thread_time() - t0) / frames
        rows.append({"markers": n, "ms_per_image": 1000 * t_det, "ms_per_marker": 1000 * t_det / max(n, 1),
                     "x_hsv": t_det / t_hsv, "found_per_image": seen / frames})
    return rows


def speed_vs_cameras(seconds: float = 5.0) -> list[dict]:
    spec = load_building(WORLD, ["people.1.wave_from=1000"])
    rows = []
    for n in (1, 3, 5):
        s = dataclasses.replace(spec, cameras=spec.cameras[:n])
        sim = NetworkSim(s)
        t0 = time.thread_time()
        steps = 0
        while sim.world.t < seconds:
            sim.step()
            steps += 1
        rows.append({"cameras": n, "ms_per_step": 1000 * (time.thread_time() - t0) / steps,
                     "agent_ms_per_image": 1000 * sim.detect_time / max(sim.frames, 1)})
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    out: dict = {"loadavg": os.getloadavg()}
    sim = NetworkSim(load_building(WORLD, ["people.1.wave_from=1000"]), shadow_persistence=0)
    learnt = story.learn(sim, limit=120.0)
    out["learn"] = {"learnt_at_s": learnt["learnt_at"], "curve": learnt["curve"],
                    "truth": sorted("".join(sorted(e)) for e in learnt["truth"])}
    first = story.call(sim, "C", 320, 240, limit=120.0)
    gone = story.kill(sim, "B", limit=120.0)
    busy = story.call(sim, "E", 320, 240, arrive=False)
    around = story.call(sim, "C", 320, 240, limit=150.0)

    def call_row(c):
        r = c["route"]
        return {"robot": r.robot if r else None, "path": list(r.path) if r else None, "arrived": c["arrived"],
                "time_s": round(c["time"], 1), "guided_by": c["guided_by"], "seen_at_call": c["seen_at_call"],
                "busy_at_call": c["busy_at_call"]}

    out["calls"] = {"first_at_C": call_row(first), "busy_at_E": call_row(busy), "around_B_at_C": call_row(around)}
    out["kill_B"] = {"links_gone_after_s": gone["unlearnt_at"],
                     "graph_after": sorted("".join(sorted(e)) for e in sim.learnt_graph())}
    out["detection"] = {cam: {"persistence_10": {**sim.counts[cam].c, **metrics(sim.counts[cam].c)},
                              "persistence_0": {**sim.shadow_counts[cam].c, **metrics(sim.shadow_counts[cam].c)}}
                        for cam in sim.counts}
    out["simulated_s"] = round(sim.world.t, 1)
    out["speed_vs_markers"] = speed_vs_markers()
    out["speed_vs_cameras"] = speed_vs_cameras()
    out["loadavg_end"] = os.getloadavg()

    print(f"simulated {out['simulated_s']} s; load average {out['loadavg']} -> {out['loadavg_end']}")
    print(f"\nneighbourhood = truth {out['learn']['truth']} after {learnt['learnt_at']} s of robots moving")
    print("  t (s) | share of true links | false links")
    for t, share, false in learnt["curve"][::3] + learnt["curve"][-1:]:
        print(f"  {t:5.0f} | {share:.2f} | {false}")
    for name, row in out["calls"].items():
        print(f"call {name}: {row['robot']} via {row['path']} arrived={row['arrived']} in {row['time_s']} s; "
              f"guided by {row['guided_by']}")
    print(f"camera B killed: links to it gone after {gone['unlearnt_at']} s; graph {out['kill_B']['graph_after']}")
    print("\ncamera | persist | TP | TN | FP_RS | FP_NRS | FN | PPV | NPV | TPR | MCC")
    for cam, d in out["detection"].items():
        for p, m in d.items():
            print(f"{cam} | {p[-2:]:>2} | {m['TP']} | {m['TN']} | {m['FP_RS']} | {m['FP_NRS']} | {m['FN']} | "
                  f"{m['PPV']:.3f} | {m['NPV']:.3f} | {m['TPR']:.3f} | {m['MCC']:.3f}")
    print(f"seed Table 2 best: TPR {SEED_TABLE2_BEST['TPR']} PPV {SEED_TABLE2_BEST['PPV']} MCC {SEED_TABLE2_BEST['MCC']}")
    print("\nmarkers in view | ms per image | ms per marker | x one HSV conversion | found per image")
    for r in out["speed_vs_markers"]:
        print(f"{r['markers']} | {r['ms_per_image']:.2f} | {r['ms_per_marker']:.2f} | {r['x_hsv']:.1f} | "
              f"{r['found_per_image']:.2f}")
    print(f"(seed: {SEED_MS_PER_ROBOT} ms per image per robot at 640x480)")
    print("\ncameras | ms per network step (render + agents) | agent ms per image")
    for r in out["speed_vs_cameras"]:
        print(f"{r['cameras']} | {r['ms_per_step']:.1f} | {r['agent_ms_per_image']:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
