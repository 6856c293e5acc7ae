"""What the planning stages need of a collision model, as protocols.

The search checks every knot it adds, and every steering motion, for the first
invalid state (:class:`CollisionCheck`); the whole-motion optimization also
linearises the distances of the near pairs (:class:`ClearanceModel`). A
:class:`~reactionless_pin.collision.CollisionModel` is both; a user's own hook need
only be a :class:`CollisionCheck`, and the optimization then leaves clearance to
the search's plan (it reports itself skipped). ``None`` for a collision model means
no collision checks at all.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from .collision import Clearance, Proximity


@runtime_checkable
class CollisionCheck(Protocol):
    """What the planner's search needs of a collision model: the first invalid knot.

    The search checks every knot of its extensions and of the steering motions
    (as ``lambda thetas: model.first_collision(thetas, com)``); a
    :class:`~reactionless_pin.collision.CollisionModel` is one.
    """

    def first_collision(self, thetas: np.ndarray, com: np.ndarray) -> int | None:
        """Index of the first state of ``thetas`` (k, n) [rad] that is not free (closer
        than the margin) with the system COM at ``com`` (3,) [m, world], or None."""
        ...


@runtime_checkable
class ClearanceModel(CollisionCheck, Protocol):
    """What the whole-motion optimization needs of a collision model: distances and their
    gradients, besides the first invalid state (a
    :class:`~reactionless_pin.collision.CollisionModel` is one).

    Its clearance rows are the near pairs' distances linearised in θ
    (:meth:`proximities`, :meth:`distance_gradient`); its checks are
    :meth:`first_collision` over the samples and their midpoints and, for the message
    and the next round's safety, the :meth:`clearance` of the first invalid one.

    Attributes:
        margin: Required clearance [m].
    """

    margin: float

    def clearance(self, theta: np.ndarray, com: np.ndarray) -> Clearance:
        """Smallest signed distance [m] over the checked pairs at θ (n,) [rad] and the
        system COM ``com`` (3,) [m, world], with the pair attaining it."""
        ...

    def proximities(self, theta: np.ndarray, com: np.ndarray, within: float) -> list[Proximity]:
        """The checked pairs closer than ``within`` [m] at (θ, com), with witness points."""
        ...

    def distance_gradient(self, theta: np.ndarray, com: np.ndarray, near: Proximity) -> np.ndarray:
        """Gradient (n,) [m/rad] of a near pair's distance with respect to θ at (θ, com)."""
        ...
