"""The flexible arm at run time: indices, state read/write and the two spring modes.

:class:`Arm` wraps a compiled flexible model and one ``mjData``. It knows where each joint's
``motor{i}`` (theta = q_w / N) and ``spring{i}`` (torsion s) live in ``qpos``/``qvel`` and
converts to the report's variables:

* link angle      ``q_i   = theta_i - s_i``          [rad]
* motor angle     ``q_w,i = N theta_i``              [rad] (motor side)
* torsion         ``s_i   = q_w,i / N - q_i``        [rad] (MuJoCo's ``spring{i}``)
* true torsion    ``x_i = s_i + e(q_w,i)``            [rad] (with the transmission error e;
  x = s when it is off)
* spring torque   ``T(x_i) + h_i``, the flexspline torque on link i [Nm] (curve plus
  the hysteresis element's h = k (x - z), z the slider angle ``slip{i}``; h = 0 when off)

Spring modes (see :mod:`ur5_hd.model`):

* ``"native"`` (default): the exact K1/K2/K3 curve is MuJoCo's own passive force (joint
  stiffness K1 plus two dead-band tendon springs per joint), so every step stays in C and
  costs what a bare ``mj_step`` costs; ``mj_step`` and :meth:`Arm.step` are the same thing.
* ``"callback"``: the native spring is switched off in this arm's model and the exact curve
  T(s) is added to ``qfrc_passive`` by a Python passive-force callback on every physics step
  (:meth:`Arm.step` installs it, or use :meth:`Arm.stepping`
  around your own ``mj_step`` calls). It is the reference the native mode is tested against.

With hysteresis or the transmission error on (``robot.effects``, fidelity ``full``) the
passive-force callback is needed in both modes (:meth:`Arm.step` / :meth:`Arm.stepping`
install it): it adds the forces of the potential ``E(x) + k (x - z)^2 / 2`` at the true
torsion ``x = s + e(q_w)`` that the native spring (``E(s)`` on ``spring{i}``) lacks, the
rotor's share ``-(T(x) + h) N e'(q_w)`` on ``motor{i}``, and the hysteresis slider's dead
zone ``h - F sat(h / F)`` on ``slip{i}`` (:meth:`Arm.spring_energy` is that potential). It
reads everything from the ``mjData`` it is called with (``mjd_transitionFD``'s copies
included). It runs compiled (:mod:`ur5_hd.native`, the same sums in C: a step never enters
Python) when the library can be built, else in pure-Python floats (faster than numpy on
six joints); ``UR5_HD_CALLBACKS`` chooses.
"""

from __future__ import annotations

import contextlib
import math
from typing import Literal, NamedTuple

import mujoco
import numpy as np

from ur5_hd import native
from ur5_hd.config import N_JOINTS, RobotConfig
from ur5_hd.errors import ModelError
from ur5_hd.harmonic_drive import drives

SpringMode = Literal["native", "callback"]

#: MuJoCo's instability warnings: NaN, Inf or huge values in qpos, qvel, qacc (MuJoCo resets
#: the data after each of them)
UNSTABLE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                     mujoco.mjtWarning.mjWARN_BADQACC)


class FlangePose(NamedTuple):
    """Flange pose in the world (DH frame 0): position [m] and rotation matrix."""

    position: np.ndarray
    rotation: np.ndarray


