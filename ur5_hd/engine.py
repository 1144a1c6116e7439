"""What computed a run: the package's and its numerical dependencies' versions and the code
that computed the gear's forces.

A run's ``metrics.json`` carries this record as ``engine``. Two runs of one scenario agree
bit for bit only on the same engine: another MuJoCo, NumPy or SciPy release, or another
implementation of the forces, sums in another order and moves the results by round-off.
"""

from __future__ import annotations

import platform

import mujoco
import numpy as np
import scipy

from ur5_hd.config import N_JOINTS, RobotConfig
from ur5_hd.gear import plugin
from ur5_hd.model import gear_plugin_config


def forces(robot: RobotConfig, spring: str = "native") -> str:
    """What computes the gear's forces in the model of ``robot`` (``spring`` as in
    :data:`ur5_hd.model.SPRING_MODES`): MuJoCo alone (the ``seed`` gear on the native spring
    has no plugin instance) or MuJoCo with the gear plugin, named by a digest of its C source
    (:func:`ur5_hd.gear.plugin.source_digest`). The state feedback is the package's one
    Python law (:class:`ur5_hd.control.controller.Controller`)."""
    if not any(gear_plugin_config(robot, i, spring) for i in range(N_JOINTS)):
        return "mujoco"
    return f"mujoco + plugin {plugin.NAME} source {plugin.source_digest()}"


def record(robot: RobotConfig, spring: str = "native") -> dict[str, str]:
    """The engine of a run of ``robot``'s model made in this process, for ``metrics.json``."""
    from ur5_hd import __version__

    return {"ur5_hd": __version__, "mujoco": mujoco.__version__, "numpy": np.__version__,
            "scipy": scipy.__version__, "python": platform.python_version(),
            "machine": platform.machine(), "forces": forces(robot, spring)}
