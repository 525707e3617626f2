"""Imports point one way only: down the layers (and never from monitor into replay)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).parent.parent

# the layer of each part of the project, bottom first; a module may import its own part or a lower layer
RANK = {
    "monitor.constants": 0, "monitor.errors": 0, "monitor.user_files": 0, "monitor.records": 0, "monitor.launch": 0,
    "monitor.lazy": 0,
    "monitor.physics": 1, "monitor.dsp": 2, "monitor.diagnosis": 3, "monitor.pipeline": 4, "monitor.io": 5,
    "monitor.live": 6, "monitor.apps": 7, "replay": 8,
    "monitor": 7.5, "monitor.__main__": 7.5,  # the package's face: the public API, ``python -m monitor``
}
BASE = {"monitor.constants", "monitor.errors", "monitor.user_files", "monitor.records", "monitor.launch",
        "monitor.lazy"}  # one part: the base layer


def part(module: str) -> str:
    """The layer part a module belongs to: its subpackage, a base module, or a top-level package."""
    pieces = module.split(".")
    for n in (2, 1):
        name = ".".join(pieces[:n])
        if name in RANK:
            return name
    raise AssertionError(f"{module} is in no layer")


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path: Path, module: str) -> list[tuple[int, str]]:
    """Every project module ``path`` imports (top level and inside functions), absolute names."""
    is_pkg = path.name == "__init__.py"
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base[: len(base) - node.level + (1 if is_pkg else 0)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            out.append((node.lineno, name))
    return [(line, n) for line, n in out if n.split(".")[0] in ("monitor", "replay")]


def check(path: Path, me: str) -> list[str]:
    """The imports of module ``me`` (file ``path``) that point up or across."""
    bad = []
    mine = part(me)
    for line, target in imports(path, me):
        theirs = part(target)
        same = theirs == mine or (mine in BASE and theirs in BASE)
        if mine.startswith("monitor") and theirs == "replay":
            bad.append(f"{path}:{line}: {me} imports {target} (monitor never imports replay)")
        elif not same and RANK[theirs] >= RANK[mine]:
            bad.append(f"{path}:{line}: {me} (layer {RANK[mine]}) imports {target} (layer {RANK[theirs]})")
    return bad


def violations() -> list[str]:
    paths = sorted([*ROOT.glob("monitor/**/*.py"), *ROOT.glob("replay/**/*.py")])
    return [v for path in paths for v in check(path, module_name(path))]


def test_imports_point_down_the_layers():
    assert violations() == []


def test_the_base_layer_imports_nothing_of_the_project_but_itself():
    for name in ("constants", "errors"):
        path = ROOT / "monitor" / f"{name}.py"
        assert imports(path, f"monitor.{name}") == [], name


def test_the_checker_sees_upward_across_and_function_level_imports(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("from ..pipeline.core import Pipeline\n\ndef g():\n    from monitor.io import feed\n"
                 "    import replay.tune\n")
    bad = check(f, "monitor.diagnosis.m")
    assert len(bad) == 3 and "monitor never imports replay" in bad[2]
    f.write_text("from ..live.daemon import Monitor\n")
    assert len(check(f, "monitor.io.m")) == 1  # a higher layer
    f.write_text("from ..dsp.kalman import Resonator\nfrom .estimator import Estimate\n")
    assert check(f, "monitor.diagnosis.m") == []  # lower, or the same part
