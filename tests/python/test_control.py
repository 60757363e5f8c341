"""Control from Python: Ctrl-C, the GIL, callbacks and mid-run changes."""

import os
import signal
import threading
import time

import numpy as np
import pytest

import tissue
from conftest import small
from test_identity import same


def long_scene(duration=800.0):
    """An AVM of 400 cells running `duration` time units."""
    return small("avm", **{"model.n_cells": 400, "run.duration": duration})


def time_units_lasting(seconds):
    """How many time units of `long_scene` take about `seconds` of wall
    time here: measured on 20 time units after relaxation, so that the
    timing tests below neither finish before their interrupt on a fast
    machine nor take minutes on a slow one (a fixed duration did the
    first once the step got faster)."""
    sim = tissue.Simulation(long_scene())
    sim.relax()
    start = time.perf_counter()
    sim.run(20.0)
    return float(round(20.0 * seconds / (time.perf_counter() - start)))


def test_ctrl_c_raises_within_half_a_second_and_the_run_continues_exactly():
    # The interrupt comes after 0.5 s of a run sized to last about 2 s.
    total = time_units_lasting(2.0)
    sim = tissue.Simulation(long_scene(total))
    sim.relax()
    reference = sim.copy()
    sent = []

    def interrupt():
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(0.5, interrupt)
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        sim.run(total)
    latency = time.perf_counter() - sent[0]
    timer.join()
    assert latency < 0.5, f"KeyboardInterrupt {latency:.3f} s after SIGINT"
    assert 0 < sim.time < total
    sim.run(total - sim.time)
    reference.run(total)
    assert sim.steps == reference.steps
    a, b = sim.snapshot().arrays(), reference.snapshot().arrays()
    for name in a:
        assert same(a[name], b[name]), name
    assert same(sim.observables()["msd"], reference.observables()["msd"])


def test_ctrl_c_stops_tissue_run_with_a_checkpoint(tmp_path, tissue_bin):
    from conftest import cli

    # The interrupt comes after 1 s of a run sized to last about 4 s.
    scene = long_scene(time_units_lasting(4.0))

    def interrupt():
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(1.0, interrupt)
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        tissue.run(scene, tmp_path / "run")
    timer.join()
    run = tissue.open_run(tmp_path / "run")
    assert run.summary["status"] == "interrupted"
    cli(tissue_bin, "run", "--resume", tmp_path / "run")
    assert tissue.open_run(tmp_path / "run").summary["status"] == "complete"


def test_the_gil_is_released_while_the_simulation_computes():
    duration = time_units_lasting(1.0)
    sim = tissue.Simulation(long_scene())
    sim.relax()
    count = [0]
    stop = threading.Event()

    def counter():
        while not stop.is_set():
            count[0] += 1

    t = threading.Thread(target=counter)
    t.start()
    start = time.perf_counter()
    sim.run(duration)
    seconds = time.perf_counter() - start
    stop.set()
    t.join()
    # A Python thread that holds the GIL counts millions of times a second;
    # one shut out by a computation that keeps it counts at most a few
    # times per switch interval at the chunk boundaries (0.05 s apart).
    assert seconds > 0.3, "the run must be long enough to tell"
    assert count[0] > 1000 * seconds, f"{count[0]} counts in {seconds:.2f} s"


def displacement_sq(before, after):
    """Mean squared minimum-image displacement of the cells between two
    frames (cells matched by tag)."""
    box = before.box
    a = before.centres[np.argsort(before.tags)]
    b = after.centres[np.argsort(after.tags)]
    d = b - a
    d -= box * np.round(d / box)
    return float(np.mean(np.sum(d * d, axis=1)))


