"""Saving, loading and reading run directories, and every kind of bad
input: each a Python exception with one clear message, nothing half
written, the simulation left usable."""

import json
import shutil

import numpy as np
import pytest

import tissue
from conftest import ROOT, cli, small
from test_identity import same


def arrays_equal(a, b):
    for name in a:
        assert same(a[name], b[name]), name


def test_a_python_checkpoint_continues_with_tissue_run_resume(tmp_path, tissue_bin):
    scene = small("avm-cycling", **{"cycling.tau_delta": 30.0})
    sim = tissue.Simulation(scene)
    sim.run(15.0)
    sim.save(tmp_path / "saved")
    assert sorted(p.name for p in (tmp_path / "saved").iterdir()) == [
        "checkpoint.json", "meta.json", "scene.toml"]
    cli(tissue_bin, "run", "--resume", tmp_path / "saved")
    sim.run(25.0)
    run = tissue.open_run(tmp_path / "saved")
    assert run.summary["status"] == "complete"
    arrays_equal(sim.snapshot().arrays(), run.final.arrays())
    arrays_equal(run.observables, {k: sim.observables()[k] for k in run.observables})


def test_load_refuses_a_complete_run(tmp_path, tissue_bin):
    scene = small("avm")
    (tmp_path / "scene.toml").write_text(scene.to_toml())
    cli(tissue_bin, "run", tmp_path / "scene.toml", "--out", tmp_path / "done")
    with pytest.raises(tissue.RunDirError, match="the run is complete"):
        tissue.Simulation.load(tmp_path / "done")


def test_a_stopped_command_line_run_continues_in_python(tmp_path, tissue_bin):
    scene = small("spv")
    (tmp_path / "scene.toml").write_text(scene.to_toml())
    cli(tissue_bin, "run", tmp_path / "scene.toml", "--out", tmp_path / "whole")
    cli(tissue_bin, "run", tmp_path / "scene.toml", "--out", tmp_path / "part", "--stop-after", 1234)
    sim = tissue.Simulation.load(tmp_path / "part")
    assert sim.steps == 1234 and sim.relaxed
    sim.run(40.0 - sim.time)
    whole = tissue.open_run(tmp_path / "whole")
    arrays_equal(sim.snapshot().arrays(), whole.final.arrays())
    obs = sim.observables()
    arrays_equal(whole.observables, {k: obs[k] for k in whole.observables})


def test_save_and_load_in_python(tmp_path):
    sim = tissue.Simulation(small("tvm"))
    with pytest.raises(RuntimeError, match="relaxed"):
        sim.save(tmp_path / "early")
    assert not (tmp_path / "early").exists()
    sim.run(10.0)
    sim.save(tmp_path / "s")
    with pytest.raises(tissue.RunDirError, match="already exists and is not empty"):
        sim.save(tmp_path / "s")
    back = tissue.Simulation.load(tmp_path / "s", threads=1)
    for s in (sim, back):
        s.run(10.0)
    arrays_equal(sim.snapshot().arrays(), back.snapshot().arrays())


def test_a_trajectory_reads_frame_by_frame(tmp_path):
    scene = small("avm-cycling", **{"cycling.tau_delta": 30.0, "trajectory.every": 1.0,
                                     "trajectory.chunk_frames": 16})
    with pytest.raises(tissue.SceneError, match="trajectory"):
        tissue.Simulation(scene)
    run = tissue.run(scene, tmp_path / "traj")
    frames = run.frames()
    assert len(frames) == 41
    times = [f.time for f in frames]
    assert times == [float(t) for t in range(41)]
    last = run.frames()[-1]
    arrays_equal(last.arrays(), run.final.arrays())
    assert last.tracer.sum() == 10
    assert len(last.polygons) == len(last) == len(last.tags)
    assert np.isclose(last.area.sum(), np.prod(last.box))
    png = last._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    events = run.events
    assert set(events["kind"]) <= {"division", "apoptosis", "removal",
                                   "division_skipped", "apoptosis_skipped"}
    assert events["time"].dtype == np.float64


