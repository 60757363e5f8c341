#!/usr/bin/env python3
"""Run two criterion bench binaries alternately and compare them.

    python3 benchmarks/alternate.py OLD_BENCH NEW_BENCH ROUNDS [FILTER] [-- CRITERION ARGS]

OLD_BENCH and NEW_BENCH are bench executables (`cargo bench --bench
model_step --no-run` prints the path; copy it out of target/ before
building the other commit). Each round runs OLD then NEW on the same
filter; a benchmark's figure in a round is criterion's point estimate of
the time per iteration, and the table gives, per benchmark, the median
over rounds of each binary and the median of the per-round ratios
new / old (ratios from neighbouring runs, so that the shared machine's
drifts cancel as far as they can), and the ratio of each binary's best
round (the noise of other tenants only ever adds time, so each binary's
fastest round is its least disturbed one).
"""
import re
import statistics
import subprocess
import sys

UNITS = {"ps": 1e-6, "ns": 1e-3, "µs": 1.0, "us": 1.0, "ms": 1e3, "s": 1e6}
LINE = re.compile(r"^(\S+)\s*\n?\s*time:\s+\[\S+ \S+ (\S+) (\S+) \S+ \S+\]", re.M)


def run(binary, filt, extra):
    out = subprocess.run(
        [binary, "--bench", *extra, filt], capture_output=True, text=True, check=True
    ).stdout
    return {name: float(v) * UNITS[u] for name, v, u in LINE.findall(out)}


def main():
    args = sys.argv[1:]
    extra = []
    if "--" in args:
        i = args.index("--")
        args, extra = args[:i], args[i + 1 :]
    old, new, rounds = args[0], args[1], int(args[2])
    filt = args[3] if len(args) > 3 else ""
    extra = extra or ["--warm-up-time", "1", "--measurement-time", "3"]
    times = {"old": [], "new": []}
    for r in range(rounds):
        for tag, binary in (("old", old), ("new", new)):
            times[tag].append(run(binary, filt, extra))
        # Each round's ratios as it ends (a round at N = 100000 takes about
        # 20 minutes, and an interrupted run keeps what it measured).
        o, w = times["old"][-1], times["new"][-1]
        ratios = ", ".join(f"{n} {w[n] / o[n]:.3f}" for n in sorted(set(o) & set(w)))
        print(f"round {r + 1} of {rounds} done: {ratios}", file=sys.stderr, flush=True)
    names = sorted(set(times["old"][0]) & set(times["new"][0]))
    print(
        "| benchmark | old (us, median) | new (us, median) "
        "| new / old (median of rounds) | new / old (best rounds) |"
    )
    print("| --- | --- | --- | --- | --- |")
    for n in names:
        o = [t[n] for t in times["old"]]
        w = [t[n] for t in times["new"]]
        ratios = [b / a for a, b in zip(o, w)]
        print(
            f"| {n} | {statistics.median(o):.1f} | {statistics.median(w):.1f} "
            f"| {statistics.median(ratios):.3f} | {min(w) / min(o):.3f} |"
        )


if __name__ == "__main__":
    main()
