"""Architecture rules the code must keep: checked on the source, so a regression fails CI."""

from __future__ import annotations

import re

from tests.conftest import REPO

SRC = REPO / "src" / "bushing_pin"
KINEMATICS_CALLS = re.compile(
    r"\bpin\.(forwardKinematics|framesForwardKinematics|computeJointJacobians|computeFrameJacobian|"
    r"updateFramePlacement|getFrameJacobian)\b"
)


def test_pinocchio_kinematics_only_in_kinematics_py():
    """One FK API: every other module goes through Manipulator / Kinematics (or the batched POE kernel)."""
    offenders = [
        f"{p.relative_to(REPO)}:{n}"
        for p in SRC.rglob("*.py")
        if p != SRC / "kinematics.py"
        for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
        if KINEMATICS_CALLS.search(line)
    ]
    assert offenders == [], offenders


def test_nothing_writes_the_arms_shared_data():
    """No module outside model.py hands ``arm.data`` to Pinocchio."""
    pattern = re.compile(r"\barm\.data\b(?!.*not written)")
    offenders = [
        f"{p.relative_to(REPO)}:{n}"
        for p in SRC.rglob("*.py")
        if p.name != "model.py"
        for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
        if pattern.search(line) and not line.lstrip().startswith(('"', "#"))
    ]
    assert offenders == [], offenders


def test_no_issue_numbers_in_the_source():
    """Comments and docstrings describe the code; its history lives in the CHANGELOG and git."""
    tag = re.compile(r"\b[Ii]ssues? \d+")
    hits = [
        f"{p.relative_to(SRC)}:{i}"
        for p in sorted(SRC.rglob("*.py"))
        for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
        if tag.search(line)
    ]
    assert hits == [], hits


# ------------------------------------------------------------------ the layer contract (docs/architecture.md)

#: Layers, lowest first: a unit may import units of lower layers only (lazy and TYPE_CHECKING imports too).
#: A unit is a top-level module, a sub-package, or a sub-package of ``calibration``.
CORE = (
    "errors units spatial decisions blas linalg order_statistics verdict magnitude io plotting processes fastpath "
    "jit linalg_jit joint_names "
    "equipment_spec dimensions urdf_checks equipment urdf_read description kinematics model poe_batch poe "
    "kinematics_summary example_robots"
).split()
LAYERS: tuple[tuple[str, ...], ...] = (
    ("core",),
    ("ik",),
    ("scene",),
    ("world",),
    ("scan", "load", "calibration.identification"),
    ("statics", "calibration.files"),
    ("calibration.hand_eye", "calibration.landing"),
    ("calibration",),
    ("workflow",),
    ("budget", "viz"),
    ("commission",),
    ("pipeline",),
    ("cli",),
    ("__main__",),
)
#: Upward imports that are allowed, each function-local and documented in docs/architecture.md.
ALLOWED_UPWARD = {
    ("workflow.replacement", "commission"),  # the simulated replacement reads the files a world writes
}


def _unit(module: str) -> str:
    parts = module.split(".")[1:]
    if not parts:
        return "bushing_pin"
    if parts[0] in CORE:
        return "core"
    if parts[0] == "calibration" and len(parts) > 1 and (SRC / "calibration" / parts[1]).is_dir():
        return f"calibration.{parts[1]}"
    return parts[0]


def _module_name(path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
    return ".".join(parts)


def _imports(path):
    """``(imported module, names, line)`` of every ``bushing_pin`` import of ``path`` (absolute or relative)."""
    import ast

    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] == "bushing_pin":
                yield target, [a.name for a in node.names], node.lineno
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "bushing_pin":
                    yield alias.name, [], node.lineno


def _edges():
    """``(importing module, its unit, imported unit, line)`` for every import between two units."""
    for path in sorted(SRC.rglob("*.py")):
        module = _module_name(path)
        for target, names, line in _imports(path):
            targets = [target]
            if target == "bushing_pin":  # ``from bushing_pin import verdict``: the module named
                targets = [f"bushing_pin.{n}" for n in names if (SRC / f"{n}.py").is_file() or (SRC / n).is_dir()]
            for t in targets:
                if _unit(t) != _unit(module):
                    yield module, _unit(module), _unit(t), line


def test_layer_contract():
    """Every import points down the layers of docs/architecture.md (or is a documented exception)."""
    layer = {unit: k for k, units in enumerate(LAYERS) for unit in units}
    offenders = []
    for module, unit, target, line in _edges():
        if unit == "bushing_pin" or target == "bushing_pin":
            continue  # the root package only re-exports lazily (PEP 562) and holds __version__
        assert unit in layer and target in layer, f"{module}: unit {unit} or {target} has no layer"
        short = module.removeprefix("bushing_pin.")
        if layer[target] >= layer[unit] and (short, target) not in ALLOWED_UPWARD:
            offenders.append(f"{short}:{line} -> {target}")
    assert offenders == [], offenders


def test_layer_table_in_the_architecture_page():
    """docs/architecture.md states the same layers as :data:`LAYERS`."""
    text = (REPO / "docs" / "architecture.md").read_text(encoding="utf-8")
    for units in LAYERS[1:]:
        row = ", ".join(f"`{u}`" for u in units)
        assert row in text, f"docs/architecture.md has no layer row {row}"
    for module, target in ALLOWED_UPWARD:
        assert f"`{module}` -> `{target}`" in text


def test_outside_imports_into_calibration_go_through_its_packages():
    """Modules outside ``calibration`` import ``bushing_pin.calibration`` or its sub-packages, never a module."""
    offenders = []
    for path in sorted(SRC.rglob("*.py")):
        module = _module_name(path)
        if module.startswith("bushing_pin.calibration"):
            continue
        for target, _, line in _imports(path):
            if target.startswith("bushing_pin.calibration") and len(target.split(".")) > 3:
                offenders.append(f"{module}:{line} -> {target}")
    assert offenders == [], offenders


#: Names defined in several modules on purpose: the command modules' protocol (``register``, ``run``).
PROTOCOL_NAMES = {"register", "run"}


def test_public_names_are_unique_across_modules():
    """One name per concept: a public top-level class or function is defined in one module only."""
    import ast
    from collections import defaultdict

    where: dict[str, set[str]] = defaultdict(set)
    for path in sorted(SRC.rglob("*.py")):
        if path.name == "__init__.py":
            continue
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and not node.name.startswith("_"):
                where[node.name].add(_module_name(path))
    duplicates = {n: sorted(m) for n, m in where.items() if len(m) > 1 and n not in PROTOCOL_NAMES}
    assert duplicates == {}, duplicates
