"""Seed 004's classifier figures from a confusion matrix (section 6.1): PPV, NPV, TPR, MCC.

False positives are split as in the seed's Table 1 (the wrong thing taken
for the robot while it is in view, FP_RS; a robot reported with none in
view, FP_NRS) and summed for the figures.
"""

from __future__ import annotations

import math


def metrics(c: dict[str, int]) -> dict[str, float]:
    tp, tn, fn = c["TP"], c["TN"], c["FN"]
    fp = c["FP_RS"] + c["FP_NRS"]
    ppv = tp / (tp + fp) if tp + fp else float("nan")
    npv = tn / (tn + fn) if tn + fn else float("nan")
    tpr = tp / (tp + fn) if tp + fn else float("nan")
    den = math.sqrt((tp + fp) * (tp + fn) * (tn + fp) * (tn + fn))
    mcc = (tp * tn - fp * fn) / den if den else float("nan")
    return {"PPV": ppv, "NPV": npv, "TPR": tpr, "MCC": mcc}
