"""Atomic outputs, files and folders: nothing is ever left half-written or half-replaced.

Files: :func:`atomic_write_bytes` and its text/JSON/npz forms write a hidden temporary file
next to the target and rename it into place.

Folders: every command that writes a folder (``simulate``, ``ik``, ``identify``) fills it
inside :func:`staged_output_dir`: a hidden staging sibling ``.<name>.<random>.tmp/<name>``
that is renamed into place only when everything is written, so an interrupt (Ctrl-C, an
error in a writer) leaves the old folder as it was, or no folder, never a partial one. An
existing folder is swapped out by two renames with SIGINT held back between them, and
deleted after. Every output folder carries the marker file :data:`MARKER`; ``--overwrite``
replaces only such a folder, never one the user made. The ``check_*`` functions run before
any computing, so that a bad ``--out`` fails at once.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ur5_hd.errors import OutputExistsError


def atomic_write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file and an atomic rename."""
    return atomic_write_with(path, lambda fh: fh.write(data))


def atomic_write_with(path: Path, write) -> Path:
    """``write(fh)`` into a temporary file (binary), then rename it to ``path`` atomically
    (the content never exists whole in memory)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; outputs get the usual mode
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: Path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode())


def atomic_write_json(path: Path, obj) -> Path:
    return atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False, default=float) + "\n")


def atomic_savez(path: Path, **arrays) -> Path:
    """np.savez (uncompressed, deterministic) written atomically."""
    return atomic_write_with(path, lambda fh: np.savez(fh, **arrays))


#: Marker file written in every folder ur5-hd creates (run, ik, identify); ``--overwrite``
#: deletes only a folder that carries it.
MARKER = ".ur5-hd-output"


def mark_output_dir(path: Path, kind: str) -> Path:
    """Write the marker file of an ur5-hd output folder of ``kind`` ('run', 'ik',
    'identify') into the existing folder ``path``; returns the marker's path."""
    return atomic_write_text(Path(path) / MARKER,
                             f"kind: {kind}\nThis folder was written by ur5-hd; `--overwrite` "
                             "may delete and rewrite it.\n")


def output_kind(path: Path) -> str | None:
    """The kind recorded in the marker of folder ``path``, or None when ``path`` is not a
    real folder (a symlink is not) carrying an ur5-hd marker."""
    path = Path(path)
    marker = path / MARKER
    if path.is_symlink() or not path.is_dir() or marker.is_symlink() or not marker.is_file():
        return None
    try:
        first = marker.read_text().splitlines()[:1]
    except (OSError, UnicodeDecodeError):
        return None
    return first[0][len("kind:"):].strip() if first and first[0].startswith("kind:") else ""


def is_output_dir(path: Path) -> bool:
    """True when ``path`` is a folder ur5-hd wrote (it carries the marker file)."""
    return output_kind(path) is not None


def _refuse(path: Path) -> OutputExistsError:
    return OutputExistsError(f"'{path}' is not an ur5-hd output folder; refusing to delete it "
                             f"(it has no {MARKER} file): delete it yourself or choose another "
                             "--out")


def ensure_parent(path: Path) -> Path:
    """Create the parent folder of ``path`` and check that it is writable, so that a bad
    ``--out`` fails before any computing. Raises OSError (NotADirectoryError when a component
    is a file, PermissionError) naming the offending path."""
    parent = Path(path).absolute().parent
    existing = parent
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(existing))
    parent.mkdir(parents=True, exist_ok=True)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(parent))
    return parent


def check_output_dir(path: Path, overwrite: bool) -> Path:
    """Check, before computing, that the folder ``path`` can be written: its parent is (made)
    writable, and if ``path`` exists, ``overwrite`` is given and ``path`` is an ur5-hd output
    folder (marker file). Raises OutputExistsError / OSError; returns ``path``."""
    path = Path(path)
    ensure_parent(path)
    if path.exists() or path.is_symlink():
        if not overwrite:
            raise OutputExistsError(f"output folder '{path}' exists; pass --overwrite to replace "
                                    "it or choose another --out")
        if not is_output_dir(path):
            raise _refuse(path)
    return path


def remove_output_dir(path: Path) -> None:
    """Delete the ur5-hd output folder ``path`` (refused unless it carries the marker)."""
    path = Path(path)
    if not is_output_dir(path):
        raise _refuse(path)
    shutil.rmtree(path)


def prepare_output_dir(path: Path, overwrite: bool, kind: str = "output") -> Path:
    """Create a fresh, empty, marked output folder of ``kind`` (staged and renamed into
    place, like every output folder). An existing ``path`` is an error unless ``overwrite``;
    then it is replaced only if it is an ur5-hd output folder."""
    path = check_output_dir(path, overwrite)
    with staged_output_dir(path, kind, overwrite):
        pass
    return path


