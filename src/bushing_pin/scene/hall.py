"""The valve hall as data: bushing, outlet device, wall, transformer tank, floor, transfer trolley.

The scene is read from YAML (``default_scene.yaml`` next to this module holds
the defaults: the paper's Table 1 bushing and mass; the hall layout is a
documented choice since the paper shows it only in figures). All coordinates
are in the robot's ``base_link`` frame, metres; colours are RGBA in [0, 1].

:func:`load_scene` validates every key and reports problems as
:class:`~bushing_pin.errors.MalformedFile` naming the key path and the YAML
line. :meth:`Scene.obstacles` turns the scene into primitive shapes
(:class:`Box`, :class:`Cylinder`, :class:`Sphere`) that the collision checker
(coal) and the viewer (meshcat) both consume, so both see the same geometry.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from bushing_pin.errors import BushingPinError, InvalidParameter, MalformedFile
from bushing_pin.scene.bushing import Bushing

DEFAULT_SCENE_PATH = Path(__file__).with_name("default_scene.yaml")
#: Floor sentinel meaning "the URDF's ``ground`` frame".
GROUND = "ground"


@dataclass(frozen=True)
class Box:
    """Axis-aligned box obstacle. ``center`` (3,) and ``size`` (3,) in metres, base frame."""

    name: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    color: tuple[float, float, float, float]
    rotation: tuple[tuple[float, ...], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


@dataclass(frozen=True)
class Cylinder:
    """Cylinder obstacle: ``center`` (3,) of its middle, unit ``axis`` (3,), radius and length (m)."""

    name: str
    center: tuple[float, float, float]
    axis: tuple[float, float, float]
    radius: float
    length: float
    color: tuple[float, float, float, float]


@dataclass(frozen=True)
class Sphere:
    """Sphere obstacle (the bushing's equalising cap): ``center`` (3,), radius (m)."""

    name: str
    center: tuple[float, float, float]
    radius: float
    color: tuple[float, float, float, float]


Shape = Box | Cylinder | Sphere


@dataclass(frozen=True)
class OutletDevice:
    """Turret on the transformer around the bushing's oil side, coaxial with the bushing."""

    length: float = 1.6
    radius: float = 0.45
    color: tuple[float, float, float, float] = (0.30, 0.42, 0.36, 1.0)


@dataclass(frozen=True)
class Wall:
    """Valve-hall wall, a slab with normal +y and a square opening around the outlet device."""

    y: float = 4.05
    thickness: float = 0.3
    x_range: tuple[float, float] = (-3.0, 5.0)
    height: float = 7.0
    hole_half_size: float = 0.65
    color: tuple[float, float, float, float] = (0.86, 0.84, 0.78, 1.0)


@dataclass(frozen=True)
class Transformer:
    """Converter-transformer tank (axis-aligned box beyond the wall)."""

    center: tuple[float, float, float] = (1.0, 6.6, 1.75)
    size: tuple[float, float, float] = (4.0, 2.8, 5.2)
    color: tuple[float, float, float, float] = (0.32, 0.46, 0.40, 1.0)


@dataclass(frozen=True)
class Floor:
    """Floor slab; ``z`` is its top (m) or ``None`` for the URDF's ``ground`` frame."""

    z: float | None = None
    thickness: float = 0.2
    x_range: tuple[float, float] = (-6.0, 8.0)
    y_range: tuple[float, float] = (-6.0, 9.0)
    color: tuple[float, float, float, float] = (0.55, 0.55, 0.55, 1.0)


@dataclass(frozen=True)
class Trolley:
    """Transfer trolley on the floor, long axis along x: body box plus two cradles (blocks) on top."""

    center: tuple[float, float] = (3.75, 0.2)
    size: tuple[float, float, float] = (2.6, 1.1, 1.40)
    cradle_height: float = 0.25
    color: tuple[float, float, float, float] = (0.15, 0.55, 0.25, 1.0)


@dataclass(frozen=True)
class Scene:
    """The whole valve-hall scene (base frame, metres).

    Attributes:
        bushing: the bushing in place (the "true" one the scan measures).
        bushing_color: RGBA of the bushing (a colour no robot link uses).
        outlet_device, wall, transformer, floor, trolley: the surroundings.
        source: file the scene came from (for messages).
    """

    bushing: Bushing = field(default_factory=Bushing)
    bushing_color: tuple[float, float, float, float] = (0.55, 0.36, 0.24, 1.0)
    outlet_device: OutletDevice = field(default_factory=OutletDevice)
    wall: Wall = field(default_factory=Wall)
    transformer: Transformer = field(default_factory=Transformer)
    floor: Floor = field(default_factory=Floor)
    trolley: Trolley = field(default_factory=Trolley)
    source: str = "<defaults>"

    def floor_z(self, ground_z: float = -0.85) -> float:
        """Floor top height (m): the explicit value or ``ground_z`` (the URDF ground frame)."""
        return float(self.floor.z) if self.floor.z is not None else float(ground_z)

    def with_bushing(self, bushing: Bushing) -> Scene:
        """The same hall with another bushing (e.g. the fitted one)."""
        return Scene(bushing, self.bushing_color, self.outlet_device, self.wall, self.transformer,
                     self.floor, self.trolley, self.source)

    # ----------------------------------------------------------- shapes
    def bushing_shapes(self, bushing: Bushing | None = None, prefix: str = "bushing") -> tuple[Shape, ...]:
        """The bushing as shapes: air-side porcelain, oil-side part, equalising cap (base frame)."""
        b = bushing or self.bushing
        c = self.bushing_color
        air_mid = b.at(0.5 * (b.s_tip + b.s_flange))
        oil_mid = b.at(b.s_flange + 0.5 * b.insertion_depth)
        return (
            Cylinder(f"{prefix}_porcelain", _t(air_mid), _t(b.direction), b.radius, b.length, c),
            Cylinder(f"{prefix}_oil_side", _t(oil_mid), _t(b.direction), 0.8 * b.radius, b.insertion_depth, c),
            Sphere(f"{prefix}_cap", _t(b.tip), b.cap_radius, c),
        )

    def hall_shapes(self, ground_z: float = -0.85) -> tuple[Shape, ...]:
        """Everything but the bushing: outlet device, wall (4 slabs), tank, floor, trolley."""
        b, od, w = self.bushing, self.outlet_device, self.wall
        out: list[Shape] = [
            Cylinder("outlet_device", _t(b.at(b.s_flange + 0.5 * od.length)), _t(b.direction), od.radius, od.length,
                     od.color),
        ]
        fz = self.floor_z(ground_z)
        # wall opening centred where the axis crosses the wall's middle plane
        ymid = w.y + 0.5 * w.thickness
        if abs(b.direction[1]) < 1e-6:
            raise InvalidParameter("the bushing axis is parallel to the wall (direction y = 0); it cannot pass it")
        s_cross = (ymid - b.point[1]) / b.direction[1]
        cx, _, cz = b.at(s_cross)
        h = w.hole_half_size
        x0, x1 = w.x_range
        z_top = fz + w.height
        if not (x0 < cx - h and cx + h < x1 and fz < cz - h and cz + h < z_top):
            raise InvalidParameter(f"the wall opening around ({cx:.3f}, {cz:.3f}) m (half size {h} m) does not fit "
                                   f"in the wall x {w.x_range} m, z [{fz}, {z_top}] m")
        slabs = {
            "wall_left": (x0, cx - h, fz, z_top),
            "wall_right": (cx + h, x1, fz, z_top),
            "wall_below": (cx - h, cx + h, fz, cz - h),
            "wall_above": (cx - h, cx + h, cz + h, z_top),
        }
        for name, (xa, xb, za, zb) in slabs.items():
            out.append(Box(name, (0.5 * (xa + xb), ymid, 0.5 * (za + zb)), (xb - xa, w.thickness, zb - za), w.color))
        t = self.transformer
        out.append(Box("transformer_tank", t.center, t.size, t.color))
        f = self.floor
        out.append(Box("floor", (0.5 * sum(f.x_range), 0.5 * sum(f.y_range), fz - 0.5 * f.thickness),
                       (f.x_range[1] - f.x_range[0], f.y_range[1] - f.y_range[0], f.thickness), f.color))
        tr = self.trolley
        out.append(Box("trolley_body", (tr.center[0], tr.center[1], fz + 0.5 * tr.size[2]), tr.size, tr.color))
        for k, frac in (("front", 0.3), ("rear", -0.3)):
            out.append(Box(f"trolley_cradle_{k}", (tr.center[0] + frac * tr.size[0], tr.center[1],
                                                   fz + tr.size[2] + 0.5 * tr.cradle_height),
                           (0.25, 0.8 * tr.size[1], tr.cradle_height), tr.color))
        return tuple(out)

    @property
    def trolley_top(self) -> float:
        """Height of the cradle tops above the floor (m)."""
        return self.trolley.size[2] + self.trolley.cradle_height

    def to_dict(self) -> dict:
        """JSON-friendly summary (SI)."""
        b = self.bushing
        return {
            "source": self.source,
            "bushing": {"point": b.point.tolist(), "direction": b.direction.tolist(), "radius": b.radius,
                        "s_tip": b.s_tip, "s_flange": b.s_flange, "insertion_depth": b.insertion_depth,
                        "mass": b.mass},
            "outlet_device": {"length": self.outlet_device.length, "radius": self.outlet_device.radius},
            "wall": {"y": self.wall.y, "thickness": self.wall.thickness},
            "transformer": {"center": list(self.transformer.center), "size": list(self.transformer.size)},
            "floor_z": self.floor.z if self.floor.z is not None else GROUND,
            "trolley": {"center": list(self.trolley.center), "size": list(self.trolley.size)},
        }


def _t(v: np.ndarray) -> tuple[float, float, float]:
    return tuple(float(x) for x in np.asarray(v, dtype=float))  # type: ignore[return-value]


# ---------------------------------------------------------------- YAML loading
_SECTIONS = {
    "bushing": ("point", "direction", "radius", "s_tip", "s_flange", "cap_radius", "insertion_depth",
                "s_lower_hole", "s_upper_hole", "standoff", "mass", "color"),
    "outlet_device": ("length", "radius", "color"),
    "wall": ("y", "thickness", "x_range", "height", "hole_half_size", "color"),
    "transformer": ("center", "size", "color"),
    "floor": ("z", "thickness", "x_range", "y_range", "color"),
    "trolley": ("center", "size", "cradle_height", "color"),
}
_VECTOR_LEN = {"point": 3, "direction": 3, "color": 4, "x_range": 2, "y_range": 2, "center": None, "size": 3}
_POSITIVE = {"radius", "cap_radius", "insertion_depth", "standoff", "mass", "length", "thickness", "height",
             "hole_half_size", "cradle_height"}


def load_scene(path: str | os.PathLike[str] | None = None) -> Scene:
    """Read a scene YAML (default: the packaged ``default_scene.yaml``).

    Keys missing from the file keep the defaults of the packaged file, so a
    user file may hold only what differs (e.g. ``wall: {y: 4.5}``).

    Raises:
        MalformedFile: unreadable file, bad YAML, unknown key, wrong type or
            out-of-range value; the message gives the key path and the line.
    """
    target = Path(path) if path is not None else DEFAULT_SCENE_PATH
    values = _read_yaml(DEFAULT_SCENE_PATH)
    if target != DEFAULT_SCENE_PATH:
        for key, item in _read_yaml(target).items():
            values[key] = item
    return _build(values, str(target))


def _read_yaml(path: Path) -> dict[str, tuple[object, int, str]]:
    """Flat ``{"section.key": (value, line, path)}`` of a scene file (1-based lines)."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise MalformedFile(f"cannot read scene file {path}: {exc}") from exc
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise MalformedFile(f"{path}:{where} is not valid YAML: {getattr(exc, 'problem', exc)}") from exc
    if root is None:
        return {}
    if not isinstance(root, yaml.MappingNode):
        raise MalformedFile(f"{path}: line {root.start_mark.line + 1}: the scene must be a mapping of sections "
                            f"({', '.join(_SECTIONS)})")
    out: dict[str, tuple[object, int, str]] = {}
    for knode, vnode in root.value:
        section = knode.value
        line = knode.start_mark.line + 1
        if section not in _SECTIONS:
            raise MalformedFile(f"{path}: line {line}: unknown section {section!r} (allowed: {', '.join(_SECTIONS)})")
        if not isinstance(vnode, yaml.MappingNode):
            raise MalformedFile(f"{path}: line {line}: section {section!r} must be a mapping of keys")
        for k2, v2 in vnode.value:
            key = k2.value
            if key not in _SECTIONS[section]:
                raise MalformedFile(f"{path}: line {k2.start_mark.line + 1}: unknown key {section}.{key} "
                                    f"(allowed: {', '.join(_SECTIONS[section])})")
            out[f"{section}.{key}"] = (_construct(v2), v2.start_mark.line + 1, str(path))
    return out


def _construct(node: yaml.Node) -> object:
    loader = yaml.SafeLoader("")
    try:
        return loader.construct_object(node, deep=True)
    finally:
        loader.dispose()


def _value(values: dict, name: str) -> object:
    raw, line, path = values[name]
    key = name.split(".")[1]
    where = f"{path}: line {line}: {name}"
    if key == "z" and raw == GROUND:
        return None
    length = _VECTOR_LEN.get(key, 0)
    if key in _VECTOR_LEN:
        if name == "trolley.center":
            length = 2
        elif name == "transformer.center":
            length = 3
        if not isinstance(raw, list) or len(raw) != length:
            raise MalformedFile(f"{where} = {raw!r} must be a list of {length} numbers")
        try:
            vec = tuple(_number(x) for x in raw)
        except (TypeError, ValueError):
            raise MalformedFile(f"{where} = {raw!r} must be a list of {length} numbers") from None
        if key == "color" and not all(0.0 <= x <= 1.0 for x in vec):
            raise MalformedFile(f"{where} = {raw!r}: colour components must lie in [0, 1]")
        if key in ("x_range", "y_range") and not vec[0] < vec[1]:
            raise MalformedFile(f"{where} = {raw!r} must be [min, max] with min < max (m)")
        if key == "size" and not all(x > 0 for x in vec):
            raise MalformedFile(f"{where} = {raw!r}: sizes must be > 0 (m)")
        return vec
    try:
        number = _number(raw)
    except (TypeError, ValueError):
        extra = " or 'ground'" if key == "z" else ""
        raise MalformedFile(f"{where} = {raw!r} must be a number{extra}") from None
    if key in _POSITIVE and number <= 0:
        raise MalformedFile(f"{where} = {number!r} must be > 0")
    return number


def _number(x: object) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise TypeError(x)
    value = float(x)
    if not np.isfinite(value):
        raise ValueError(x)
    return value


def _build(values: dict, source: str) -> Scene:
    def section(name: str) -> dict[str, object]:
        return {k.split(".")[1]: _value(values, k) for k in values if k.startswith(name + ".")}

    bsec = section("bushing")
    color = bsec.pop("color")
    try:
        bushing = Bushing(**bsec)  # type: ignore[arg-type]
    except BushingPinError as exc:
        lines = sorted({values[f"bushing.{k}"][1] for k in bsec})
        raise MalformedFile(f"{source}: bushing (lines {lines[0]}-{lines[-1]}): {exc}") from exc
    scene = Scene(
        bushing=bushing, bushing_color=color,  # type: ignore[arg-type]
        outlet_device=OutletDevice(**section("outlet_device")),  # type: ignore[arg-type]
        wall=Wall(**section("wall")),  # type: ignore[arg-type]
        transformer=Transformer(**section("transformer")),  # type: ignore[arg-type]
        floor=Floor(**section("floor")),  # type: ignore[arg-type]
        trolley=Trolley(**section("trolley")),  # type: ignore[arg-type]
        source=source,
    )
    try:
        scene.hall_shapes()
    except InvalidParameter as exc:
        raise MalformedFile(f"{source}: wall: {exc}") from exc
    return scene
