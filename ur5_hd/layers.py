"""The package's layers, lowest first: a module imports only from its own group and from
the layers below it (``tests/test_layers.py`` walks every import, module-level and
function-local, and holds the package to this).

Each layer is a tuple of groups; a group is a tuple of module names, each naming the
module or package itself and everything under it (the longest name that matches a module
decides its group). ``from ur5_hd import __version__`` (a dunder name of the package, no
code) is no dependency on the facade. Groups of one layer are peers and do not import each other: the
identification rigs and the controller design both take the step plan from
:mod:`ur5_hd.timing`, and the pipeline hands the design what it needs of the identification.

* base -- errors, input checks, progress lines, atomic files, the cache, rotations;
* config -- the pydantic models of robot and scenario (quantities, then the robot, the
  ``--set`` overrides, the scenario and its loader);
* timing, trajectory, metrics -- the physics step plan, the reference ellipse and its
  phase, the tracking figures of a run's arrays;
* gear -- the harmonic drive's physics (numpy reference, its compiled forces and their
  build);
* model -- the MJCF builders (and the pose IK on the rigid model);
* arm -- named state access on a model (modes, the reference's IK);
* identification | control -- the rigs' experiments | linear models, LQR, estimator,
  feedforward, the gate;
* simulation -- the closed loop, and the record of what computed it (versions, the forces'
  implementation);
* analysis -- frequency responses (simulation and control, never the pipeline);
* text -- what the commands and the pipeline print (:mod:`ur5_hd.outputs.text`);
* pipeline -- one ``simulate``: the staged run folder, its stages in order;
* outputs -- figures, video, report: functions of a run folder's data;
* sweep -- many pipeline runs, on a process pool or a Dask cluster;
* cli -- argument parsing and the commands (which own the forked workers), the package's
  public facade ``ur5_hd``.
"""

from __future__ import annotations

#: the package; its own name stands for the facade module ``ur5_hd/__init__.py`` alone
ROOT = "ur5_hd"

LAYERS: tuple[tuple[tuple[str, ...], ...], ...] = (
    (("ur5_hd.errors", "ur5_hd.validation", "ur5_hd.progress", "ur5_hd.io", "ur5_hd.cache",
      "ur5_hd.rotations", "ur5_hd.layers"),),
    (("ur5_hd.config.quantities",),),
    (("ur5_hd.config.robot",),),
    (("ur5_hd.config.overrides",),),
    (("ur5_hd.config.scenario", "ur5_hd.config"),),
    (("ur5_hd.timing", "ur5_hd.trajectory", "ur5_hd.metrics"),),
    (("ur5_hd.harmonic_drive", "ur5_hd.gear"),),
    (("ur5_hd.model", "ur5_hd.pose_ik"),),
    (("ur5_hd.arm", "ur5_hd.modal", "ur5_hd.ik"),),
    (("ur5_hd.identification",), ("ur5_hd.control",)),
    (("ur5_hd.simulation", "ur5_hd.engine", "ur5_hd.stream", "ur5_hd.checkpoint"),),
    (("ur5_hd.analysis",),),
    (("ur5_hd.outputs.text",),),
    (("ur5_hd.pipeline",),),
    (("ur5_hd.outputs",),),
    (("ur5_hd.sweep",),),
    (("ur5_hd.commands", "ur5_hd.cli", ROOT),),
)


def group_of(module: str) -> tuple[int, int] | None:
    """(layer index, group index) of the dotted ``module`` name: the group with the longest
    name that is the module or one of its parents (:data:`ROOT` matches only itself); None
    for a module no group names."""
    best, where = -1, None
    for i, layer in enumerate(LAYERS):
        for j, group in enumerate(layer):
            for name in group:
                inside = module.startswith(name + ".") and name != ROOT
                if (module == name or inside) and len(name) > best:
                    best, where = len(name), (i, j)
    return where
