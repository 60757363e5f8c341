"""The same numbers: a scene run through Python gives, byte for byte, the
arrays `tissue run` writes for it; threads 1 and 2 give the same run; a run
done in pieces is the run done at once."""

import json

import numpy as np
import pytest

import tissue
from conftest import cli, small

KINDS = {
    "avm": {},
    "avm-cycling": {"cycling.tau_delta": 30.0},
    "tvm": {},
    "spv": {},
}


def same(a, b):
    """Byte-identical arrays: dtype, shape and every bit."""
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


TIMINGS = {"wall_seconds", "relax_seconds", "loop_seconds", "steps_per_second",
           "microseconds_per_cell_step", "threads"}


def strip(summary):
    """A summary without its timings."""
    return {k: v for k, v in summary.items() if k not in TIMINGS}


def python_run(scene, threads):
    sim = tissue.Simulation(scene, threads=threads)
    sim.relax()
    assert sim.run(scene["run.duration"]) is True
    return sim


@pytest.mark.parametrize("kind", KINDS)
def test_python_equals_the_command_line(kind, tissue_bin, tmp_path):
    scene = small(kind, **{"observe.dynamics.max_lag": 20.0}, **KINDS[kind])
    (tmp_path / "scene.toml").write_text(scene.to_toml())
    cli(tissue_bin, "run", tmp_path / "scene.toml", "--out", tmp_path / "cli")
    sim = python_run(scene, threads=None)
    run = tissue.open_run(tmp_path / "cli")
    final = run.final
    here = sim.snapshot().arrays()
    there = final.arrays()
    assert list(here) == list(there)
    for name in here:
        assert same(here[name], there[name]), name
        assert same(here[name], np.load(tmp_path / "cli" / "final" / f"{name}.npy")), name
    obs = sim.observables()
    files = run.observables
    assert files, "the scene observes"
    for name, array in files.items():
        assert same(obs[name], array), name
    # The scalars of summary.json are those of the observables.
    summary = run.summary
    for key in ("tau_alpha", "tau_alpha_raw", "diffusion_fit", "mean_stress_xy"):
        if key in summary:
            assert json.dumps(obs[key]) == json.dumps(summary[key]), key
    assert strip(sim.summary()) == strip(summary)
    if kind == "avm-cycling":
        events = run.events
        assert len(events["kind"]) > 10
        assert sim.summary()["cycling"]["events"] == summary["cycling"]["events"]


def test_tissue_run_equals_the_command_line(tissue_bin, tmp_path):
    scene = small("avm", **{"observe.dynamics.max_lag": 20.0})
    (tmp_path / "scene.toml").write_text(scene.to_toml())
    cli(tissue_bin, "run", tmp_path / "scene.toml", "--out", tmp_path / "cli")
    run = tissue.run(scene, tmp_path / "py")
    other = tissue.open_run(tmp_path / "cli")
    for a, b in [(run.final.arrays(), other.final.arrays()), (run.observables, other.observables)]:
        for name in b:
            assert same(a[name], b[name]), name
    assert strip(run.summary) == strip(other.summary)
    assert (tmp_path / "py" / "plots" / "tissue.png").is_file()


@pytest.mark.parametrize("kind", ["avm-cycling", "spv"])
def test_one_and_two_threads_give_the_same_run(kind):
    scene = small(kind, **KINDS[kind])
    one = python_run(scene, threads=1)
    two = python_run(scene, threads=2)
    assert two.threads == 2
    a, b = one.snapshot().arrays(), two.snapshot().arrays()
    for name in a:
        assert same(a[name], b[name]), name
    oa, ob = one.observables(), two.observables()
    for name in ("msd", "overlap_com_removed"):
        assert same(oa[name], ob[name]), name


def test_a_run_in_pieces_is_the_run_at_once():
    scene = small("avm-cycling", **KINDS["avm-cycling"])
    whole = python_run(scene, threads=None)
    parts = tissue.Simulation(scene)
    parts.relax()
    for span in (0.37, 12.0, 7.63, 20.0):
        parts.run(span)
    parts.step(0)
    assert parts.steps == whole.steps
    a, b = whole.snapshot().arrays(), parts.snapshot().arrays()
    for name in a:
        assert same(a[name], b[name]), name
    assert same(whole.observables()["msd"], parts.observables()["msd"])


def test_a_copy_and_a_pickle_continue_as_the_original(tmp_path):
    import pickle

    scene = small("avm-cycling", **KINDS["avm-cycling"])
    sim = tissue.Simulation(scene)
    sim.run(10.0)
    fork = sim.copy()
    pickled = pickle.loads(pickle.dumps(sim))
    for s in (sim, fork, pickled):
        s.run(15.0)
    a = sim.snapshot().arrays()
    for other in (fork, pickled):
        b = other.snapshot().arrays()
        for name in a:
            assert same(a[name], b[name]), name


def _run_pickled(sim):
    sim.run(10.0)
    return sim.snapshot().arrays()


def test_a_simulation_goes_to_spawned_processes():
    import multiprocessing

    scene = small("spv")
    sim = tissue.Simulation(scene, threads=1)
    sim.relax()
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(2) as pool:
        results = pool.map(_run_pickled, [sim, sim.copy()])
    here = _run_pickled(sim)
    for r in results:
        for name in here:
            assert same(here[name], r[name]), name
