"""What the stages need of a collision model: a CollisionModel is both protocols."""

from __future__ import annotations

from reactionless_pin.collision import CollisionModel
from reactionless_pin.protocols import ClearanceModel, CollisionCheck


class FirstInvalidOnly:
    """A hook that finds the first invalid knot and gives no distances."""

    margin = 0.0

    def first_collision(self, thetas, com):
        return None


def test_a_collision_model_gives_the_distances_a_bare_check_does_not(planar_robot):
    """ClearanceModel is what the optimizer reads of a collision model, CollisionCheck what
    the search reads: a CollisionModel is both, a hook with first_collision only the latter."""
    model = CollisionModel.from_robot(planar_robot, margin=0.02)
    assert isinstance(model, ClearanceModel) and isinstance(model, CollisionCheck)
    assert isinstance(FirstInvalidOnly(), CollisionCheck)
    assert not isinstance(FirstInvalidOnly(), ClearanceModel)
    assert not isinstance(object(), CollisionCheck)
