"""reactionless_pin: reactionless motion planning for free-floating space robots.

Pipeline (one direction): URDF → :class:`SpaceRobot` → capture state →
reverse-time RRT (:func:`plan`) → exact connect (steering) → time scaling →
:class:`Trajectory` file.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("reactionless_pin")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

from .capture import CaptureState, solve_capture
from .errors import ReactionlessError
from .limits import Limits
from .planner import PlannerSettings, PlanResult, plan
from .robot import SpaceRobot
from .trajectory import Trajectory

__all__ = [
    "CaptureState",
    "Limits",
    "PlanResult",
    "PlannerSettings",
    "ReactionlessError",
    "SpaceRobot",
    "Trajectory",
    "__version__",
    "plan",
    "solve_capture",
]
