"""Semantic checks of a URDF, run wherever a URDF is loaded (:mod:`bushing_pin.model`), before any work.

A URDF that urdfdom parses can still describe no physical robot; Pinocchio builds a model of it anyway
and the damage shows later (an IK solution far off, a rotation whose rows are not unit, a traceback
halfway through a table). :func:`check_urdf` refuses such a file at once, in one line that names the
file, the joint or link and the value:

* joint limits ordered: ``lower <= upper`` (m or rad), both finite;
* joint axes of unit length within :data:`AXIS_TOLERANCE` (not normalised: parsers disagree on what a
  non-unit axis means - Pinocchio normalises an unaligned axis, urdfdom and pybullet keep it, and a
  prismatic joint's travel would scale with it - so the one file would be different robots in
  different tools; a zero axis has no direction at all);
* masses >= 0 kg (a massless link, e.g. a tool frame, must have a zero inertia); for a mass > 0 the
  inertia (kg m^2) is positive definite and its principal moments satisfy the triangle inequality
  ``I1 + I2 >= I3`` (relative tolerance :data:`INERTIA_TOLERANCE`);
* mesh files present: an absolute path, a ``file://`` URI or a path relative to the URDF's folder
  must exist; a ``package://`` URI must exist when its package is found on ``ROS_PACKAGE_PATH`` or
  ``AMENT_PREFIX_PATH`` (otherwise it is refused when the geometry is built).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from bushing_pin.errors import MalformedFile

#: Allowed deviation of a joint axis's length from 1 (-).
AXIS_TOLERANCE = 1e-6
#: Relative tolerance (of the trace) on the triangle inequality and on a zero inertia (-).
INERTIA_TOLERANCE = 1e-9
_AXIS_JOINTS = ("revolute", "continuous", "prismatic", "planar")
_LIMIT_JOINTS = ("revolute", "prismatic")


def parse_urdf(text: str, source: str) -> ET.Element:
    """The ``<robot>`` element of URDF text.

    Raises:
        MalformedFile: not well-formed XML, or the root is not ``<robot>``.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise MalformedFile(f"URDF {source} is not well-formed XML: {exc}") from None
    if root.tag != "robot":
        raise MalformedFile(f"URDF {source}: the root element is <{_short(root.tag)}>, need <robot>")
    return root


def check_urdf(root: ET.Element, source: str, folder: Path | None = None, *, bodies: bool = True) -> ET.Element:
    """Refuse a URDF that describes no physical robot (see the module docstring).

    Args:
        root: the ``<robot>`` element (:func:`parse_urdf`).
        source: the file (for messages).
        folder: the URDF's folder, against which relative mesh paths resolve (default: the working folder).
        bodies: also check masses, inertias and meshes. ``False`` for a kinematics-only load of any robot
            (the calibration's :func:`~bushing_pin.model.load_model`), which uses neither: real robots'
            files often break them (example-robot-data's TIAGo has an indefinite antenna inertia).

    Returns:
        ``root``, checked.

    Raises:
        MalformedFile: the first violation, naming the file, the joint or link and the value.
    """
    for joint in root.findall("joint"):
        _check_joint(joint, source)
    for link in root.findall("link") if bodies else ():
        inertial = link.find("inertial")
        if inertial is not None:
            _check_inertial(inertial, f"URDF {source}: link {_name(link)}")
        for mesh in link.findall("./*/geometry/mesh"):
            _check_mesh(mesh, f"{source}: link {_name(link)}", folder)
    return root


