#!/usr/bin/env python3
"""Compare the single-event fields of two binaries over independent batches.

    python3 benchmarks/events_compare.py 'OLD_GLOB' 'NEW_GLOB'

Each glob names output directories of `tissue events` (one batch each,
made with different `seed`s, e.g. /tmp/evb-old-*). For each kind (mitosis,
apoptosis) and field of `summary.json` (w2_far, d_tau_mean, d_tau_fluc,
and |u| r at the innermost and outermost radius it reports) the mean and
standard error over batches are printed for both binaries, with the
difference in combined standard errors; exit status 1 when one exceeds 2.
"""
import glob
import json
import math
import statistics
import sys

FIELDS = ["w2_far", "d_tau_mean", "d_tau_fluc"]


def batches(pattern):
    out = []
    for d in sorted(glob.glob(pattern)):
        with open(f"{d}/summary.json") as f:
            out.append({k["kind"]: k for k in json.load(f)["kinds"]})
    return out


def values(runs, kind):
    rows = {}
    for run in runs:
        k = run[kind]
        for field in FIELDS:
            rows.setdefault(field, []).append(k[field])
        profile = k["u_abs_times_r"]
        for r, v in (profile[0], profile[-1]):
            rows.setdefault(f"|u| r at r = {r}", []).append(v)
    return rows


def mean_se(v):
    return statistics.mean(v), statistics.stdev(v) / math.sqrt(len(v)), len(v)


def main():
    old, new = batches(sys.argv[1]), batches(sys.argv[2])
    print("| kind | field | old (mean +- SE, batches) | new (mean +- SE, batches) | difference / combined SE |")
    print("| --- | --- | --- | --- | --- |")
    worst = 0.0
    for kind in old[0]:
        a, b = values(old, kind), values(new, kind)
        for field in a:
            (ma, sa, na), (mb, sb, nb) = mean_se(a[field]), mean_se(b[field])
            z = abs(ma - mb) / math.hypot(sa, sb) if sa or sb else 0.0
            worst = max(worst, z)
            print(
                f"| {kind} | {field} | {ma:.4g} +- {sa:.2g} ({na}) "
                f"| {mb:.4g} +- {sb:.2g} ({nb}) | {z:.2f} |"
            )
    sys.exit(1 if worst > 2 else 0)


if __name__ == "__main__":
    main()
