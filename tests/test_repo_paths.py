"""Nothing in the repository points outside it: a clone elsewhere has everything it names.

Every file git tracks is read as text; a relative path that climbs out of its directory
(``../x``) must land inside the repository, and no file names the sibling folders a
checkout sits beside (``shared/``) or an absolute path under the checkout's parent. The
references the configs and the code cite are docs/references.md."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: a path of one or more ``..`` steps and what follows them
CLIMB = re.compile(r"(?<![\w.])((?:\.\./)+[\w.\-/]*)")
#: the workplace's sibling folder of shared material, named in any form
SIBLING = re.compile(r"(?<![\w-])shared/(?:reference|seed)\b|\.\./shared\b")


def tracked() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                             check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    files = [ROOT / f for f in out.decode().split("\0") if f]
    return [f for f in files if f.is_file() and f.name != "requirements.lock"]


def _text(path: Path) -> str | None:
    data = path.read_bytes()
    if b"\0" in data[:4096]:
        return None
    return data.decode("utf-8", errors="replace")


def test_no_path_points_outside_the_repository():
    bad = []
    parent = str(ROOT.parent).rstrip("/") + "/"
    for f in tracked():
        text = _text(f)
        if text is None:
            continue
        rel = f.relative_to(ROOT)
        for n, line in enumerate(text.splitlines(), 1):
            for m in CLIMB.finditer(line):
                target = (f.parent / m.group(1)).resolve()
                if ROOT not in (target, *target.parents):
                    bad.append(f"{rel}:{n}: '{m.group(1)}' leaves the repository")
            if SIBLING.search(line):
                bad.append(f"{rel}:{n}: names the shared folder beside the checkout")
            if parent != "/" and parent in line and str(ROOT) not in line:
                bad.append(f"{rel}:{n}: an absolute path beside the checkout ({parent})")
    assert not bad, "\n".join(bad)


def test_the_checker_sees_what_it_must(tmp_path):
    """The patterns catch each kind on a constructed line (the test above cannot pass by
    matching nothing)."""
    up, sib = "../" * 2, "shar" + "ed"         # (spelt in parts: this file is scanned too)
    line = f"see {up}{sib}/seed/x.txt and {sib}/reference/ur5_cb3.md"
    assert [m.group(1) for m in CLIMB.finditer(line)] == [f"{up}{sib}/seed/x.txt"]
    assert SIBLING.search(f"({sib}/reference/harmonic_drive_hfus.md)")
    assert SIBLING.search(f"in `../{sib}/seed/`")
    assert not SIBLING.search("the shared folder of a sweep's cache; check_shared_dir")
    inside = (ROOT / "configs" / "sweeps" / "../default.yaml").resolve()
    assert ROOT in inside.parents
