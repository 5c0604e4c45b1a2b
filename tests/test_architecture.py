"""Architecture rules the code must keep: checked on the source, so a regression fails CI."""

from __future__ import annotations

import re

from tests.conftest import REPO

SRC = REPO / "src" / "bushing_pin"
KINEMATICS_CALLS = re.compile(
    r"\bpin\.(forwardKinematics|framesForwardKinematics|computeJointJacobians|computeFrameJacobian|"
    r"updateFramePlacement|getFrameJacobian)\b"
)


def test_pinocchio_kinematics_only_in_model_py():
    """One FK API: every other module goes through Manipulator / Kinematics (or the batched POE kernel)."""
    offenders = [
        f"{p.relative_to(REPO)}:{n}"
        for p in SRC.rglob("*.py")
        if p.name != "model.py"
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
