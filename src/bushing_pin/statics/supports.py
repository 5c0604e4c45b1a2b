"""Ground supports and the support polygon.

With the balance legs deployed the machine stands on its pads (frames ``*_pad`` of the URDF), with
them retracted on its wheels (frames ``*_wheel_contact``). The contact points are read from the
Pinocchio model; the contact areas (pads, tyre patches) from the URDF's equipment block
(:attr:`Manipulator.equipment <bushing_pin.model.Manipulator.equipment>`, never defaults), and the
layout of the two is checked against each other. The support polygon is the convex hull of the contact points seen from
above (``base_link`` x-y, counter-clockwise); all contacts lie in the floor plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from bushing_pin.dimensions import Supports
from bushing_pin.equipment import require_equipment
from bushing_pin.errors import InvalidParameter
from bushing_pin.model import Manipulator

#: The two support states: legs deployed (pads) or retracted (wheels).
SUPPORT_STATES: tuple[str, ...] = ("deployed", "retracted")
_SUFFIX = {"deployed": "_pad", "retracted": "_wheel_contact"}


@dataclass(frozen=True)
class SupportPolygon:
    """The convex hull of the contact points, counter-clockwise seen from above.

    Attributes:
        vertices: ``(k, 2)`` x-y of the hull's corners (m, ``base_link``).
        names: the contact frame at each corner.
        ground_z: height of the contact plane in ``base_link`` (m).
    """

    vertices: np.ndarray
    names: tuple[str, ...]
    ground_z: float

    @property
    def edges(self) -> tuple[str, ...]:
        """Edge labels ``"a / b"`` (from corner a to corner b, counter-clockwise)."""
        k = len(self.names)
        return tuple(f"{self.names[i]} / {self.names[(i + 1) % k]}" for i in range(k))

    @property
    def normals(self) -> np.ndarray:
        """``(k, 2)`` unit outward normals of the edges."""
        d = np.roll(self.vertices, -1, axis=0) - self.vertices
        n = np.stack([d[:, 1], -d[:, 0]], axis=1)
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def edge_distances(self, xy: np.ndarray) -> np.ndarray:
        """Signed distance of points ``(..., 2)`` to every edge line, ``(..., k)`` (m), > 0 inside."""
        return np.einsum("ka,...ka->...k", self.normals, self.vertices - np.asarray(xy, float)[..., None, :])


@dataclass(frozen=True)
class SupportSet:
    """The contacts of one support state.

    Attributes:
        state: ``"deployed"`` (pads) or ``"retracted"`` (wheels).
        names: contact frame names.
        points: ``(k, 3)`` contact points in ``base_link`` (m).
        area: contact area of each support (m^2).
    """

    state: str
    names: tuple[str, ...]
    points: np.ndarray
    area: float

    @classmethod
    def from_model(cls, arm: Manipulator, state: str = "deployed", supports: Supports | None = None) -> SupportSet:
        """Read the contact frames of ``state`` from the model.

        Args:
            arm: the manipulator (its URDF has the frames ``*_pad`` and ``*_wheel_contact``).
            state: ``"deployed"`` or ``"retracted"``.
            supports: the supports (m); default: the URDF's own (``arm.equipment``).

        Raises:
            InvalidParameter: unknown state, a URDF without an equipment block (and no ``supports``),
                fewer than three contacts, contacts not in one plane, or a layout that is not the one
                ``supports`` gives.
        """
        if state not in SUPPORT_STATES:
            raise InvalidParameter(f"support state must be one of {SUPPORT_STATES}, got {state!r}")
        spec = supports or require_equipment(arm.equipment, arm.source, "the support polygon").supports
        suffix = _SUFFIX[state]
        names = tuple(f.name for f in arm.model.frames if f.name.endswith(suffix))
        if len(names) < 3:
            raise InvalidParameter(
                f"{arm.source} has {len(names)} frames *{suffix}; a {state} machine needs at least three supports"
            )
        placements = arm.frame_placements(arm.neutral(), names)
        points = np.array([placements[n].translation for n in names])
        if np.ptp(points[:, 2]) > 1e-9:
            raise InvalidParameter(
                f"the {state} supports are not in one horizontal plane: z = {points[:, 2].tolist()} m"
            )
        span = np.ptp(points[:, :2], axis=0)
        want = (spec.leg_track, spec.leg_base) if state == "deployed" else (spec.wheel_track, spec.wheel_base)
        if not np.allclose(span, want, atol=1e-9):
            raise InvalidParameter(
                f"{arm.source}: the {state} supports' frames span {span[0]:.4g} m x {span[1]:.4g} m but its "
                f"supports say {want[0]:.4g} m x {want[1]:.4g} m; regenerate it with `bushing-pin urdf`"
            )
        area = spec.pad_area if state == "deployed" else spec.tyre_contact_area
        return cls(state, names, points, float(area))

    @property
    def ground_z(self) -> float:
        """Height of the contact plane in ``base_link`` (m)."""
        return float(self.points[0, 2])

    def polygon(self) -> SupportPolygon:
        """The support polygon (convex hull of the contacts, counter-clockwise).

        Raises:
            InvalidParameter: the contacts are collinear (no polygon).
        """
        xy = self.points[:, :2]
        try:
            hull = ConvexHull(xy)
        except Exception as exc:  # scipy's QhullError for degenerate input
            raise InvalidParameter(f"the {self.state} supports are collinear: {xy.tolist()} m") from exc
        idx = [int(i) for i in hull.vertices]  # counter-clockwise in 2-D
        return SupportPolygon(xy[idx].copy(), tuple(self.names[i] for i in idx), self.ground_z)


def chassis_outline(arm: Manipulator) -> np.ndarray | None:
    """``(4, 2)`` corners (m, counter-clockwise) of the root link's first collision box seen from above, if any."""
    import coal

    try:
        geometry = arm.geometry_model("collision")
    except InvalidParameter:
        return None
    for obj in geometry.geometryObjects:
        if obj.parentJoint == 0 and isinstance(obj.geometry, coal.Box):
            h = np.asarray(obj.geometry.halfSide)
            corners = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]) * h
            return (corners @ obj.placement.rotation.T + obj.placement.translation)[:, :2]
    return None