def test_a_sweep_reads_as_columns(tmp_path, tissue_bin):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(
        f'base = "{ROOT / "configs" / "avm.toml"}"\n'
        "replicas = 2\n"
        'set = ["model.n_cells=64", "run.duration=10", "run.relax=2", '
        '"observe.dynamics.max_lag=5"]\n'
        "[[axis]]\n"
        'key = "model.v0"\n'
        "values = [0.05, 0.1]\n"
    )
    cli(tissue_bin, "sweep", "run", sweep, "--out", tmp_path / "sw")
    with pytest.raises(tissue.RunDirError, match="sweep collect"):
        tissue.open_sweep(tmp_path / "sw")
    cli(tissue_bin, "sweep", "collect", tmp_path / "sw")
    t = tissue.open_sweep(tmp_path / "sw")
    assert len(t["table"]["model.v0"]) == 4
    assert t["points"]["model.v0"].tolist() == [0.05, 0.1]


BAD_SCENE = [
    ({"model.s00": 3.9}, "field `model.s00`: unknown field `s00`"),
    ({"model.n_cells": "many"}, "field `model.n_cells`"),
    ({"model.s0": -1.0}, "field `model.s0` = -1 is not allowed: must be a finite number >= 0"),
    ({"run.dt": float("inf")}, "field `run.dt`"),
    ({"model.kind": "cellgpu"}, "field `model.kind`"),
]


@pytest.mark.parametrize("settings, message", BAD_SCENE)
def test_bad_scene_values_are_refused_with_the_command_lines_message(settings, message):
    with pytest.raises(tissue.SceneError, match=message.replace("(", r"\(").replace(")", r"\)")):
        tissue.Scene.default(settings)
    scene = tissue.Scene.default()
    before = scene.to_toml()
    with pytest.raises(ValueError):  # SceneError is a ValueError
        for k, v in settings.items():
            scene.set(k, v)
    assert scene.to_toml() == before, "a refused value leaves the scene as it was"


def test_settings_that_do_nothing_are_python_warnings():
    with pytest.warns(UserWarning, match="do nothing in a spv run: read by the vertex models"):
        tissue.Scene.default({"model.kind": "spv"})
    with pytest.warns(UserWarning, match="max_lag = 6000 is not below run.duration = 50"):
        scene = tissue.Scene.default({"run.duration": 50})
    import pickle
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert pickle.loads(pickle.dumps(scene)) == scene


def test_other_bad_scenes():
    with pytest.raises(tissue.SceneError, match="cannot read scene file"):
        tissue.Scene.from_file("no/such/scene.toml")
    with pytest.raises(tissue.SceneError, match="TOML syntax error at line 2"):
        tissue.Scene.from_toml("seed = 1\n[model\n")
    with pytest.raises(TypeError, match="a scene value must be"):
        tissue.Scene.default({"model.s0": object()})
    scene = tissue.Scene.default()
    scene.set("cycling", {"tau_delta": 300.0})
    assert scene["cycling.tau_delta"] == 300.0
    scene.set("cycling", None)
    with pytest.raises(KeyError):
        scene["cycling"]
    with pytest.raises(tissue.SceneError, match="no such field"):
        scene.set("cycling.tau_delta", None)


def test_bad_changes_of_a_running_simulation():
    sim = tissue.Simulation(small("avm"))
    sim.run(2.0)
    snap = sim.snapshot().arrays()
    for key, value, message in [
        ("model.n_cells", 64, "cannot change during a run: the state was built for it"),
        ("model.kind", "spv", "cannot change during a run"),
        ("run.dt", 0.005, "cannot change during a run"),
        ("model.v0", -0.1, "is not allowed"),
        ("model.v0", 0.0, None),  # allowed: dr = 1 keeps the polarities
        ("cycling.tau_delta", 100.0, "no \\[cycling\\] table"),
        ("run.duration", 1.0, "before the time the run has reached"),
        ("model.s0", None, "cannot remove a field"),
        ("model.nope", 1, "unknown field"),
    ]:
        if message is None:
            sim.set(key, value)
            sim.set(key, 0.05)
            continue
        with pytest.raises(tissue.SceneError, match=message):
            sim.set(key, value)
    sim.set("model.v0", 0.0)
    with pytest.raises(tissue.SceneError, match="would remove them"):
        sim.set("model.dr", 0.0)
    sim.set("model.v0", 0.05)
    arrays_equal(snap, sim.snapshot().arrays())
    sim.run(1.0)  # still usable