def make_temp_output_dir(out: Path, kind: str) -> Path:
    """A hidden, marked sibling of ``out`` (usual permissions) to be filled and then moved
    into place with :func:`replace_output_dir`."""
    out = Path(out)
    ensure_parent(out)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    tmp.chmod(0o777 & ~_umask())  # mkdtemp makes 0700
    mark_output_dir(tmp, kind)
    return tmp


class _SignalsHeld:
    """Hold SIGINT/SIGTERM back (delivered on exit) so that a rename pair is not split by
    Ctrl-C; a no-op off the main thread or where signal masks do not exist."""

    SIGNALS = {signal.SIGINT, signal.SIGTERM}

    def __enter__(self):
        try:
            self.old = signal.pthread_sigmask(signal.SIG_BLOCK, self.SIGNALS)
        except (AttributeError, ValueError, OSError):
            self.old = None
        return self

    def __exit__(self, *exc):
        if self.old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, self.old)
        return False


def replace_output_dir(tmp: Path, out: Path, overwrite: bool) -> Path:
    """Rename the folder ``tmp`` to ``out``; an existing ``out`` is replaced only with
    ``overwrite`` and only if it is an ur5-hd output folder. The old folder is first renamed
    into a hidden sibling and deleted once the new one is in place (signals held between the
    two renames): at every moment ``out`` is either the whole old folder or the whole new
    one."""
    out = Path(out)
    if not (out.exists() or out.is_symlink()):
        os.replace(tmp, out)
        return out
    if not overwrite:
        raise OutputExistsError(f"output folder '{out}' exists; pass --overwrite to replace "
                                "it or choose another --out")
    if not is_output_dir(out):
        raise _refuse(out)
    trash = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".old"))
    with _SignalsHeld():
        os.replace(out, trash / out.name)
        try:
            os.replace(tmp, out)
        except BaseException:
            os.replace(trash / out.name, out)  # put the old folder back
            trash.rmdir()
            raise
    shutil.rmtree(trash, ignore_errors=True)
    return out


@contextmanager
def staged_output_dir(out: Path, kind: str, overwrite: bool,
                      keep_except: tuple[str, ...] | None = None):
    """Fill the output folder ``out`` atomically. Yields a marked staging folder with the
    same name as ``out`` (inside a hidden sibling ``.<name>.<random>.tmp``, so files that
    name their folder, like report.md, see the final name); on normal exit it replaces
    ``out`` (:func:`replace_output_dir`); on any exception, KeyboardInterrupt included, the
    stage is deleted and ``out`` is left as it was.

    ``keep_except``: for a folder several commands add to (the identify folder), the files
    of an existing ``out`` other than these are copied into the stage first, so that the
    replacement holds the old files and the new ones (the caller has checked the folder with
    :func:`check_shared_dir`)."""
    out = Path(out)
    ensure_parent(out)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    stage = tmp / out.name
    try:
        if keep_except is not None and is_output_dir(out):
            top = out.resolve()
            shutil.copytree(out, stage, symlinks=True,
                            ignore=lambda d, names: [n for n in names if Path(d).resolve() == top
                                                     and n in keep_except])
        else:
            stage.mkdir()
        stage.chmod(0o777 & ~_umask())
        mark_output_dir(stage, kind)  # --overwrite may replace only marked folders
        yield stage
        replace_output_dir(stage, out, overwrite or keep_except is not None)
        tmp.rmdir()
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def check_shared_dir(path: Path, kind: str, files: tuple[str, ...], overwrite: bool) -> Path:
    """Check, before computing, that ``files`` may be added to the shared folder ``path`` of
    ``kind`` (e.g. the identify folder holding both experiments): it does not exist yet, or it
    is an ur5-hd folder of that kind in which none of ``files`` exists (unless ``overwrite``,
    which replaces only those files). Returns ``path``."""
    path = Path(path)
    ensure_parent(path)
    if path.exists() or path.is_symlink():
        found = output_kind(path)
        if found is None:
            raise OutputExistsError(f"'{path}' is not an ur5-hd output folder; refusing to "
                                    "write into it: choose another --out")
        if found != kind:
            raise OutputExistsError(f"'{path}' is an ur5-hd {found or 'output'} folder, not "
                                    f"an {kind} folder; choose another --out")
        clash = [name for name in files if (path / name).exists()]
        if clash and not overwrite:
            raise OutputExistsError(f"'{path / clash[0]}' exists; pass --overwrite to replace "
                                    f"{', '.join(files)} (the folder's other files are kept) or "
                                    "choose another --out")
    return path


def timestamped(prefix: str) -> Path:
    """Default output folder ``runs/<prefix>-<UTC time stamp>``."""
    import datetime

    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    return Path("runs") / f"{prefix}-{stamp}"
