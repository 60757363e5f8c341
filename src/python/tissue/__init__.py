"""tissue: a simulator of two-dimensional confluent tissues, from Python.

The active vertex model (AVM), the thermal vertex model (TVM) and the
self-propelled Voronoi model (SPV) on one footing, driven from Python with
numpy arrays. This module is a thin face over the program `tissue`: scenes
are validated by the same code as ``tissue run --set``, a ``Simulation`` is
the program's own step loop, and run directories are read by its readers.

    >>> import tissue
    >>> scene = tissue.Scene.default({"run.duration": 100})
    >>> sim = tissue.Simulation(scene)
    >>> sim.run(100)                      # relaxes first
    True
    >>> obs = sim.observables()           # lag, msd, overlap, tau_alpha, ...
    >>> frame = sim.snapshot()            # vertices, polygons, shape index, ...
    >>> run = tissue.run(scene, "runs/example")   # what `tissue run` does
    >>> run.summary["status"]
    'complete'
"""

from ._tissue import (
    CHANGEABLE,
    Frame,
    Frames,
    Run,
    RunDirError,
    RunError,
    Scene,
    SceneError,
    Simulation,
    __version__,
    open_run,
    open_sweep,
    run,
)

__all__ = [
    "CHANGEABLE",
    "Frame",
    "Frames",
    "Run",
    "RunDirError",
    "RunError",
    "Scene",
    "SceneError",
    "Simulation",
    "__version__",
    "open_run",
    "open_sweep",
    "run",
]
