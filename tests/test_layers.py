"""The package's imports point down its layers (:data:`ur5_hd.layers.LAYERS`): every import
of every module, at module level and inside functions, read with ``ast``."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import ur5_hd
from ur5_hd.layers import LAYERS, ROOT, group_of

PACKAGE_DIR = Path(ur5_hd.__file__).parent


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def package_modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE_DIR.rglob("*.py"))}


def imported(source: str, module: str, is_package: bool, known) -> list[tuple[int, str]]:
    """(line, module) of every import in ``source`` of the module ``module`` that names a
    module of the package: ``from a import b`` names ``a.b`` when that is a module
    (``known(name)``), else ``a``; relative imports are resolved against ``module``."""
    here = module if is_package else module.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")[:len(here.split(".")) - (node.level - 1)]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module
            for a in node.names:
                if base == ROOT and a.name.startswith("__"):
                    continue                      # __version__: package metadata, no code
                sub = f"{base}.{a.name}"
                out.append((node.lineno, sub if known(sub) else base))
    return [(line, name) for line, name in out if name == ROOT or name.startswith(ROOT + ".")]


def upward(module: str, targets) -> list[str]:
    """The imports of ``module`` (``(line, target)`` pairs) that leave its group for a peer
    or a layer above."""
    src = group_of(module)
    bad = []
    for line, target in targets:
        dst = group_of(target)
        if dst is None or dst == src or dst[0] < src[0]:
            continue
        bad.append(f"{module}:{line} imports {target} (layer {dst[0]} {LAYERS[dst[0]][dst[1]]}"
                   f" from layer {src[0]} {LAYERS[src[0]][src[1]]})")
    return bad


def test_every_module_has_a_layer():
    missing = [m for m in package_modules() if group_of(m) is None]
    assert not missing, f"modules in no layer of ur5_hd/layers.py: {missing}"


def test_no_module_imports_from_a_peer_or_a_layer_above():
    modules = package_modules()
    bad = []
    for name, path in modules.items():
        bad += upward(name, imported(path.read_text(), name, path.name == "__init__.py",
                                     modules.__contains__))
    assert not bad, "imports against the layers:\n" + "\n".join(bad)


@pytest.mark.parametrize("module, source, target", [
    ("ur5_hd.analysis.frequency", "def f():\n    from ur5_hd.pipeline import inputs\n",
     "ur5_hd.pipeline"),
    ("ur5_hd.control.design", "from ur5_hd import identification\n",
     "ur5_hd.identification"),
    ("ur5_hd.config.robot", "def g():\n    from .scenario import is_scenario\n",
     "ur5_hd.config.scenario"),
    ("ur5_hd.config", "import ur5_hd.sweep.spec\n", "ur5_hd.sweep.spec"),
])
def test_the_walk_sees_local_relative_and_package_imports(module, source, target):
    """Each kind of import, placed against the layers in a module, is reported."""
    known = package_modules().__contains__
    targets = imported(source, module, module == "ur5_hd.config", known)
    assert [t for _, t in targets] == [target]
    assert len(upward(module, targets)) == 1


def test_downward_and_own_group_imports_pass():
    known = package_modules().__contains__
    for module, source in [("ur5_hd.pipeline", "from ur5_hd.simulation import simulate\n"),
                           ("ur5_hd.control.design", "from . import lqr\n"),
                           ("ur5_hd.commands.simulate", "from ur5_hd.pipeline import run_folder\n")]:
        assert upward(module, imported(source, module, False, known)) == []
