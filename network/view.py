"""`robot network --view FILE.png`: the learnt neighbourhood graph and the routes drawn over the floor plan.

The operator page (robot/view) streams one robot's frames and percepts; a
network is a graph, so it gets a picture of its own instead: cameras at
their places, a line per learnt link (solid both ways, dashed one way),
dead cameras crossed, each planned route as a thick polyline. Also printed
as text by `graph_text`.
"""

from __future__ import annotations

import cv2
import numpy as np

PPM = 50  # pixels per metre


def graph_text(summary: dict) -> str:
    lines = []
    for cam in summary["cameras"]:
        rep = summary["reports"].get(cam)
        lines.append(f"{cam}: " + ("dead or silent" if rep is None else "neighbours " + (", ".join(rep["neighbours"]) or "none")))
    for r in summary.get("routes", []):
        lines.append(f"route t={r['t']} {r['robot']}: {'-'.join(r['path'])}")
    return "\n".join(lines)


def draw_view(summary: dict, path: str) -> None:
    w, h = summary["floor"]
    img = np.full((int(h * PPM) + 40, int(w * PPM) + 40, 3), 245, np.uint8)

    def px(x, y):
        return int(20 + x * PPM), int(20 + (h - y) * PPM)

    cv2.rectangle(img, px(0, h), px(w, 0), (120, 120, 120), 2)
    for x0, y0, x1, y1 in summary.get("blocks", []):
        cv2.rectangle(img, px(x0, y1), px(x1, y0), (170, 170, 170), -1)
    pos = summary["positions"]
    reports = summary["reports"]
    for a, rep in reports.items():
        for b in rep["neighbours"]:
            both = a in reports.get(b, {}).get("neighbours", [])
            if both and a > b:
                continue
            colour = (60, 140, 60) if both else (60, 160, 220)
            cv2.line(img, px(*pos[a]), px(*pos[b]), colour, 3 if both else 1, cv2.LINE_AA)
    for r in summary.get("routes", []):
        pts = np.array([px(*pos[c]) for c in r["path"]], np.int32)
        cv2.polylines(img, [pts], False, (40, 40, 220), 6, cv2.LINE_AA)
    for cam, (x, y) in pos.items():
        alive = cam in summary.get("live", pos)
        cv2.circle(img, px(x, y), 14, (200, 120, 40) if alive else (90, 90, 90), -1, cv2.LINE_AA)
        cv2.putText(img, cam, (px(x, y)[0] - 6, px(x, y)[1] + 6), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2)
        if not alive:
            cv2.line(img, (px(x, y)[0] - 14, px(x, y)[1] - 14), (px(x, y)[0] + 14, px(x, y)[1] + 14), (0, 0, 200), 3)
    if not cv2.imwrite(path, img):
        raise OSError(f"cannot write {path}")