class Arm:
    """A flexible UR5 model with its data and the report's state variables.

    Works on any model made of the arm's drive joints (``motor{i}``/``spring{i}`` with the
    ``spring{i}_k2``/``_k3`` tendons, and ``slip{i}`` with hysteresis): the full arm of
    :func:`ur5_hd.model.build_model` (six joints) or a one-drive rig of
    :func:`ur5_hd.model.build_drive_rig`; :attr:`joints` lists the 0-based arm joints present
    and every per-joint array has that length. The model must have been built with
    ``robot``'s flexspline effects (``robot.effects``)."""

    def __init__(self, model: mujoco.MjModel, robot: RobotConfig, spring: SpringMode = "native",
                 data: mujoco.MjData | None = None):
        from ur5_hd.errors import ConfigError, ModelError

        if spring not in ("native", "callback"):
            raise ConfigError("spring", spring, "'native' or 'callback'")
        self.model, self.robot, self.spring_mode = model, robot, spring
        self.data = data if data is not None else mujoco.MjData(model)
        name = lambda kind, n: mujoco.mj_name2id(model, kind, n)  # noqa: E731
        J = mujoco.mjtObj.mjOBJ_JOINT
        #: 0-based indices of the arm joints present in the model (all six for the arm; one
        #: for a drive rig of :func:`ur5_hd.model.build_drive_rig`).
        self.joints = np.array([i for i in range(N_JOINTS) if name(J, f"motor{i + 1}") >= 0])
        if self.joints.size == 0:
            raise ModelError("the model has no motor{i}/spring{i} joints: is it the flexible model?")
        self.n = int(self.joints.size)
        self.drives = tuple(drives(robot)[i] for i in self.joints)
        self.motor_joint = np.array([name(J, f"motor{i + 1}") for i in self.joints])
        self.spring_joint = np.array([name(J, f"spring{i + 1}") for i in self.joints])
        if (self.spring_joint < 0).any():
            raise ModelError("the model has motor{i} joints without their spring{i} joints")
        self.motor_qpos = model.jnt_qposadr[self.motor_joint]
        self.spring_qpos = model.jnt_qposadr[self.spring_joint]
        self.motor_dof = model.jnt_dofadr[self.motor_joint]
        self.spring_dof = model.jnt_dofadr[self.spring_joint]
        self.actuator = np.array([name(mujoco.mjtObj.mjOBJ_ACTUATOR, f"motor{i + 1}")
                                  for i in self.joints])
        self.flange_site = name(mujoco.mjtObj.mjOBJ_SITE, "flange")
        self.ratio = np.array([dr.ratio for dr in self.drives])
        self.curves = [dr.curve for dr in self.drives]
        T = mujoco.mjtObj.mjOBJ_TENDON
        self.spring_tendons = np.array([[name(T, f"spring{i + 1}_k2"), name(T, f"spring{i + 1}_k3")]
                                        for i in self.joints])
        if (self.spring_tendons < 0).any():
            raise ModelError("the model has no spring{i}_k2/_k3 tendons (the K2/K3 pieces of the "
                             "stiffness curve): rebuild it with ur5_hd.model (`ur5-hd model`)")
        #: the flexspline effects this arm simulates (from ``robot``; checked against the model)
        self.effects = robot.effects
        slip = np.array([name(J, f"slip{i + 1}") for i in self.joints])
        if (slip >= 0).any() != self.effects.hysteresis or \
                (self.effects.hysteresis and (slip < 0).any()):
            raise ModelError(
                f"the model {'has' if (slip >= 0).any() else 'lacks'} the hysteresis elements "
                f"slip{{i}} but the robot config has hysteresis "
                f"{'on' if self.effects.hysteresis else 'off'}: build the model from the same "
                "robot config (robot.fidelity / robot.hd_effects)")
        self.slip_joint = slip if self.effects.hysteresis else None
        self.slip_qpos = model.jnt_qposadr[slip] if self.effects.hysteresis else None
        self.slip_dof = model.jnt_dofadr[slip] if self.effects.hysteresis else None
        self.hysteresis_elements = [dr.hysteresis for dr in self.drives]
        self.transmission_errors = [dr.transmission_error for dr in self.drives]
        self._needs_callback = (spring == "callback" or self.effects.transmission_error
                                or self.effects.hysteresis)
        self._cb_joints = self._callback_tables()
        #: the compiled twin of the passive callback (:mod:`ur5_hd.native`; None: Python)
        self.native = native.library() if self._needs_callback else None
        self._native_rows = self._native_table() if self.native is not None else None
        #: the passive-force callback body, ``_passive(m, d)`` (see :meth:`_make_passive`)
        self._passive = self._make_passive()
        self._callback_installed = False
        if spring == "callback":
            model.jnt_stiffness[self.spring_joint] = 0.0
            model.qpos_spring[self.spring_qpos] = 0.0
            model.tendon_stiffness[self.spring_tendons.ravel()] = 0.0

    # ---- state -----------------------------------------------------------------------
    @property
    def q(self) -> np.ndarray:
        """Link angles q [rad]."""
        d = self.data
        return d.qpos[self.motor_qpos] - d.qpos[self.spring_qpos]

    @property
    def dq(self) -> np.ndarray:
        """Link velocities [rad/s]."""
        d = self.data
        return d.qvel[self.motor_dof] - d.qvel[self.spring_dof]

    @property
    def q_w(self) -> np.ndarray:
        """Motor (wave-generator) angles q_w = N theta [rad]."""
        return self.ratio * self.data.qpos[self.motor_qpos]

    @property
    def dq_w(self) -> np.ndarray:
        """Motor speeds [rad/s]."""
        return self.ratio * self.data.qvel[self.motor_dof]

    @property
    def torsion(self) -> np.ndarray:
        """Torsions s = q_w/N - q [rad] (MuJoCo's ``spring{i}`` coordinates)."""
        return self.data.qpos[self.spring_qpos].copy()

    @property
    def transmission_error(self) -> np.ndarray:
        """Transmission errors e(q_w) [rad, output side] (zero when off)."""
        if not self.effects.transmission_error:
            return np.zeros(self.n)
        q_w = self.q_w
        return np.array([te.error(x) for te, x in zip(self.transmission_errors, q_w)])

    @property
    def transmission_error_slope(self) -> np.ndarray:
        """de/dq_w [1] at the current motor angles (zero when off)."""
        if not self.effects.transmission_error:
            return np.zeros(self.n)
        q_w = self.q_w
        return np.array([te.slope(x) for te, x in zip(self.transmission_errors, q_w)])

    @property
    def true_torsion(self) -> np.ndarray:
        """Flexspline torsions x = s + e(q_w) [rad]: the gear output angle q_w/N + e minus
        the link angle; the spring and the hysteresis act on it."""
        return self.torsion + self.transmission_error

    @property
    def slip_angle(self) -> np.ndarray:
        """Hysteresis state: the slider angles z [rad] of the Maxwell-slip elements (equal
        to the true torsion, h = 0, when hysteresis is off)."""
        if not self.effects.hysteresis:
            return self.true_torsion
        return self.data.qpos[self.slip_qpos].copy()

    @property
    def hysteresis_torque(self) -> np.ndarray:
        """Hysteresis element torques on the links h = k (x - z) [Nm], |h| <= F."""
        if not self.effects.hysteresis:
            return np.zeros(self.n)
        k = np.array([el.stiffness for el in self.hysteresis_elements])
        return k * (self.true_torsion - self.slip_angle)

    @property
    def spring_torque(self) -> np.ndarray:
        """Flexspline torques on the links T(x) + h [Nm] (exact curve at the true torsion,
        plus the hysteresis element; T(s) with fidelity ``seed``)."""
        return self.spring_torque_of(self.true_torsion) + self.hysteresis_torque

    def flexspline_torques(self, qpos) -> np.ndarray:
        """Flexspline torques on the links T(x) + h [Nm], shape (..., n), of ``qpos`` rows
        (..., nq) of this model (e.g. a recorded run): the curve at the true torsion
        x = s + e(q_w) plus the hysteresis element k (x - z)."""
        qpos = np.asarray(qpos, dtype=float)
        x = qpos[..., self.spring_qpos]
        if self.effects.transmission_error:
            q_w = self.ratio * qpos[..., self.motor_qpos]
            x = x + np.stack([te.error(q_w[..., i])
                              for i, te in enumerate(self.transmission_errors)], axis=-1)
        t = np.stack([c.torque(x[..., i]) for i, c in enumerate(self.curves)], axis=-1)
        if self.effects.hysteresis:
            k = np.array([el.stiffness for el in self.hysteresis_elements])
            t = t + k * (x - qpos[..., self.slip_qpos])
        return t

    def spring_torque_of(self, s: np.ndarray) -> np.ndarray:
        """The six joints' stiffness curves T(s) [Nm] at torsions ``s`` [rad] (last axis:
        joints)."""
        s = np.asarray(s, dtype=float)
        if s.ndim == 1:
            return np.array([c.torque_scalar(x) for c, x in zip(self.curves, s.tolist())])
        return np.stack([c.torque(s[..., i]) for i, c in enumerate(self.curves)], axis=-1)

    def set_state(self, q, torsion=None, dq=None, dq_w=None, slip=None) -> None:
        """Set link angles q [rad], torsions s [rad] (default 0) and velocities [rad/s]
        (link velocity dq, motor speed dq_w; default: zero, or dq_w = N dq), and, with
        hysteresis, the slider angles ``slip`` z [rad] (default: the true torsion, a relaxed
        element, h = 0; sliders at rest), then run ``mj_forward``."""
        d = self.data
        q = np.asarray(q, dtype=float)
        s = np.zeros(self.n) if torsion is None else np.asarray(torsion, dtype=float)
        d.qpos[self.motor_qpos] = q + s
        d.qpos[self.spring_qpos] = s
        dq = np.zeros(self.n) if dq is None else np.asarray(dq, dtype=float)
        dth = dq if dq_w is None else np.asarray(dq_w, dtype=float) / self.ratio
        d.qvel[self.motor_dof] = dth
        d.qvel[self.spring_dof] = dth - dq
        if self.effects.hysteresis:
            d.qpos[self.slip_qpos] = self.true_torsion if slip is None else np.asarray(slip, float)
            d.qvel[self.slip_dof] = 0.0
        elif slip is not None:
            from ur5_hd.errors import ModelError
            raise ModelError("set_state(slip=...) needs the hysteresis elements "
                             "(robot.hd_effects.hysteresis)")
        with self.stepping():
            mujoco.mj_forward(self.model, d)

    def set_motor_torque(self, tau_w) -> None:
        """Motor torques tau_w [Nm, motor side]; the gear multiplies them by N."""
        self.data.ctrl[self.actuator] = tau_w

    def flange_pose(self) -> FlangePose:
        """Flange pose from the current kinematics (call after a step or mj_forward)."""
        d = self.data
        return FlangePose(d.site_xpos[self.flange_site].copy(),
                          d.site_xmat[self.flange_site].reshape(3, 3).copy())

    def link_mass_matrix(self) -> np.ndarray:
        """Link-side mass matrix M(q) [kg m^2] of the current pose (rotor inertias excluded).

        With q = theta - s and massless rotor bodies, dq/ds = -I, so M(q) is the torsion
        block of MuJoCo's full mass matrix (the rotors' armature sits on the theta block)."""
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, full)
        return full[np.ix_(self.spring_dof, self.spring_dof)]

    # ---- spring ------------------------------------------------------------------------
    @property
    def regions(self) -> np.ndarray:
        """Region of each joint's stiffness curve at the current true torsion: 0 (K1),
        1 (K2), 2 (K3)."""
        x = self.true_torsion
        return np.array([int(c.region(xi)) for c, xi in zip(self.curves, x)])

    def _callback_tables(self) -> list[tuple]:
        """Per joint, what the passive-force callback needs as plain Python numbers:
        qpos addresses of theta, s, z and dof addresses of theta, s, z (z: -1 without
        hysteresis); the curve's K1 [Nm/rad], phi1 [rad] and scalar torque; whether the
        native curve is on; k [Nm/rad], F [Nm]; the transmission error's a2, a1 [rad], 2N and
        2N a2."""
        out = []
        hyst = self.effects.hysteresis
        te_on = self.effects.transmission_error
        for j, dr in enumerate(self.drives):
            te = self.transmission_errors[j]
            el = self.hysteresis_elements[j]
            out.append((int(self.motor_qpos[j]), int(self.spring_qpos[j]),
                        int(self.slip_qpos[j]) if hyst else -1,
                        int(self.motor_dof[j]), int(self.spring_dof[j]),
                        int(self.slip_dof[j]) if hyst else -1,
                        dr.curve.K1, dr.curve.phi1, dr.curve.torque_scalar,
                        self.spring_mode == "native",
                        el.stiffness if hyst else 0.0, el.slip_torque if hyst else 0.0,
                        te.input2 if te_on else 0.0, te.output1 if te_on else 0.0,
                        2.0 * dr.ratio, 2.0 * dr.ratio * te.input2 if te_on else 0.0))
        return out

    def _native_table(self) -> np.ndarray:
        """The callback tables as the compiled callback takes them: per joint the
        :data:`ur5_hd.native.N_PARAM` numbers iq_t, iq_s, iq_z, iv_t, iv_s, iv_z, native,
        K1, K2 - K1, phi1, K3 - K2, phi2, k, F, a2, a1, 2N, 2N a2 (hd_callbacks.c)."""
        rows = []
        for row, dr in zip(self._cb_joints, self.drives):
            (iq_t, iq_s, iq_z, iv_t, iv_s, iv_z, k1, _, _, native_curve, k, F, a2, a1, n2,
             a2n2) = row
            (dk2, p1), (dk3, p2) = dr.curve.dead_bands
            rows.append([iq_t, iq_s, iq_z, iv_t, iv_s, iv_z, float(native_curve), k1, dk2, p1,
                         dk3, p2, k, F, a2, a1, n2, a2n2])
        return np.array(rows, dtype=float)

    def _make_passive(self, copies=(), previous=None):
        """The passive-force callback for this arm's model (and the models ``copies`` of the
        same layout; any ``mjData``; other models go to ``previous``), a closure over plain
        Python tables: it adds to qfrc_passive [Nm] what the native model
        lacks, the forces of the potential E(x) + k (x - z)^2 / 2 at the true torsion
        x = s + e(theta) minus the native E(s) (the whole curve in ``"callback"`` mode), and
        the slider's dead zone h - F sat(h / F):

        * torsion s: -(T(x) - T(s)) - h;   slider z: h - F sat(h / F);
        * rotor theta: -(T(x) + h) de/dtheta, de/dtheta = N de/dq_w.

        Pure-Python floats on lists (cheaper than numpy on six joints); the default
        configuration (native curve, hysteresis and transmission error) has its own loop
        without branches on the configuration."""
        own, qpos_own, frc_own = self.data, self.data.qpos, self.data.qfrc_passive
        model = self.model
        mine = {model._address} | {c._address for c in copies}
        tables = self._cb_joints
        sin, cos = math.sin, math.cos
        fx = self.effects
        if fx.transmission_error and fx.hysteresis and self.spring_mode == "native":
            def forces(q, out):
                for iq_t, iq_s, iq_z, iv_t, iv_s, iv_z, k1, p1, torque, _, k, F, a2, a1, n2, a2n2 \
                        in tables:
                    s = q[iq_s]
                    th = q[iq_t]
                    x2 = n2 * th  # 2 q_w
                    e = a2 * sin(x2) + a1 * sin(th)
                    x = s + e
                    if -p1 < x < p1 and -p1 < s < p1:  # both on the curve's K1 line
                        tx = k1 * x
                        dt = k1 * e
                    else:
                        tx = torque(x)
                        dt = tx - torque(s)
                    h = k * (x - q[iq_z])
                    out[iv_s] -= dt + h
                    out[iv_z] += h - F if h > F else (h + F if h < -F else 0.0)
                    out[iv_t] -= (tx + h) * (a2n2 * cos(x2) + a1 * cos(th))
        else:
            def forces(q, out):
                for iq_t, iq_s, iq_z, iv_t, iv_s, iv_z, k1, p1, torque, native, k, F, a2, a1, n2, a2n2 \
                        in tables:
                    s = q[iq_s]
                    if a2n2 == 0.0 and a1 == 0.0:  # no transmission error: x = s
                        x = s
                        tx = 0.0 if native else torque(s)
                        dt = tx
                        de = 0.0
                    else:
                        th = q[iq_t]
                        x2 = n2 * th
                        e = a2 * sin(x2) + a1 * sin(th)
                        de = a2n2 * cos(x2) + a1 * cos(th)
                        x = s + e
                        tx = torque(x)
                        dt = tx - torque(s) if native else tx
                    if iv_z >= 0:
                        h = k * (x - q[iq_z])
                        out[iv_s] -= dt + h
                        out[iv_z] += h - F if h > F else (h + F if h < -F else 0.0)
                        tx += h
                    else:
                        out[iv_s] -= dt
                    if de != 0.0:
                        out[iv_t] -= tx * de

        def passive(m, d):
            if m is not model and m._address not in mine:
                if previous is not None:
                    previous(m, d)
                return
            if d is own:
                qpos, f = qpos_own, frc_own
            else:
                qpos, f = d.qpos, d.qfrc_passive
            out = f.tolist()
            forces(qpos.tolist(), out)
            f[:] = out
        return passive

    @property
    def needs_callback(self) -> bool:
        """Whether stepping this arm's model needs :meth:`stepping` (``"callback"`` mode,
        hysteresis or transmission error)."""
        return self._needs_callback

    @contextlib.contextmanager
    def stepping(self, *copies: mujoco.MjModel):
        """Context in which ``mj_step`` (and ``mj_forward``, ``mjd_transitionFD``) is correct
        for this arm: installs the passive-force callback when the arm needs one
        (``"callback"`` mode, hysteresis or transmission error; process-wide in MuJoCo) and
        removes it afterwards. Nothing to do otherwise. ``copies``: other compiled models of
        the same layout (e.g. a modified copy linearised with ``mjd_transitionFD``) that the
        callback serves too (with any ``mjData``). Threads of one process take turns:
        the callbacks are process-wide."""
        if not self._needs_callback or (self._callback_installed and not copies):
            yield self
            return
        # MuJoCo's callbacks are process-wide: arms in other threads wait (re-entrant for
        # nested contexts in this one)
        with native.CALLBACK_LOCK:
            previous = mujoco.get_mjcb_passive()  # another arm's callback: chain, then restore
            lib = self.native
            was_installed = self._callback_installed
            if lib is not None and (previous is None or previous is lib.passive):
                # the compiled callback serves every registered model (other arms' included)
                registered = []
                try:
                    for m in (self.model, *copies):
                        lib.register(m, self._native_rows)
                        registered.append(m)
                    mujoco.set_mjcb_passive(lib.passive)
                    self._callback_installed = True
                    yield self
                finally:
                    mujoco.set_mjcb_passive(previous)
                    for m in registered:
                        lib.unregister(m)
                    self._callback_installed = was_installed
                return
            owner = native.owner_of(previous)   # the compiled callback, from Python
            chained = owner.call_passive if owner is not None else previous
            cb = self._make_passive(copies, chained)
            mujoco.set_mjcb_passive(cb)
            self._callback_installed = True
            try:
                yield self
            finally:
                mujoco.set_mjcb_passive(previous)
                self._callback_installed = was_installed

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics steps [timestep each] with the exact spring curve and
        the flexspline effects (the callback is installed for the call when needed and not
        already active)."""
        if self._needs_callback and not self._callback_installed:
            with self.stepping():
                mujoco.mj_step(self.model, self.data, nstep=nstep)
            return
        mujoco.mj_step(self.model, self.data, nstep=nstep)

    def spring_energy(self) -> float:
        """Elastic energy stored in the six flexsplines [J]: E(x) of the exact curve at the
        true torsion plus k (x - z)^2 / 2 of the hysteresis elements."""
        x = self.true_torsion
        e = sum(float(c.energy(x[i])) for i, c in enumerate(self.curves))
        if self.effects.hysteresis:
            k = np.array([el.stiffness for el in self.hysteresis_elements])
            e += float(0.5 * k @ (x - self.slip_angle) ** 2)
        return e


def make_arm(robot: RobotConfig | None = None, spring: SpringMode = "native",
             model: mujoco.MjModel | None = None) -> Arm:
    """Build the flexible model for ``robot`` (default configs/ur5.yaml) and wrap it."""
    from ur5_hd.config import load_robot
    from ur5_hd.model import build_model

    robot = robot or load_robot()
    return Arm(model if model is not None else build_model(robot), robot, spring)