def test_a_callback_ramps_v0_and_the_cells_move_faster():
    # A fluid AVM (s0 = 4.0, N = 200): after relaxing, two forks of the
    # same state run 40 time units; in one a callback raises v0 from 0.05
    # to 0.2 in steps of 0.0375 over the first 4 time units. Over the
    # last 20 time units the cells of the ramped fork must move farther.
    # Free self-propelled cells (Dr = 1) have MSD(t) = 2 v0^2 (t - 1 +
    # e^-t) / Dr^2, so four times v0 is sixteen times the MSD; in this
    # fluid tissue the measured ratio is 16-17 (seeds 1-3). A factor of 4
    # is the bound asserted: far below what the physics gives, far above
    # what the noise between two forks of 200 cells over one window can
    # make (their MSDs differ by tens of percent, not by a factor of 4).
    scene = small("avm", **{"model.n_cells": 200, "model.s0": 4.0, "model.v0": 0.05})
    sim = tissue.Simulation(scene)
    sim.relax()
    control = sim.copy()
    seen = []

    def ramp(s):
        seen.append(s.time)
        if s.time <= 4.0:
            s.set("model.v0", 0.05 + 0.0375 * s.time)

    assert sim.run(20.0, every=1.0, callback=ramp) is True
    control.run(20.0)
    assert seen == [float(t) for t in range(1, 21)]
    assert sim.scene["model.v0"] == pytest.approx(0.2)
    a0, c0 = sim.snapshot(), control.snapshot()
    sim.run(20.0)
    control.run(20.0)
    ramped = displacement_sq(a0, sim.snapshot())
    steady = displacement_sq(c0, control.snapshot())
    assert ramped > 4 * steady, f"MSD over 20 after the ramp {ramped:.4g}, without {steady:.4g}"


def test_a_callback_stops_the_run_and_an_exception_propagates():
    sim = tissue.Simulation(small("avm"))
    reference = sim.copy()
    assert sim.run(40.0, every=2.0, callback=lambda s: s.time >= 10.0) is False
    assert sim.time == pytest.approx(10.0)

    class Boom(Exception):
        pass

    def fail(s):
        raise Boom("in the callback")

    with pytest.raises(Boom):
        sim.run(30.0, every=5.0, callback=fail)
    assert sim.time == pytest.approx(15.0)
    with pytest.raises(TypeError, match="return True to stop"):
        sim.run(30.0, every=5.0, callback=lambda s: "yes")
    # Stopped three times, the run goes on as one that never was.
    sim.run(40.0 - sim.time)
    reference.run(40.0)
    a, b = sim.snapshot().arrays(), reference.snapshot().arrays()
    for name in a:
        assert same(a[name], b[name]), name


def test_changes_reach_the_state():
    # Targets and moduli: the energy the model reports after the change is
    # the area-perimeter energy of its cells with the new parameters
    # (A0 = 1, P0 = s0), to rounding.
    sim = tissue.Simulation(small("avm"))
    sim.run(5.0)
    for key, value in [("model.s0", 3.7), ("model.kp", 0.5), ("model.ka", 2.0)]:
        sim.set(key, value)
    sim.run(1.0)
    f = sim.snapshot()
    energy = np.mean(2.0 * (f.area - 1.0) ** 2 + 0.5 * (f.perimeter - 3.7) ** 2)
    assert sim.summary()["energy_per_cell"] == pytest.approx(energy, rel=1e-9)

    # Temperature 0 in the thermal model: a pure descent, the energy falls.
    tvm = tissue.Simulation(small("tvm"))
    tvm.run(5.0)
    tvm.set("model.temperature", 0.0)
    before = tvm.summary()["energy_per_cell"]
    tvm.run(5.0)
    assert tvm.summary()["energy_per_cell"] < before

    # tau_delta: the event rate from the change on is N / tau_delta.
    cyc = tissue.Simulation(small("avm-cycling", **{"cycling.tau_delta": 30.0}))
    cyc.run(5.0)
    cyc.set("cycling.tau_delta", 15.0)
    cyc.set("run.duration", 80.0)
    assert (cyc.scene["cycling.tau_delta"], cyc.scene["run.duration"]) == (15.0, 80.0)
    before = cyc.summary()["cycling"]["events"]
    cyc.run(30.0)
    # 100 / 15 events per unit time: 200 expected in 30 (Poisson, sd 14;
    # at the old rate 100): within 4 sd of the new rate.
    events = cyc.summary()["cycling"]["events"] - before
    assert 143 < events < 257, events


def test_ctrl_c_during_relaxation_and_relaxation_continues_exactly():
    # A relaxation long enough (6000 steps at N = 3000, a topology pass
    # after each) that an interrupt after 0.1 s lands inside it: the
    # earlier 3000 steps, interrupted after 0.3 s, could end first once
    # the fold repair got faster (a64e6ce's CI run failed so).
    scene = small("avm", **{"model.n_cells": 3000, "run.relax": 60.0, "run.duration": 1.0})
    sim = tissue.Simulation(scene)
    reference = sim.copy()
    timer = threading.Timer(0.1, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    start = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        sim.relax()
    timer.join()
    assert time.perf_counter() - start < 0.1 + 0.5
    assert not sim.relaxed
    sim.relax()
    reference.relax()
    a, b = sim.snapshot().arrays(), reference.snapshot().arrays()
    for name in a:
        assert same(a[name], b[name]), name