def native_message(exc: BaseException) -> str:
    """The message of a Pinocchio/coal exception without its source-location lines (one line)."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    useful = [ln for ln in lines if not ln.startswith(("From file:", "in function:", "at line:"))]
    text = (useful or lines or [type(exc).__name__])[0]
    return text[len("message: ") :] if text.startswith("message: ") else text


def _check_joint(joint: ET.Element, source: str) -> None:
    kind = joint.get("type", "")
    where = f"URDF {source}: joint {_name(joint)}"
    if kind in _AXIS_JOINTS:
        axis_el = joint.find("axis")
        raw = "1 0 0" if axis_el is None else axis_el.get("xyz", "1 0 0")
        axis = _vector(raw, 3, f"{where} axis")
        norm = float(np.linalg.norm(axis))
        if norm == 0.0:
            raise MalformedFile(f"{where}: axis ({_xyz(axis)}) is zero; need a unit vector")
        if abs(norm - 1.0) > AXIS_TOLERANCE:
            raise MalformedFile(
                f"{where}: axis ({_xyz(axis)}) has length {norm:.9g}; need a unit vector (length 1 within "
                f"{AXIS_TOLERANCE:g})"
            )
    limit = joint.find("limit")
    if kind in _LIMIT_JOINTS and limit is not None:
        unit = "rad" if kind == "revolute" else "m"
        lower = attribute_number(limit, "lower", f"{where} limit", 0.0)
        upper = attribute_number(limit, "upper", f"{where} limit", 0.0)
        if lower > upper:
            raise MalformedFile(
                f"{where}: lower limit {lower:.6g} {unit} > upper limit {upper:.6g} {unit}; need lower <= upper"
            )


def _check_inertial(inertial: ET.Element, where: str) -> None:
    mass_el = inertial.find("mass")
    mass = 0.0 if mass_el is None else attribute_number(mass_el, "value", f"{where} mass", None)
    if mass < 0.0:
        raise MalformedFile(f"{where}: mass {mass:.6g} kg is negative; need a mass >= 0 kg")
    el = inertial.find("inertia")
    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    v = {n: 0.0 if el is None else attribute_number(el, n, f"{where} inertia", 0.0) for n in names}
    inertia = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])
    scale = float(np.abs(inertia).max())
    if mass == 0.0:
        if scale > 0.0:
            raise MalformedFile(
                f"{where}: mass 0 kg with a non-zero inertia (up to {scale:.6g} kg m^2); need both zero"
            )
        return
    moments = np.linalg.eigvalsh(inertia)  # ascending
    if moments[0] <= INERTIA_TOLERANCE * scale:
        raise MalformedFile(
            f"{where}: inertia is not positive definite (principal moments {_xyz(moments)} kg m^2); need all > 0 kg m^2"
        )
    if moments[0] + moments[1] < moments[2] - INERTIA_TOLERANCE * float(moments.sum()):
        raise MalformedFile(
            f"{where}: principal moments {_xyz(moments)} kg m^2 break the triangle inequality "
            f"({moments[0]:.6g} + {moments[1]:.6g} < {moments[2]:.6g}); need I1 + I2 >= I3"
        )


def _check_mesh(mesh: ET.Element, source: str, folder: Path | None) -> None:
    name = mesh.get("filename")
    where = f"URDF {source}: mesh"
    if not name:
        raise MalformedFile(f"{where} without a filename")
    if name.startswith("package://"):
        package, _, rest = name[len("package://") :].partition("/")
        roots = [Path(p) / package for p in _package_paths() if (Path(p) / package).is_dir()]
        if roots and not any((r / rest).is_file() for r in roots):
            raise MalformedFile(f"{where} {_quote(name)} does not exist in {roots[0]}")
        return
    path = Path(name[len("file://") :] if name.startswith("file://") else name)
    if not path.is_absolute():
        path = (folder or Path.cwd()) / path
    if not path.is_file():
        raise MalformedFile(f"{where} {_quote(name)} does not exist ({path})")


def _package_paths() -> list[str]:
    """Folders that hold ROS packages: ``ROS_PACKAGE_PATH`` and ``AMENT_PREFIX_PATH``'s ``share``."""
    out = [p for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    out += [str(Path(p) / "share") for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return out


def attribute_number(el: ET.Element, attr: str, where: str, default: float | None = None) -> float:
    """The finite number in attribute ``attr`` of ``el`` (``default`` when absent; none: a refusal naming ``where``)."""
    raw = el.get(attr)
    if raw is None:
        if default is None:
            raise MalformedFile(f"{where}: attribute {attr!r} is missing")
        return default
    try:
        value = float(raw)
    except ValueError:
        raise MalformedFile(f"{where}: {attr} = {_quote(raw)} is not a number") from None
    if not math.isfinite(value):
        raise MalformedFile(f"{where}: {attr} = {_quote(raw)} is not a finite number")
    return value


def _vector(raw: str, n: int, where: str) -> np.ndarray:
    try:
        values = [float(x) for x in raw.split()]
    except ValueError:
        values = []
    if len(values) != n or not all(math.isfinite(x) for x in values):
        raise MalformedFile(f"{where} = {_quote(raw)} is not {n} finite numbers")
    return np.array(values)


def _name(el: ET.Element) -> str:
    return _quote(el.get("name", ""))


def _xyz(v: np.ndarray) -> str:
    return ", ".join(f"{x:.6g}" for x in v)


def _short(tag: str) -> str:
    return tag.rpartition("}")[2][:20]


def _quote(text: str) -> str:
    """``text`` quoted, at most 40 characters of it."""
    return repr(text if len(text) <= 40 else text[:40] + "...")
