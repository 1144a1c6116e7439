"""The reference run of tests/fixtures/metrics_report_default.json and its comparison.

The fixture is the metrics.json of ``ur5-hd simulate --no-plots`` of the report's model
(``robot.fidelity=seed``, the controller's gravity from the model), and records the engine that made it (``engine``: versions and force implementation). A
run on the same engine must reproduce it bit for bit; on another engine (a MuJoCo, NumPy or
SciPy release, another Python) the same sums in another order move it by round-off, so the
comparison is to :data:`ROUND_OFF` relative and says so.

Re-record the fixture (after an intended change of the computation or an engine upgrade)::

    UR5_HD_CACHE=$(mktemp -d) .venv/bin/python tests/reference_run.py
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
from pathlib import Path

FIXTURE = Path(__file__).parent / "fixtures" / "metrics_report_default.json"

#: the reference scenario: the report's gear, MuJoCo's exact gravity in the controller
OVERRIDES = ("robot.fidelity=seed", "identification.gravity_source=model")
#: environment of the reference run (none needed: the forces are the model's plugin)
ENV: dict[str, str] = {}
#: relative bound of a comparison across engines: round-off of a 5 s closed loop (its
#: differences between MuJoCo releases are about 1e-13)
ROUND_OFF = 1e-9


def argv(out: Path, overrides=OVERRIDES) -> list[str]:
    """``ur5-hd`` arguments of the reference run (or of its scenario with other
    ``overrides``) into ``out``."""
    a = ["simulate", "--no-plots", "--quiet", "--out", str(out)]
    for s in overrides:
        a += ["--set", s]
    return a


def _differences(got, ref, path: str, rel: float) -> list[str]:
    if isinstance(ref, dict) and isinstance(got, dict):
        if got.keys() != ref.keys():
            return [f"{path}: keys {sorted(got)} != {sorted(ref)}"]
        return [d for k in ref for d in _differences(got[k], ref[k], f"{path}.{k}", rel)]
    if isinstance(ref, list) and isinstance(got, list):
        if len(got) != len(ref):
            return [f"{path}: length {len(got)} != {len(ref)}"]
        return [d for i, (g, r) in enumerate(zip(got, ref))
                for d in _differences(g, r, f"{path}[{i}]", rel)]
    if (isinstance(ref, float) and isinstance(got, (int, float))
            and not isinstance(got, bool) and rel > 0):
        if math.isclose(got, ref, rel_tol=rel, abs_tol=1e-300) or (got != got and ref != ref):
            return []
        return [f"{path}: {got!r} != {ref!r} (relative {abs(got - ref) / abs(ref):.2g})"]
    return [] if got == ref else [f"{path}: {got!r} != {ref!r}"]


def same_engine(got: dict, ref: dict) -> bool:
    """Whether two metrics records were made by the same engine."""
    return "engine" in ref and got.get("engine") == ref["engine"]


def _section(m: dict, dotted: str):
    for k in dotted.split("."):
        m = m[k]
    return m


def assert_reproduces(got: dict, ref: dict, sections) -> None:
    """``got[s] == ref[s]`` for each section of two metrics records (``a.b`` for a nested
    one): bit for bit on the fixture's engine, else to :data:`ROUND_OFF` relative (the
    message says which and why)."""
    exact = same_engine(got, ref)
    rel = 0.0 if exact else ROUND_OFF
    how = ("bit for bit (same engine)" if exact else
           f"to {ROUND_OFF:g} relative: the fixture's engine {ref.get('engine', 'unrecorded')} "
           f"is not this one, {got.get('engine')}")
    diffs = [d for s in sections
             for d in _differences(_section(got, s), _section(ref, s), s, rel)]
    assert not diffs, f"the reference run differs from the fixture, compared {how}:\n  " + \
        "\n  ".join(diffs[:12])


def main() -> int:
    """Run the reference scenario on its force implementation and write the fixture."""
    os.environ.update(ENV)
    from ur5_hd.cli import main as cli

    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "reference"
        code = cli(argv(out))
        if code:
            return code
        m = json.loads((out / "metrics.json").read_text())
    FIXTURE.write_text(json.dumps(m, indent=2) + "\n")
    print(f"wrote {FIXTURE} (engine {m['engine']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
