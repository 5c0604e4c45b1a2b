"""IK on any model of this structure: the closed form seeds, Newton refines on the exact model.

A calibrated URDF has the manipulator's chain with slightly shifted joints and tilted axes
(and, from ``bushing-pin calibrate fit``, another root frame: the tracker's). Its FK no
longer follows the closed form exactly, so the closed form alone misses by millimetres.
:func:`solve_refined`:

1. expresses the target in the model's ``base_link`` (where the structure holds) and runs
   the closed form on the approximate geometry of :mod:`bushing_pin.ik.geometry` with the
   caller's policy (``fix``, ``near``/weights, ``middle``): this gives the branch and the
   redundancy choice;
2. holds the fixed joints and the two boom joints (the redundancy: boom length and split)
   at the seed's values and solves the 5-D task (hook position, boom direction) for the
   other five joints by Newton on the exact model (Pinocchio FK and Jacobian); from a seed
   millimetres off it converges quadratically, 2-3 iterations to :data:`TOLERANCE`;
3. checks the joint limits of the result; a chassis or boom joint beyond a limit is held
   at that limit and a held boom joint is released instead (the self-motion takes up the
   rest), and Newton goes on from there; a target is refused only when no joint can give
   way, and the error names the binding joints and the excess.

The policy is thereby resolved on the nominal geometry: ``middle`` and ``nearest`` pick the
same boom length and split as the closed form would on the nominal arm (the calibrated
self-motion differs from it by the calibration's millimetres), fixed joints stay exactly
at the values asked for.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dgesv as _dgesv

from bushing_pin.errors import JointLimitError, Unreachable
from bushing_pin.ik.direction import direction_task
from bushing_pin.ik.geometry import I_BOOM, I_HOOK, I_LUFF, I_TURN, ArmGeometry, _Scratch
from bushing_pin.ik.messages import excess as _excess
from bushing_pin.ik.solution import IkSolution
from bushing_pin.poe import ScrewModel

#: Position (m) and direction (rad) residual the refinement reaches (one more Newton step from 1e-9 or so
#: would reach 1e-14; quadratic convergence gives 1e-10 in 2 iterations from a seed millimetres off).
TOLERANCE = 1e-10
#: Newton iterations per attempt.
MAX_ITERATIONS = 25
#: Widening of the joint limits for the seed (m or rad): a target the exact model reaches at a
#: limit may need the approximate geometry slightly beyond it. The refined result obeys the
#: real limits.
SEED_SLACK = 0.05
#: Joints that may be held at a limit so the others take up the rest: the chassis and the boom.
_YIELDING = (0, 1, 2, I_BOOM, I_HOOK)


def widened(geo: ArmGeometry, slack: float = SEED_SLACK) -> ArmGeometry:
    """``geo`` with every joint range widened by ``slack`` on both sides (m or rad)."""
    return ArmGeometry(
        H=geo.H,
        d5=geo.d5,
        a7=geo.a7,
        k=geo.k,
        lower=geo.lower - slack,
        upper=geo.upper + slack,
        names=geo.names,
    )


def to_base(scratch: _Scratch, p: list[float], b: list[float]) -> tuple[list[float], list[float]]:
    """Target position (m) and unit direction from the model's world into ``base_link``."""
    bMo = scratch.bMo
    return (bMo.act(np.asarray(p)).tolist(), (bMo.rotation @ np.asarray(b)).tolist())


