#!/usr/bin/env python3
"""Compare the physics of two replicated runs of one scene, made by two binaries.

    python3 benchmarks/replica_compare.py OLD_RUN NEW_RUN [LAG ...]

OLD_RUN and NEW_RUN are run directories (or several, joined by commas,
whose replicas are pooled: one scene run with several seeds) of
`tissue run` with
`run.replicas = R` (R >= 16 for a change that must move trajectories: the
developers' guide) and `[observe.dynamics]`. For each replica it reads
`summary.json` (the energy per cell averaged over the run's last half,
`stationarity.energy.last_half_mean`; tau_alpha; D of the drift-removed
MSD) and `observables/lag.npy` with
`observables/msd_com_removed.npy` (the drift-removed MSD at the lags asked,
default four lags spread over the measured range). Each quantity's mean and
standard error over replicas is printed for both runs, with the difference
in combined standard errors, |m1 - m2| / sqrt(se1^2 + se2^2); the exit
status is 1 when one exceeds 2 (the tolerance the guide states: with five
to eight independent quantities, a real agreement passes all at 2 SE about
70% of the time, so a failure is a reason to look, and two in a row a
reason to doubt).
"""
import json
import math
import pathlib
import sys

import numpy as np


def replicas(runs):
    """Per replica of the comma-separated `runs`: (energy, tau_alpha, D,
    lag array, msd array)."""
    out = []
    dirs = [r for run in runs.split(",") for r in sorted((pathlib.Path(run) / "replicas").iterdir())]
    for r in dirs:
        s = json.loads((r / "summary.json").read_text())
        obs = s.get("observables", s)
        fit = obs.get("diffusion_fit") or s.get("diffusion_fit")
        lag = np.load(r / "observables" / "lag.npy")
        msd = np.load(r / "observables" / "msd_com_removed.npy")
        energy = (s.get("stationarity") or {}).get("energy") or {}
        out.append(
            (
                energy.get("last_half_mean", s["energy_per_cell"]),
                obs.get("tau_alpha", s.get("tau_alpha")),
                fit["diffusion"] if fit else None,
                lag,
                msd,
            )
        )
    return out


def mean_se(values):
    v = np.array([x for x in values if x is not None], dtype=float)
    if len(v) < 2:
        return float("nan"), float("nan"), len(v)
    return v.mean(), v.std(ddof=1) / math.sqrt(len(v)), len(v)


def main():
    old, new = replicas(sys.argv[1]), replicas(sys.argv[2])
    lag = old[0][3]
    if len(sys.argv) > 3:
        lags = [float(x) for x in sys.argv[3:]]
    else:
        positive = lag[lag > 0]
        lags = list(np.geomspace(positive[0] * 10, positive[-1], 4))
    rows = [
        ("energy per cell (last half)", [r[0] for r in old], [r[0] for r in new]),
        ("tau_alpha", [r[1] for r in old], [r[1] for r in new]),
        ("D", [r[2] for r in old], [r[2] for r in new]),
    ]
    for t in lags:
        i = int(np.argmin(np.abs(lag - t)))
        rows.append(
            (f"MSD at t = {lag[i]:.4g}", [r[4][i] for r in old], [r[4][i] for r in new])
        )
    print("| quantity | old (mean +- SE, n) | new (mean +- SE, n) | difference / combined SE |")
    print("| --- | --- | --- | --- |")
    worst = 0.0
    for name, a, b in rows:
        (ma, sa, na), (mb, sb, nb) = mean_se(a), mean_se(b)
        z = abs(ma - mb) / math.hypot(sa, sb)
        worst = max(worst, z)
        print(f"| {name} | {ma:.5g} +- {sa:.2g} ({na}) | {mb:.5g} +- {sb:.2g} ({nb}) | {z:.2f} |")
    sys.exit(1 if worst > 2 else 0)


if __name__ == "__main__":
    main()
