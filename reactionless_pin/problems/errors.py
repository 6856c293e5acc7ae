"""The generator's failures: bad settings, a problem with no verified candidate, a rejected draw."""

from __future__ import annotations

from collections import Counter
from typing import TYPE_CHECKING

from ..errors import InputError, SolverError

if TYPE_CHECKING:
    from .families import Family


class GeneratorError(InputError):
    """Generator settings out of range.

    Attributes:
        setting: Name of the :class:`~reactionless_pin.problems.GeneratorSettings` field.
        value: The value given.
        allowed: What is allowed.
    """

    def __init__(self, setting: str, value, allowed: str):
        self.setting = setting
        self.value = value
        self.allowed = allowed
        super().__init__(f"generator setting {setting} = {value!r} is invalid; allowed: {allowed}")


class GenerationFailed(SolverError):
    """No candidate passed verification within the attempt budget.

    Attributes:
        seed: The problem seed.
        family: The family asked for.
        attempts: Candidates drawn.
        reasons: Why they were discarded, with counts.
    """

    def __init__(self, seed: int, family: Family, attempts: int, reasons: Counter):
        self.seed = seed
        self.family = family
        self.attempts = attempts
        self.reasons = dict(reasons)
        why = "; ".join(f"{n}x {r}" for r, n in reasons.most_common(3))
        super().__init__(
            f"no feasible {family.tag} problem for seed {seed} after {attempts} attempts ({why}); "
            f"raise GeneratorSettings.attempts or widen the joint ranges"
        )


class Rejected(Exception):
    """A candidate is discarded and the next one drawn.

    Raised by the drawing steps and caught by
    :func:`~reactionless_pin.problems.generate_problem`, which counts the
    reasons: it never leaves the subpackage.

    Attributes:
        reason: Why the candidate was discarded.
    """

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason
