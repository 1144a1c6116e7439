"""Compiled MuJoCo callbacks: the harmonic drive's passive forces and the state feedback in C.

MuJoCo calls its passive-force callback on every physics step and its control callback in
every ``mj_forward``. Written in Python (:meth:`ur5_hd.arm.Arm._make_passive`,
:func:`ur5_hd.simulation.closed_loop`) each call enters the interpreter: with the full gear
that is about 5 us per step against 8 us for the step itself, and the controller's
per-period numpy work about 10 us. ``hd_callbacks.c`` computes the same sums in the same
order in C; MuJoCo's Python bindings install a ctypes function pointer as the raw callback,
so a step with it never enters Python.

The source is compiled on first use with the system C compiler (``$CC``, else ``cc``)
against the headers that ship with the ``mujoco`` wheel, into ``<cache>/native/`` (the
cache folder of :mod:`ur5_hd.cache`, or a temporary folder when that is not writable),
named by a digest of the source, the MuJoCo version and the platform; the file is written
under a temporary name and renamed, so concurrent processes (sweep workers) never load a
half-written library.

``UR5_HD_CALLBACKS`` chooses: ``auto`` (default: compiled when a compiler is found, else the
Python callbacks with one note on stderr), ``native`` (compiled, or an error naming the
reason) or ``python``. Both give the same physics; the tests hold them to round-off.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import mujoco
import numpy as np

from ur5_hd.errors import ConfigError, SimulationError

#: values of ``UR5_HD_CALLBACKS``
CHOICES = ("auto", "native", "python")
#: per-joint table width of ``hd_register`` (see hd_callbacks.c) and the joints it holds
N_PARAM, MAX_JOINTS = 18, 6
#: the library's interface version (hd_abi: version, table width, joints)
ABI = 3 * 10000 + N_PARAM * 100 + MAX_JOINTS
_SOURCE = Path(__file__).with_name("hd_callbacks.c")

#: held while a process-wide MuJoCo callback of ur5_hd is installed (Arm.stepping, the
#: compiled closed loop): two threads of one process cannot step arms at once
CALLBACK_LOCK = threading.RLock()

_VOID_CB = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
_DP = ctypes.POINTER(ctypes.c_double)
_IP = ctypes.POINTER(ctypes.c_int)


class NativeCallbacks:
    """The loaded library: ``passive`` and ``control`` are the ctypes function pointers to
    install with ``mujoco.set_mjcb_passive`` / ``set_mjcb_control``."""

    def __init__(self, path: Path):
        lib = ctypes.CDLL(str(path))
        if lib.hd_abi() != ABI:
            raise OSError(f"{path}: interface {lib.hd_abi()} is not {ABI}")
        self.path = path
        self._lib = lib
        self._count: dict[int, int] = {}
        lib.hd_register.argtypes = [ctypes.c_void_p, ctypes.c_int, _DP]
        lib.hd_register.restype = ctypes.c_int
        lib.hd_unregister.argtypes = [ctypes.c_void_p]
        lib.hd_unregister.restype = None
        lib.hd_control_begin.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int,
                                         ctypes.c_int, _IP, _DP, _DP, _DP, _DP,
                                         ctypes.c_double, ctypes.c_double, ctypes.c_double]
        lib.hd_control_begin.restype = ctypes.c_int
        lib.hd_control_periods.restype = ctypes.c_int
        #: the passive-force callback (install with mujoco.set_mjcb_passive)
        self.passive = _VOID_CB(ctypes.cast(lib.hd_passive, ctypes.c_void_p).value)
        #: the control callback (install with mujoco.set_mjcb_control)
        self.control = _VOID_CB(ctypes.cast(lib.hd_control, ctypes.c_void_p).value)
        self._raw_passive = lib.hd_passive
        self._raw_passive.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        self._raw_passive.restype = None

    # ---- passive forces ---------------------------------------------------------------
    def register(self, model: mujoco.MjModel, table: np.ndarray) -> None:
        """Give ``model`` its per-joint table, (n, :data:`N_PARAM`) doubles."""
        t = np.ascontiguousarray(table, dtype=float)
        if t.ndim != 2 or t.shape[1] != N_PARAM or not 1 <= t.shape[0] <= MAX_JOINTS:
            raise ValueError(f"native passive table of shape {t.shape}: expected (1..{MAX_JOINTS}, "
                             f"{N_PARAM})")
        rc = self._lib.hd_register(model._address, t.shape[0], t.ctypes.data_as(_DP))
        if rc == -3:
            raise ValueError("native passive table: an address outside the model's qpos / dofs")
        if rc != 0:
            raise SimulationError("too many models registered with the native passive-force "
                                  "callback at once (64)")
        self._count[model._address] = self._count.get(model._address, 0) + 1

    def unregister(self, model: mujoco.MjModel) -> None:
        """Undo one :meth:`register` (nested contexts of one model keep its entry until
        the outermost ends)."""
        n = self._count.get(model._address, 0) - 1
        if n > 0:
            self._count[model._address] = n
            return
        self._count.pop(model._address, None)
        self._lib.hd_unregister(model._address)

    def call_passive(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Run the passive callback on ``data`` from Python (a Python callback chaining to
        this one)."""
        self._raw_passive(model._address, data._address)

    # ---- the controller ---------------------------------------------------------------
    def control_begin(self, model, data, offset: np.ndarray, Kc: np.ndarray, act: np.ndarray,
                      Z: np.ndarray, U: np.ndarray, t0: float, period: float,
                      lead: float = 0.0) -> tuple:
        """Arm the control callback for ``len(Z)`` periods of ``period`` [s] from time
        ``t0`` [s]: tau_w = offset[k] - Kc z written to ``data.ctrl[act]`` with
        z = [qpos, qvel + lead qacc] (``lead`` [s], from the second period on), z and tau_w
        recorded in rows k of ``Z`` and ``U`` (C-contiguous float arrays the caller keeps
        alive until :meth:`control_end`). Returns the arrays the library reads."""
        n, nu = U.shape
        keep = (np.ascontiguousarray(offset[:n], dtype=float),
                np.ascontiguousarray(Kc, dtype=float),
                np.ascontiguousarray(act, dtype=np.intc))
        for a in (Z, U):
            if not (a.flags.c_contiguous and a.dtype == np.float64):
                raise ValueError("Z and U must be C-contiguous float64 arrays")
        if keep[0].shape != (n, nu) or keep[1].shape != (nu, model.nq + model.nv) \
                or Z.shape != (n, model.nq + model.nv):
            raise ValueError("control tables of inconsistent shapes")
        rc = self._lib.hd_control_begin(model._address, data._address, n, nu,
                                        keep[2].ctypes.data_as(_IP), keep[0].ctypes.data_as(_DP),
                                        keep[1].ctypes.data_as(_DP), Z.ctypes.data_as(_DP),
                                        U.ctypes.data_as(_DP), float(t0), float(period),
                                        float(lead))
        if rc != 0:
            raise ValueError("native controller refused its tables")
        return keep

    def control_periods(self) -> int:
        """Periods the armed controller has commanded."""
        return int(self._lib.hd_control_periods())

    def control_end(self) -> None:
        self._lib.hd_control_end()


