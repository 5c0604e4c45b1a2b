"""A chain's perturbed model rooted at the tracker frame, built in one pass from a per-chain template.

:func:`tracker_model` is the composition ``Manipulator(perturbed_model(...) + tracker frame).rooted_at(W)``
(:func:`~bushing_pin.calibration.identification.simulate.perturbed_model`,
:meth:`~bushing_pin.model.Manipulator.rooted_at`) without its two model copies, name look-ups and loop over
every frame: what does not depend on the parameters (the renamed ``measurement_frame`` of a calibrated URDF,
the added marker frames, the tracker frame, which joints and frames hang on the root) is built once per
chain (:func:`_template`); a call copies that template once and writes only the placements that change.

The arithmetic is that of the composition, operation for operation: a chain joint's placement is
``fMo * (jointPlacements[j] * SE3(exp6(d_j) @ exp6(S_j o_j)))`` (``fMo`` only for joints on the root), a
marker's frame ``SE3(marker_placement)`` (premultiplied by ``fMo`` when on the root), the tracker frame
``fMo * oMf``, every other root frame ``fMo * placement``, with ``oMf = (base_nominal @ exp6(d_base))^-1``
and ``fMo = oMf^-1``; so the model equals the composition's bit for bit.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from bushing_pin.calibration.identification import Chain, ParameterLayout, se3_exp
from bushing_pin.errors import InvalidParameter
from bushing_pin.model import Manipulator
from bushing_pin.world import TRACKER_FRAME


@dataclass(frozen=True)
class _Template:
    """What a chain's tracker models share.

    Attributes:
        model: the chain's model with the markers' frames added and the tracker frame (placeholder placement).
        joint_placements: ``{joint id: placement}`` of the chain's joints and the root's children (nominal).
        root_joints: ids of the joints whose parent is the root.
        marker_frames: frame id of every marker, in marker order.
        tracker_frame: frame id of the tracker frame.
        root_frames: ``{frame id: placement}`` of every frame on the root (nominal).
    """

    model: pin.Model
    joint_placements: dict[int, pin.SE3]
    root_joints: tuple[int, ...]
    marker_frames: tuple[int, ...]
    tracker_frame: int
    root_frames: dict[int, pin.SE3]


_TEMPLATES: weakref.WeakKeyDictionary[Chain, _Template] = weakref.WeakKeyDictionary()


def _template(chain: Chain) -> _Template:
    """The chain's template, built once per chain (frames added and renamed as the composition does)."""
    hit = _TEMPLATES.get(chain)
    if hit is not None:
        return hit
    model = chain.model.copy()
    marker_frames = []
    for m, marker in enumerate(chain.markers):
        placement = pin.SE3(chain.marker_nominal[m])
        if model.existFrame(marker.name):
            fid = model.getFrameId(marker.name)
            if int(model.frames[fid].parentJoint) != int(model.frames[model.getFrameId(marker.frame)].parentJoint):
                raise InvalidParameter(f"marker {marker.name!r} is named like a frame on another joint")
        else:
            parent_frame = model.getFrameId(marker.frame)
            frame = model.frames[parent_frame]
            fid = model.addFrame(
                pin.Frame(marker.name, frame.parentJoint, parent_frame, placement, pin.FrameType.OP_FRAME)
            )
        marker_frames.append(int(fid))
    while model.existFrame(TRACKER_FRAME):  # every frame of that name
        k = model.getFrameId(TRACKER_FRAME)
        frame = model.frames[k]
        frame.name = f"{TRACKER_FRAME}_nominal"
        model.frames[k] = frame
    tracker = int(model.addFrame(pin.Frame(TRACKER_FRAME, 0, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME)))
    root_joints = tuple(j for j in range(1, model.njoints) if model.parents[j] == 0)
    joints = set(int(j) for j in chain.joint_ids) | set(root_joints)
    out = _Template(
        model=model,
        joint_placements={j: pin.SE3(model.jointPlacements[j]) for j in sorted(joints)},
        root_joints=root_joints,
        marker_frames=tuple(marker_frames),
        tracker_frame=tracker,
        root_frames={k: pin.SE3(f.placement) for k, f in enumerate(model.frames) if f.parentJoint == 0},
    )
    _TEMPLATES[chain] = out
    return out


def tracker_model(chain: Chain, layout: ParameterLayout, x: np.ndarray, source: str) -> Manipulator:
    """The chain's model with parameters ``x`` as a :class:`Manipulator` whose world is the tracker frame W.

    A chain built on a calibrated URDF already has a ``measurement_frame`` (its root link, the tracker of
    *its* campaign): that frame is renamed ``measurement_frame_nominal``, so that the name means this
    commissioning's tracker only.

    Args:
        chain: the identification chain.
        layout: the layout of ``x`` (pose or position markers).
        x: ``(layout.size,)`` error parameters (SI).
        source: the model's name (for messages).
    """
    tpl = _template(chain)
    x = layout.check(x)
    oMf = pin.SE3(chain.base_nominal @ se3_exp(x[layout.base_slice])).inverse()
    rooted = not oMf.isIdentity(1e-15)
    fMo = oMf.inverse()
    model = pin.Model(tpl.model)
    joints: dict[int, pin.SE3] = {}
    offsets = x[layout.offset_slice]
    for k, j in enumerate(chain.joint_ids):
        offset = se3_exp(chain.axes[k] * offsets[k])
        joints[j] = tpl.joint_placements[j] * pin.SE3(se3_exp(x[6 * k : 6 * k + 6]) @ offset)
    frames: dict[int, pin.SE3] = {}
    for m, fid in enumerate(tpl.marker_frames):
        frames[fid] = pin.SE3(chain.marker_placement(m, x[layout.marker_slice(m)]))
    frames[tpl.tracker_frame] = oMf
    if rooted:
        for j in tpl.root_joints:
            joints[j] = fMo * joints.get(j, tpl.joint_placements[j])
        for fid, placement in tpl.root_frames.items():
            frames[fid] = fMo * frames.get(fid, placement)
        model.inertias[0] = model.inertias[0].se3Action(fMo)
        model.gravity = pin.Motion(fMo.rotation @ model.gravity.linear, fMo.rotation @ model.gravity.angular)
    for j, placement in joints.items():
        model.jointPlacements[j] = placement
    model_frames = model.frames  # indexing returns a reference: the placement is written in place
    for fid, placement in frames.items():
        model_frames[fid].placement = placement
    return Manipulator(model, f"{source} (rooted at {TRACKER_FRAME})" if rooted else source)
