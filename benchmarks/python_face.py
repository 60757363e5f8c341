"""What the Python module costs beside the command line (issue 29).

    python3 benchmarks/python_face.py [--repeats 3] [--duration 2000]

1. The default scene (configs/avm.toml, N = 300) run by `tissue run` and by
   `tissue.Simulation(...).run(...)`, alternately, with one thread each:
   the loop's wall seconds (summary.json's `loop_seconds`, the same clock
   in both), median of the repeats, and the median over rounds of the
   ratio within a round.
2. The cost of a callback every time unit (one that does nothing, and one
   that reads the MSD), against the same run without.
3. The time to copy the state of N = 100000 cells out as numpy arrays
   (`snapshot()` with every array read) and to fork the simulation
   (`copy()`), median of the repeats.
Prints a Markdown table; nothing is written.
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import tempfile
import time

import tissue

ROOT = pathlib.Path(__file__).resolve().parents[1]
BIN = ROOT / "target" / "release" / "tissue"


def cli_loop(scene, work, k):
    path = work / f"scene{k}.toml"
    path.write_text(scene.to_toml())
    out = work / f"cli{k}"
    subprocess.run([str(BIN), "run", str(path), "--out", str(out)], check=True,
                   capture_output=True, env={"RAYON_NUM_THREADS": "1"})
    return json.loads((out / "summary.json").read_text())["loop_seconds"]


def python_loop(scene, every=None, callback=None):
    sim = tissue.Simulation(scene, threads=1)
    sim.relax()
    sim.run(scene["run.duration"], every=every, callback=callback)
    return sim.summary()["loop_seconds"]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--duration", type=float, default=2000.0)
    a = p.parse_args()
    scene = tissue.Scene.default({"run.duration": a.duration})
    rows = []
    with tempfile.TemporaryDirectory() as d:
        work = pathlib.Path(d)
        cli, py, noop, reads = [], [], [], []
        for k in range(a.repeats):
            cli.append(cli_loop(scene, work, k))
            py.append(python_loop(scene))
            noop.append(python_loop(scene, every=1.0, callback=lambda s: None))
            reads.append(python_loop(scene, every=1.0,
                                     callback=lambda s: s.observables()["msd"] is None))
    m = statistics.median
    # Ratios of the runs of one round (run one after the other), median
    # over the rounds: the machine's drift cancels within a round.
    ratio = lambda a, b: m([x / y for x, y in zip(a, b)])
    rows.append(("default scene, `tissue run`", m(cli), 1.0))
    rows.append(("default scene, `Simulation.run`", m(py), ratio(py, cli)))
    rows.append(("... with a callback every time unit (returns None)", m(noop), ratio(noop, py)))
    rows.append(("... with a callback every time unit (reads the MSD)", m(reads), ratio(reads, py)))
    big = tissue.Simulation(tissue.Scene.default({"model.n_cells": 100000}), threads=1)
    snap, fork = [], []
    for _ in range(a.repeats):
        t = time.perf_counter()
        f = big.snapshot()
        arrays = [f.vertices, f.cell_offsets, f.cell_vertices, f.centres, f.tags,
                  f.polarity, f.area, f.perimeter, f.shape_index, f.sides]
        snap.append(time.perf_counter() - t)
        t = time.perf_counter()
        big.copy()
        fork.append(time.perf_counter() - t)
    assert len(arrays[0]) > 100000
    rows.append(("N = 100000: `snapshot()` and every array", m(snap), None))
    rows.append(("N = 100000: `copy()`", m(fork), None))
    print(f"duration {a.duration}, {a.repeats} repeats, one thread, medians\n")
    print("| what | seconds | ratio |\n| --- | --- | --- |")
    for what, s, r in rows:
        print(f"| {what} | {s:.3f} | {'' if r is None else f'{r:.3f}'} |")


if __name__ == "__main__":
    main()