def test_bad_run_directories_name_the_file(tmp_path, tissue_bin):
    with pytest.raises(FileNotFoundError):
        tissue.open_run(tmp_path / "nothing")
    with pytest.raises(FileNotFoundError):
        tissue.Simulation.load(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(tissue.RunDirError, match="not a run directory"):
        tissue.open_run(tmp_path / "empty")
    scene = small("avm")
    run = tissue.run(scene, tmp_path / "r")
    with pytest.raises(FileExistsError):
        tissue.run(scene, tmp_path / "r")
    with pytest.raises(tissue.RunDirError, match="has no trajectory"):
        run.frames()
    damaged = tmp_path / "damaged"
    shutil.copytree(tmp_path / "r", damaged)
    v = damaged / "final" / "vertices.npy"
    v.write_bytes(v.read_bytes()[:-7])
    with pytest.raises(tissue.RunDirError, match="vertices.npy"):
        tissue.open_run(damaged).final
    (damaged / "summary.json").write_text('{"status": ')
    with pytest.raises(tissue.RunDirError, match="summary.json is not JSON"):
        tissue.open_run(damaged).summary
    (damaged / "observables" / "msd.npy").write_bytes(b"not numpy")
    with pytest.raises(tissue.RunDirError, match="msd.npy"):
        tissue.open_run(damaged).observables
    (damaged / "scene.toml").write_text("[model]\nkind = 3\n")
    with pytest.raises(tissue.RunDirError, match="scene.toml"):
        tissue.open_run(damaged)


def test_bad_checkpoints_name_what_does_not_fit(tmp_path):
    sim = tissue.Simulation(small("avm"))
    sim.run(2.0)
    sim.save(tmp_path / "a")
    other = tmp_path / "other-scene"
    shutil.copytree(tmp_path / "a", other)
    text = (other / "scene.toml").read_text().replace("s0 = 3.95", "s0 = 3.9")
    (other / "scene.toml").write_text(text)
    with pytest.raises(tissue.RunDirError, match="written for another scene"):
        tissue.Simulation.load(other)
    fmt = tmp_path / "other-format"
    shutil.copytree(tmp_path / "a", fmt)
    c = json.loads((fmt / "checkpoint.json").read_text())
    c["format"] = 99
    (fmt / "checkpoint.json").write_text(json.dumps(c))
    with pytest.raises(tissue.RunDirError, match="checkpoint format 99 is not this program's"):
        tissue.Simulation.load(fmt)
    (fmt / "checkpoint.json").write_text('{"format": 2, "state": {}}')
    with pytest.raises(tissue.RunDirError, match="is not a checkpoint"):
        tissue.Simulation.load(fmt)
    with pytest.raises(tissue.RunDirError, match="not a pickled simulation"):
        tissue.Simulation._restore(b"{}", None)


def test_a_failed_simulation_says_so_and_runs_no_more():
    # dt far above the stable step of the vertex model: the state blows up.
    scene = small("avm", **{"run.dt": 0.05, "t1.interval": 0.05, "model.ka": 400.0,
                            "run.max_move": 0.0, "run.untangle": False})
    sim = tissue.Simulation(scene)
    with pytest.raises(tissue.RunError):
        sim.run(40.0)
    with pytest.raises(tissue.RunError, match="failed and runs no more"):
        sim.run(1.0)
    assert sim.summary()["status"] == "failed"