def newton(
    scratch: _Scratch,
    q_seed: np.ndarray,
    p: list[float],
    b: list[float],
    free: list[int],
    *,
    upper: list[float] | None = None,
    tolerance: float = TOLERANCE,
    max_iterations: int = MAX_ITERATIONS,
) -> tuple[np.ndarray, int, float, float]:
    """Gauss-Newton on the task over the ``free`` joints; the others stay at ``q_seed``.

    The task is the hook position and the boom direction (5 rows), or with ``upper`` the positions of
    both hooks (6 rows: the boom then points from one to the other).

    Args:
        scratch: the IK's Pinocchio data of the model.
        q_seed: ``(7,)`` start (m, rad).
        p: target ``hook_tcp`` position in the model's world (m).
        b: unit target boom direction in the model's world (ignored with ``upper``).
        free: indices of the joints that move (as many as task rows for a square system; least
            squares otherwise).
        upper: target ``upper_hook`` position in the model's world (m), or None.
        tolerance: convergence threshold on the task error (m, rad).
        max_iterations: most Gauss-Newton steps.

    Returns:
        ``(q, iterations, position error (m), direction error (rad) or upper-hook error (m))``; no limits
        are applied.
    """
    kin, fid = scratch.kin, scratch.fid
    q = np.array(q_seed, dtype=float)
    tx, ty, tz = (float(x) for x in p)
    rows = 5 if upper is None else 6
    cols = np.asarray(free, dtype=np.intp)
    square = len(free) == rows
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    fu = scratch.upper_fid if upper is not None else -1
    Jt = np.empty((rows, len(free)))
    it = 0
    while True:
        if upper is None:  # one Pinocchio call per iteration: the Jacobian pass also places the frame
            J = kin.frame_jacobian(q, fid, lwa)
            H = kin.data.oMf[fid].homogeneous
        else:  # two frames: all joint Jacobians once, then each frame's
            kin.joint_jacobians(q)
            J = kin.frame_jacobian_after(fid, lwa)
            H = kin.frame(fid).homogeneous
        e_p = [tx - H[0, 3], ty - H[1, 3], tz - H[2, 3]]
        pos = math.sqrt(e_p[0] * e_p[0] + e_p[1] * e_p[1] + e_p[2] * e_p[2])
        if upper is None:
            T, e_2, second = direction_task([H[0, 1], H[1, 1], H[2, 1]], b)
        else:
            J_up = kin.frame_jacobian_after(fu, lwa)
            u = kin.frame(fu).translation
            e_2 = [upper[0] - u[0], upper[1] - u[1], upper[2] - u[2]]
            second = math.sqrt(e_2[0] * e_2[0] + e_2[1] * e_2[1] + e_2[2] * e_2[2])
        if (pos <= tolerance and second <= tolerance) or it >= max_iterations:
            return q, it, pos, second
        Jf = J.take(cols, axis=1)
        Jt[:3] = Jf[:3]
        Jt[3:] = T @ Jf[3:] if upper is None else J_up.take(cols, axis=1)[:3]
        e = np.array(e_p + e_2)
        dq = _solve_square(Jt, e) if square else np.linalg.lstsq(Jt, e, rcond=None)[0]
        q[cols] += dq
        it += 1


