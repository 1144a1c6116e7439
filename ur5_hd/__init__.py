"""ur5-hd: the UR5 arm with a Harmonic Drive in every joint, simulated in MuJoCo.

Public API (see the README):

* :func:`load_robot`, :func:`load_scenario` -- validated configs;
* :func:`build_model`, :func:`to_xml`, :func:`load_model` -- the MJCF model (flexible or
  rigid), a model file with the gear plugin registered;
* :class:`Arm`, :func:`make_arm` -- state of the flexible arm: link angles ``q``, motor angles
  ``q_w``, torsions, spring torques, flange pose;
* :class:`StiffnessCurve`, :class:`HarmonicDrive` -- the gear physics.

Importing the package does not change ``os.environ``; ``MUJOCO_GL`` matters only when a
video is rendered (:mod:`ur5_hd.outputs.gl`).
"""

from ur5_hd.outputs import gl as _gl

_gl.import_mujoco()  # with OpenGL off, whatever MUJOCO_GL says; rendering chooses (outputs/gl.py)
from ur5_hd.errors import (ConfigError, ModelError, OutputExistsError, SimulationError,
                           TrajectoryError, Ur5HdError)

__version__ = "0.1.0"

#: the public names and their modules, imported on first use: ``import mujoco`` imports
#: this package for its plugin entry point (ur5_hd.gear.plugin), which needs none of them
_LAZY = {"Arm": "ur5_hd.arm", "FlangePose": "ur5_hd.arm", "make_arm": "ur5_hd.arm",
         "load_robot": "ur5_hd.config", "load_scenario": "ur5_hd.config",
         "HarmonicDrive": "ur5_hd.harmonic_drive", "StiffnessCurve": "ur5_hd.harmonic_drive",
         "drives": "ur5_hd.harmonic_drive", "build_model": "ur5_hd.model",
         "build_spec": "ur5_hd.model", "load_model": "ur5_hd.model", "to_xml": "ur5_hd.model"}

__all__ = sorted(["ConfigError", "ModelError", "OutputExistsError", "SimulationError",
                  "TrajectoryError", "Ur5HdError", *_LAZY])


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ur5_hd' has no attribute {name!r}")


def __dir__():
    return __all__
