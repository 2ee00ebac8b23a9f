#!/usr/bin/env python3
"""Reference values for the study statistics: reads JSON cases on stdin, each
{"x": [...], "y": [...], "method": "auto"|"exact"|"asymptotic"}, and prints, per case,
scipy's two-sided mannwhitneyu (statistic, pvalue) and, when len(x) == len(y), its
two-sided wilcoxon of x - y with the defaults (statistic, pvalue). Used by the test suite."""
import json
import sys

import numpy as np
from scipy import stats

out = []
for case in json.load(sys.stdin):
    x = np.asarray(case["x"], dtype=float)
    y = np.asarray(case["y"], dtype=float)
    mw = stats.mannwhitneyu(x, y, alternative="two-sided", method=case["method"])
    row = {"u1": float(mw.statistic), "p": float(mw.pvalue)}
    if len(x) == len(y) and np.any(x != y):
        w = stats.wilcoxon(x, y)
        row["w_statistic"] = float(w.statistic)
        row["w_p"] = float(w.pvalue)
    out.append(row)
json.dump(out, sys.stdout)