def choice() -> str:
    """``UR5_HD_CALLBACKS`` (default ``auto``), checked."""
    value = os.environ.get("UR5_HD_CALLBACKS", "auto").strip().lower() or "auto"
    if value not in CHOICES:
        raise ConfigError("UR5_HD_CALLBACKS", value, " | ".join(CHOICES), "from the environment")
    return value


def _target_dir() -> Path:
    from ur5_hd.cache import cache_dir

    d = cache_dir() / "native"
    try:
        d.mkdir(parents=True, exist_ok=True)
        probe = d / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return d
    except OSError:
        return Path(tempfile.mkdtemp(prefix="ur5_hd-native-"))


def _build() -> Path:
    """Compile ``hd_callbacks.c`` (or find it compiled); raises OSError with the reason."""
    src = _SOURCE.read_bytes()
    include = Path(mujoco.__file__).parent / "include"
    if not (include / "mujoco" / "mjdata.h").is_file():
        raise OSError(f"the mujoco package has no C headers at {include}")
    cc = os.environ.get("CC") or "cc"
    if shutil.which(cc) is None:
        raise OSError(f"no C compiler '{cc}' on PATH (set CC)")
    tag = hashlib.sha256(src + mujoco.__version__.encode() + sys.platform.encode()
                         + platform.machine().encode() + cc.encode()).hexdigest()[:16]
    ext = ".dylib" if sys.platform == "darwin" else ".so"
    out = _target_dir() / f"hd_callbacks-{tag}{ext}"
    if out.is_file():
        return out
    tmp = out.with_name(f".{out.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    cmd = [cc, "-O2", "-fPIC", "-shared", "-std=c99", f"-I{include}", str(_SOURCE),
           "-o", str(tmp), "-lm"]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.SubprocessError) as exc:
        raise OSError(f"{' '.join(cmd)}: {exc}") from None
    if r.returncode != 0 or not tmp.is_file():
        tmp.unlink(missing_ok=True)
        msg = " ".join((r.stderr or r.stdout).split())[:300]
        raise OSError(f"{cc} failed (exit {r.returncode}): {msg}")
    os.replace(tmp, out)
    return out


_BUILD_LOCK = threading.Lock()
_loaded: tuple[NativeCallbacks | None, str] | None = None


def _load() -> tuple[NativeCallbacks | None, str]:
    """(the library, "") or (None, why it cannot be built), once per process: threads wait
    for the first build, and every caller gets the same library object."""
    global _loaded
    with _BUILD_LOCK:
        if _loaded is None:
            try:
                _loaded = (NativeCallbacks(_build()), "")
            except OSError as exc:
                _loaded = (None, str(exc))
        return _loaded


def _forget() -> None:
    """Forget the loaded library (tests: build again under another environment)."""
    global _loaded
    with _BUILD_LOCK:
        _loaded = None


_noted = False


def owner_of(callback) -> NativeCallbacks | None:
    """The loaded library whose passive callback ``callback`` is (None otherwise)."""
    if callback is None or _loaded is None:
        return None
    lib = _loaded[0]
    return lib if lib is not None and callback is lib.passive else None


def library(required: bool = False) -> NativeCallbacks | None:
    """The compiled callbacks, or None when ``UR5_HD_CALLBACKS`` is ``python`` or (with
    ``auto``) they cannot be built -- then one note on stderr says why. With ``native``, or
    ``required``, a build failure is a :class:`~ur5_hd.errors.SimulationError`."""
    global _noted
    how = choice()
    if how == "python" and not required:
        return None
    lib, why = _load()
    if lib is None:
        if how == "native" or required:
            raise SimulationError(f"the compiled callbacks are not available: {why} "
                                  "(UR5_HD_CALLBACKS=python uses the Python ones)")
        if not _noted:
            sys.stderr.write(f"note: Python callbacks (slower): the compiled ones are not "
                             f"available: {why}\n")
            _noted = True
    return lib
