"""Checkpoints of a streamed run, and the resumable run folder.

A run with ``simulation.checkpoint_every`` set saves, at the first piece boundary
(:mod:`ur5_hd.stream`) at or after every multiple of that many simulated seconds, everything
the rest of the run depends on: MuJoCo's integration state (``mj_getState`` with
``mjSTATE_INTEGRATION``: positions, velocities, activations, controls, warm start, plugin
state, time) and ``qacc`` (the controller's velocity lead reads the last step's), the
digital controller's state (estimator and delay states, its records of the readings and
commands; the encoder noise is a function of the seed and is drawn again), the metric
accumulator, the number of rows in results.h5 and the loop's counters. It is pickled and
written atomically (:func:`ur5_hd.io.atomic_write_bytes`). Continuing from it runs the same
pieces with the same state, so the results equal an uninterrupted run's bit for bit.

The resumable folder: a run with checkpoints is written into the fixed hidden sibling
``.<name>.partial/<name>`` of its folder ``<name>`` (:func:`partial_dir`), not into a
random staging folder: an interrupt of any kind (Ctrl-C, SIGTERM, SIGKILL, a power cut)
leaves it in place, with ``INCOMPLETE`` saying when the last checkpoint was taken and how to
continue. ``ur5-hd simulate --resume DIR`` finds it there, reads its config.yaml and
checkpoint, cuts results.h5 back to the checkpoint's rows and runs on; a run that completes
is renamed into place like any run folder (:func:`ur5_hd.io.replace_output_dir`), so a
folder at ``<name>`` is always a complete run. A kill in the middle of writing a piece's rows
(milliseconds per piece) can leave results.h5 unreadable; --resume then says so.
"""

from __future__ import annotations

import json
import pickle
import shutil
from contextlib import contextmanager
from pathlib import Path

import mujoco
import numpy as np

from ur5_hd.errors import OutputExistsError, Ur5HdError
from ur5_hd.io import (atomic_write_bytes, atomic_write_text, ensure_parent, is_output_dir,
                       mark_output_dir, replace_output_dir)

CHECKPOINT = "checkpoint.pkl"
#: the marker of a run that has not completed (a diverged run's is PARTIAL)
MARKER = "INCOMPLETE"
#: what the stage records of the command that started it
STARTED = "resume.json"
#: the integration state (MuJoCo's own definition of what the next step depends on)
_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


class ResumeError(Ur5HdError):
    """No interrupted run to continue, or its checkpoint cannot be read."""


def partial_dir(out: Path) -> Path:
    """Where the resumable run of folder ``out`` is written until it completes."""
    out = Path(out)
    return out.parent / f".{out.name}.partial" / out.name


def physics_state(m: mujoco.MjModel, d: mujoco.MjData) -> dict:
    state = np.empty(mujoco.mj_stateSize(m, _STATE))
    mujoco.mj_getState(m, d, state, _STATE)
    return {"state": state, "qacc": d.qacc.copy()}


def restore_physics(m: mujoco.MjModel, d: mujoco.MjData, saved: dict) -> None:
    mujoco.mj_setState(m, d, saved["state"], _STATE)
    d.qacc[:] = saved["qacc"]


def controller_state(ctl, k: int) -> dict | None:
    """The state of a :class:`~ur5_hd.control.digital.DigitalController` after period
    ``k - 1`` (None: the precomputed state feedback, which has none)."""
    if not getattr(ctl, "digital", False):
        return None
    return {"w": ctl.w.copy(), "W": ctl.W[:k].copy(), "commanded": ctl.commanded[:k].copy()}


def restore_controller(ctl, saved: dict | None) -> None:
    if saved is None:
        return
    k = len(saved["W"])
    ctl.w[:] = saved["w"]
    ctl.W[:k] = saved["W"]
    ctl.commanded[:k] = saved["commanded"]


def save(stage: Path, ckpt: dict, out_name: str) -> None:
    """Write the checkpoint ``ckpt`` (``k``: the next period, ``t`` [s], ``n_total``) and
    the INCOMPLETE marker that says where the run stands."""
    atomic_write_bytes(stage / CHECKPOINT, pickle.dumps(ckpt, protocol=pickle.HIGHEST_PROTOCOL))
    atomic_write_text(stage / MARKER, (
        f"This run is incomplete: its last checkpoint is at t = {ckpt['t']:.6g} s (period "
        f"{ckpt['k']} of {ckpt['n_total']}). Continue it with `ur5-hd simulate --resume "
        f"{out_name}` (from the folder that holds {out_name}).\n"))


def load(stage: Path) -> dict | None:
    """The checkpoint in ``stage``, or None when the run stopped before its first one."""
    p = stage / CHECKPOINT
    if not p.is_file():
        return None
    try:
        return pickle.loads(p.read_bytes())
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError) as exc:
        raise ResumeError(f"cannot read the checkpoint {p}: {exc}") from None


def started(out: Path) -> dict:
    """What the interrupted run of ``out`` recorded when it started (``overwrite``), or
    :class:`ResumeError` when there is none."""
    p = partial_dir(out) / STARTED
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError):
        raise ResumeError(f"no interrupted run of '{out}' to resume (no {p}; only a run with "
                          "simulation.checkpoint_every can be resumed)") from None


def check_new(out: Path, overwrite: bool) -> None:
    """Refuse to start a run of ``out`` over an interrupted one unless ``overwrite``."""
    stage = partial_dir(out)
    if stage.exists() and not overwrite:
        raise OutputExistsError(f"an interrupted run of '{out}' is in '{stage.parent}': "
                                "continue it with --resume, or pass --overwrite to start again")


@contextmanager
def resumable_output_dir(out: Path, overwrite: bool, resume: bool = False):
    """Yield the resumable stage of ``out`` (:func:`partial_dir`, module docstring): a new
    one (an interrupted run's stage is replaced only with ``overwrite``), or with ``resume``
    the interrupted run's. On normal exit it replaces ``out``; on any exception it stays."""
    out = Path(out)
    stage = partial_dir(out)
    if resume:
        started(out)
    else:
        check_new(out, overwrite)
        if stage.exists():
            shutil.rmtree(stage.parent)
        ensure_parent(out)
        stage.mkdir(parents=True)
        mark_output_dir(stage, "run")
    yield stage
    for name in (MARKER, CHECKPOINT, STARTED):
        (stage / name).unlink(missing_ok=True)
    if not is_output_dir(stage):
        mark_output_dir(stage, "run")
    replace_output_dir(stage, out, overwrite)
    stage.parent.rmdir()
