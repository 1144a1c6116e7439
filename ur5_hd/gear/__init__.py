"""The harmonic drive's forces as a MuJoCo engine plugin.

``hd_gear.c`` is the one runtime implementation of the gear's flexspline forces beyond
MuJoCo's own elements (the transmission error's coupling, the hysteresis element, and the
stiffness curve when the model does not carry it natively); :mod:`ur5_hd.gear.plugin`
builds it against the installed ``mujoco`` wheel and registers it with MuJoCo
(:func:`ur5_hd.gear.plugin.load`). :mod:`ur5_hd.harmonic_drive` is the vectorised numpy
description of the same physics: analysis and the tests' oracle.
"""
