"""The layer rules of docs/design.md, checked on the source: core/ at the bottom, arrows pointing down only.

Every import counts, a lazy one inside a function too: a layer that reaches
up "only when needed" still cannot be used without the layer above.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROJECT = ("core", "drivers", "vision", "behaviours", "fakes", "network", "robot", "bench")

# what each package may import of the project (besides itself); robot/ and bench/ assemble everything
ALLOWED = {
    "core": set(),
    "vision": {"core"},
    "behaviours": {"core", "vision"},  # vision's Percept is what a behaviour consumes
    "drivers": {"core"},
    "fakes": {"core", "drivers"},  # value types, transports, ptys: never a driver's codec (below)
    # seed 004's camera agents, beside robot/: the marker detector, the navigate behaviour, and in
    # simulation the building; never robot/ (which starts them) nor a driver
    "network": {"core", "vision", "behaviours", "fakes"},
}


def project_imports(source: str) -> list[tuple[int, str]]:
    """(line, dotted module) for every absolute import of a project package, anywhere in the file."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        else:
            continue
        found += [(node.lineno, n) for n in names if n.split(".")[0] in PROJECT]
    return found


def violations(package: str, root: Path = ROOT) -> list[str]:
    """Each import in `package` that breaks its rule, as 'file:line: module'."""
    bad = []
    for f in sorted((root / package).rglob("*.py")):
        for line, mod in project_imports(f.read_text(encoding="utf-8")):
            top = mod.split(".")[0]
            codec = package == "fakes" and mod.startswith("drivers.") and ".codec" in mod
            if (top != package and top not in ALLOWED[package]) or codec:
                bad.append(f"{f.relative_to(root)}:{line}: {mod}")
    return bad


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_package_imports_only_the_layers_below_it(package: str) -> None:
    assert violations(package) == []


def test_core_is_the_bottom_and_drivers_keeps_no_copies_of_it() -> None:
    assert ALLOWED["core"] == set()
    moved = ("schema", "errors", "clock", "types", "yaml12")
    assert [m for m in moved if (ROOT / "drivers" / f"{m}.py").exists()] == []
    assert all((ROOT / "core" / f"{m}.py").exists() for m in moved)


def test_the_check_sees_a_lazy_upward_import_and_a_fake_using_a_codec(tmp_path: Path) -> None:
    (tmp_path / "core").mkdir()
    (tmp_path / "core" / "x.py").write_text("def f():\n    from drivers.transport import open_port\n")
    (tmp_path / "fakes").mkdir()
    (tmp_path / "fakes" / "y.py").write_text("from drivers.p2os import codec\nfrom core.clock import SimClock\n")
    (tmp_path / "vision").mkdir()
    (tmp_path / "vision" / "z.py").write_text("import robot.config\nfrom core.types import Intrinsics\n")
    assert violations("core", tmp_path) == ["core/x.py:2: drivers.transport", "core/x.py:2: drivers.transport.open_port"]
    assert violations("fakes", tmp_path) == ["fakes/y.py:1: drivers.p2os.codec"]
    assert violations("vision", tmp_path) == ["vision/z.py:1: robot.config"]


def test_vision_and_the_drivers_share_one_camera_model() -> None:
    from core.types import Intrinsics
    from vision import geometry

    cam = Intrinsics.from_fov(160, 120, 1.0)
    assert geometry.bearing_elevation(cam.cx, cam.cy, cam) == (0.0, 0.0)
    assert not (ROOT / "vision" / "types.py").read_text().count("class CameraModel")
