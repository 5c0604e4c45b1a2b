"""Domain exceptions of bushing-pin.

Every error that a user can cause derives from :class:`BushingPinError`, so a
caller (and the CLI) can catch one class. Messages name the offending value and
the allowed range.
"""

from __future__ import annotations

import reprlib

#: Most characters of an offending value that a message quotes (a hostile file may hold megabytes in one cell).
EXCERPT_CHARS = 40


def excerpt(value: object, limit: int = EXCERPT_CHARS) -> str:
    """``repr`` of ``value`` for a message, at most ``limit`` characters (cut with ``...``).

    Nested lists and dicts are shortened before they are printed, so an aliased YAML value (a
    "billion laughs") or a huge integer costs nothing to quote.
    """
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 3 * limit:
        return f"<an integer of about {int(value.bit_length() * 0.30103)} digits>"
    short = reprlib.Repr()
    short.maxstring = short.maxother = short.maxlong = limit
    short.maxlist = short.maxtuple = short.maxdict = short.maxset = 6
    short.maxlevel = 3
    text = short.repr(value)
    return text if len(text) <= limit else text[: max(limit - 3, 1)] + "..."


class BushingPinError(Exception):
    """Base class of every bushing-pin error caused by input or by the task."""


class InvalidParameter(BushingPinError, ValueError):
    """A value is out of its allowed range, of the wrong shape, or not a number."""


class OutputError(InvalidParameter):
    """An output file or folder that cannot be written: bad path, special file, no permission, full disk.

    Raised before any work when the path is checked, or when the write itself fails (then nothing of the
    command's outputs is left behind, see :class:`bushing_pin.io.Outputs`).
    """


class UnknownName(InvalidParameter, KeyError):
    """A joint, frame or parameter name that the model does not have."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class Unreachable(BushingPinError):
    """A target that no configuration within the joint limits reaches."""


class DegenerateInput(BushingPinError, ValueError):
    """Input that carries too little information (too few points, a line, a plane)."""


class MalformedFile(BushingPinError, ValueError):
    """A file that cannot be read: wrong header, bad number, missing column."""


class ConvergenceError(BushingPinError, RuntimeError):
    """An iterative solver that did not reach its tolerance."""


class CalibrationRefused(BushingPinError):
    """A calibration that is not trusted (it predicts worse than the nominal model, or did not converge).

    Nothing is written: a calibrated model already at the output path stays as it was.
    """


class Untrustworthy(BushingPinError):
    """An estimate that failed one of its own checks (:mod:`bushing_pin.verdict`): a refusal, exit status 3.

    The message names the failed check and its figure; nothing is written. ``--accept-suspect`` turns
    the refusal into a warning and records the verdict in the report.

    Attributes:
        verdict: the :class:`bushing_pin.verdict.Verdict` that failed (every check, passed or not).
    """

    def __init__(self, message: str, verdict: object = None) -> None:
        super().__init__(message)
        self.verdict = verdict


class PlanRefused(BushingPinError):
    """A planned motion that is refused: it collides, tips the machine or overloads a joint."""


class CollisionError(PlanRefused):
    """A planned motion that makes two bodies collide."""


class StabilityError(PlanRefused):
    """A planned motion that breaks the rated-load rule (payload above 85 % of the tipping load) or tips."""


class EffortLimitError(PlanRefused):
    """A planned motion that needs more than a joint's effort limit."""


class JointLimitError(Unreachable):
    """An IK target that needs one or more joints beyond their limits.

    Attributes:
        joints: names of the joints whose limits make the target unreachable.
        excess: for each of ``joints``, how far beyond its limit it would have to go
            (m or rad, >= 0), same order.
    """

    def __init__(self, message: str, joints: tuple[str, ...] = (), excess: tuple[float, ...] = ()) -> None:
        super().__init__(message)
        self.joints = tuple(joints)
        self.excess = tuple(float(x) for x in excess)


class ViewerError(BushingPinError, RuntimeError):
    """The meshcat viewer server could not be started, did not answer, or is not on localhost."""
