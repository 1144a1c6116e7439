#!/usr/bin/env bash
# The test suite in a scratch environment of the newest releases pyproject.toml allows (no
# lock), so an upgrade of the lock is a measured step: `make forward-check`.
#
# Prints the releases that differ from requirements.lock, then runs the suite as `make test`
# does. The environment and the cache are temporary and removed at the end; the exit status
# is pytest's.
set -euo pipefail
cd "$(dirname "$0")/.."
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
python3 -m venv "$scratch/venv"
py="$scratch/venv/bin/python"
"$py" -m pip install --quiet --upgrade pip
# the build backend too: the lock pins it (make test builds the package without isolation)
python3 -c "import tomllib; print('\n'.join(tomllib.load(open('pyproject.toml', 'rb'))['build-system']['requires']))" > "$scratch/build.in"
"$py" -m pip install --quiet --upgrade -r "$scratch/build.in"
"$py" -m pip install --quiet --upgrade --upgrade-strategy eager -e '.[test,sweep]'
"$py" -m pip check
echo "newest releases that differ from requirements.lock:"
"$py" - <<'PY'
import re
from importlib import metadata

from packaging.markers import Marker

pins = {}
for line in open("requirements.lock"):
    m = re.match(r"^([A-Za-z0-9_.\-\[\]]+)==([^\s;]+)\s*(?:;\s*(.*))?$", line.strip())
    if m and (m.group(3) is None or Marker(m.group(3)).evaluate()):
        pins[re.sub(r"[-_.]+", "-", m.group(1)).lower()] = m.group(2)
changed = False
for dist in sorted(metadata.distributions(), key=lambda d: d.metadata["Name"].lower()):
    name = re.sub(r"[-_.]+", "-", dist.metadata["Name"]).lower()
    if name in pins and pins[name] != dist.version:
        print(f"  {name}: {pins[name]} -> {dist.version}")
        changed = True
    elif name not in pins and name not in ("ur5-hd", "pip"):
        print(f"  {name}: not in the lock -> {dist.version}")
        changed = True
if not changed:
    print("  none: the lock is at the newest releases")
PY
export UR5_HD_CACHE="$scratch/cache"
MUJOCO_GL=egl "$py" -m pytest -n auto --dist loadfile "$@"