def newton_batch(
    poe: ScrewModel,
    Q_seed: np.ndarray,
    P: np.ndarray,
    B: np.ndarray,
    free: list[int],
    *,
    tolerance: float = TOLERANCE,
    max_iterations: int = MAX_ITERATIONS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`newton` for N targets at once on the POE model (:meth:`ScrewModel.jacobian_batch`).

    The direction error is ``b* - b`` with the Jacobian ``w x b`` (rank 2); each step solves the
    normal equations of the 6 x len(free) system. Rows that have converged stop moving.

    Args:
        poe: screws of the model's tool frame (exact for any serial chain).
        Q_seed: ``(N, 7)`` starts (m, rad).
        P: ``(N, 3)`` target positions (m), model world.
        B: ``(N, 3)`` unit target directions.
        free: joints that move.
        tolerance: convergence threshold on the task error (m, rad).
        max_iterations: most Gauss-Newton steps.

    Returns:
        ``(Q, position errors (N,) m, direction errors (N,) rad)``; no limits applied.
    """
    Q = np.array(Q_seed, dtype=float)
    active = np.arange(Q.shape[0])
    pos = np.full(Q.shape[0], np.inf)
    ang = np.full(Q.shape[0], np.inf)
    for it in range(max_iterations + 1):
        R, p, J = poe.jacobian_batch(Q[active])
        b = R[:, :, 1]
        e_p = P[active] - p
        e_b = B[active] - b
        pos[active] = np.linalg.norm(e_p, axis=1)
        ang[active] = np.arctan2(np.linalg.norm(np.cross(b, B[active]), axis=1), np.einsum("ij,ij->i", b, B[active]))
        done = (pos[active] <= tolerance) & (ang[active] <= tolerance)
        if it == max_iterations or done.all():
            break
        keep = ~done
        active, R, J, e_p, e_b, b = active[keep], R[keep], J[keep], e_p[keep], e_b[keep], b[keep]
        Jf = J[:, :, free]
        A = np.concatenate([Jf[:, :3], np.cross(Jf[:, 3:], b[:, :, None], axisa=1, axisb=1, axisc=1)], axis=1)
        e = np.concatenate([e_p, e_b], axis=1)
        At = np.swapaxes(A, 1, 2)
        dq = np.linalg.solve(At @ A, (At @ e[:, :, None]))[:, :, 0]
        Q[np.ix_(active, np.asarray(free))] += dq
    return Q, pos, ang


def _solve_square(A: np.ndarray, e: np.ndarray) -> np.ndarray:
    """``A^-1 e`` for a square task (LAPACK ``dgesv`` without NumPy's wrapper overhead)."""
    _, _, x, info = _dgesv(A, e)
    if info != 0:  # singular (e.g. the boom vertical): least squares instead
        return np.linalg.lstsq(A, e, rcond=None)[0]
    return x


def hold_set(fixed: set[int], rows: int = 5) -> list[int]:
    """The joints that stay at the seed: the fixed ones plus telescope, then boom, until ``rows`` move.

    With both hooks as the task (6 rows) the telescope sets their spacing, so the boom is held first.
    """
    held = set(fixed)
    for j in (I_HOOK, I_BOOM) if rows == 5 else (I_BOOM, I_HOOK):
        if 7 - len(held) <= rows:
            break
        held.add(j)
    return sorted(held)


def solve_refined(
    seed_solve: Callable[[ArmGeometry, list[float], list[float], dict[int, float]], IkSolution],
    geo: ArmGeometry,
    scratch: _Scratch,
    p: list[float],
    b: list[float],
    fix: dict[int, float],
    *,
    upper: list[float] | None = None,
    seed_fix: dict[int, float] | None = None,
) -> tuple[IkSolution, np.ndarray, int]:
    """Closed-form seed on ``geo`` + Newton on the model, with limit handling.

    Args:
        seed_solve: ``(geometry, p_base, b_base, fix) -> IkSolution``: the closed form with the caller's
            policy, on ``geometry``, in ``base_link``.
        geo: the approximate geometry (real limits).
        scratch: the IK's Pinocchio data of the model.
        p: target hook position in the model's world (m).
        b: unit boom direction in the model's world.
        fix: ``{joint index: value}`` fixed by the caller (m, rad).
        upper: target of ``upper_hook`` (m, model world): the task is then both hooks' positions.
        seed_fix: joints fixed for the seed only (e.g. the telescope from the hook spacing); free in Newton.

    Returns:
        ``(seed solution, refined q (7,), Newton iterations)``.

    Raises:
        JointLimitError: no configuration within the limits (names the binding joints and the excess).
        Unreachable: the refinement does not converge (e.g. a singular configuration).
    """
    pb, bb = to_base(scratch, p, b)
    lower, up_lim, names = geo.lo, geo.up, geo.names
    seeded = {**(seed_fix or {}), **fix}
    try:
        seed = seed_solve(geo, pb, bb, seeded)
    except JointLimitError as first:
        try:  # the model may reach at a limit what the nominal geometry reaches only beyond it
            seed = seed_solve(widened(geo), pb, bb, seeded)
        except JointLimitError:
            raise first from None
    rows = 5 if upper is None else 6
    redundancy = sorted(set(hold_set(set(fix), rows)) - set(fix))  # boom joints held at the seed's choice
    at_limit: dict[int, float] = {}
    q = np.array(seed.q, dtype=float)
    iterations = 0
    for _attempt in range(len(_YIELDING) + 1):
        held = set(fix) | set(redundancy) | set(at_limit)
        free = [j for j in range(7) if j not in held]
        q, it, pos, second = newton(scratch, q, p, b, free, upper=upper)
        iterations += it
        if not (pos <= 1e-9 and second <= 1e-9):
            what = "direction error {:.3g} rad" if upper is None else "upper-hook error {:.3g} m"
            raise Unreachable(
                f"the refinement on the model did not reach the target (position error {pos:.3g} m, "
                f"{what.format(second)} with {', '.join(names[j] for j in sorted(held))} held)"
            )
        worst, worst_ex = -1, 1e-12
        for j in free:
            ex = _excess(float(q[j]), lower[j], up_lim[j])
            if ex > worst_ex:
                worst, worst_ex = j, ex
        if worst < 0:
            for j in free:  # rounding: within 1e-12 of a limit
                q[j] = min(max(float(q[j]), lower[j]), up_lim[j])
            return seed, q, iterations
        signed = {**{j: 0.0 for j in at_limit}, worst: worst_ex if q[worst] > up_lim[worst] else -worst_ex}
        if worst not in _YIELDING or not redundancy:
            raise _limit_error(names, lower, up_lim, signed)
        # hold the joint at its limit and let a boom joint (the self-motion) take up the rest
        at_limit[worst] = up_lim[worst] if q[worst] > up_lim[worst] else lower[worst]
        q[worst] = at_limit[worst]
        redundancy.remove(I_BOOM if I_BOOM in redundancy else redundancy[0])
    raise _limit_error(names, lower, up_lim, dict.fromkeys(at_limit, 0.0))


def _limit_error(
    names: tuple[str, ...], lower: tuple[float, ...], upper: tuple[float, ...], excess: dict[int, float]
) -> JointLimitError:
    """``excess``: joint index -> signed amount beyond its limit (> 0 upper, < 0 lower; m or rad)."""
    parts = []
    for j, ex in sorted(excess.items()):
        if ex == 0.0:
            parts.append(f"{names[j]} is at its limit")
            continue
        side, limit = ("upper", upper[j]) if ex > 0 else ("lower", lower[j])
        amount = f"{math.degrees(abs(ex)):.4g} deg" if j in (I_TURN, I_LUFF) else f"{abs(ex) * 1e3:.4g} mm"
        unit = "rad" if j in (I_TURN, I_LUFF) else "m"
        parts.append(f"{names[j]} would be {amount} beyond its {side} limit ({limit:.6g} {unit})")
    return JointLimitError(
        "target is out of reach on this model: " + "; ".join(parts),
        tuple(names[j] for j in sorted(excess)),
        tuple(abs(x) for _, x in sorted(excess.items())),
    )
