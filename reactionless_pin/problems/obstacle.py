"""The obstacle of a sphere problem: a sphere that blocks the straight path, not the witness.

Candidate centres are points inside the robot's links at configurations on the
straight joint-space segment from start to capture, so the robot there contains
the centre; a sphere fits at a candidate when it stays clear (by more than
``margin + clearance``) of every box of the robot at every sample of a motion.
The distances are point-box distances, independent of fcl.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..obstacles import ObstacleSpec
from ..robot import SpaceRobot
from ..trajectory import Trajectory
from .draw import Draw
from .errors import Rejected
from .witness import Pilot

#: Where sphere centres are tried inside a link's box, in half-extents (x along the link).
_INSIDE = np.array([[x, y, 0.0] for x in (-0.8, -0.4, 0.0, 0.4, 0.8) for y in (-0.8, 0.0, 0.8)])


def sphere_screen(draw: Draw, pilot: Pilot, com: np.ndarray) -> np.ndarray:
    """Candidates (mask) with room for a sphere along the pilot's coarse motion.

    Args:
        draw: The candidate problem.
        pilot: The coarse motion.
        com: System COM [m].

    Raises:
        Rejected: None has room.
    """
    _, room = _chord_room(draw, pilot.theta, com)
    fits = room >= draw.settings.sphere_radius[0]
    if not fits.any():
        raise Rejected("no room for a sphere on the straight path")
    return fits


def place_sphere(
    draw: Draw, witness: Trajectory, com: np.ndarray, screened: np.ndarray
) -> ObstacleSpec:
    """A sphere centred inside a link at a configuration of the straight path.

    Among the screened candidates of :func:`_chord_room`, one with room for
    ``sphere_radius[0]`` along every witness sample is picked at random; its
    radius fills the room up to ``sphere_radius[1]``. The robot at θ(s)
    contains the centre: the straight path is blocked.

    Args:
        draw: The candidate problem (its stream picks the candidate).
        witness: The witness.
        com: System COM [m].
        screened: Mask of the candidates :func:`sphere_screen` kept.

    Raises:
        Rejected: No candidate has room.
    """
    points, room = _chord_room(draw, witness.q, com, only=screened)
    fits = np.flatnonzero(room >= draw.settings.sphere_radius[0])
    if fits.size == 0:
        raise Rejected("no room for a sphere along the witness")
    k = int(draw.rng.choice(fits))
    radius = min(float(room[k]), draw.settings.sphere_radius[1])
    return ObstacleSpec("sphere", np.array([radius]), points[k], name="sphere")


def _chord_room(draw: Draw, thetas: np.ndarray, com, only: np.ndarray | None = None):
    """Candidate sphere centres on the straight path and their room along a motion.

    Candidates: a grid of points inside every link's box (``_INSIDE``) at
    ``θ(s) = (1-s) θ0 + s θT`` for s = 0.2, 0.3, ..., 0.8, with θ0, θT the first
    and last rows of ``thetas``. The room of a candidate is its distance from
    every box at every row of ``thetas``, less ``margin + clearance``.

    Args:
        draw: The candidate problem.
        thetas: A motion (N, n) [rad].
        com: System COM [m].
        only: Boolean mask of the candidates to measure; the others get -inf.

    Returns:
        (points (P, 3) [m, world], room (P,) [m]).
    """
    boxes = draw.design.boxes()
    sizes = np.array([size for _, _, size in boxes])
    start, capture = thetas[0], thetas[-1]
    path = [(1 - s) * start + s * capture for s in np.linspace(0.2, 0.8, 7)]
    path_centres, path_rotations = _box_poses(draw.robot, boxes, path, com)
    inside = _INSIDE[None, :, :] * sizes[1:, None, :] / 2  # (links, K, 3); box 0 is the bus
    offsets = np.einsum("plij,lkj->plki", path_rotations[:, 1:], inside)
    points = (path_centres[:, 1:, None, :] + offsets).reshape(-1, 3)
    only = np.ones(len(points), bool) if only is None else only
    room = np.full(len(points), -np.inf)
    centres, rotations = _box_poses(draw.robot, boxes, thetas, com)
    spare = draw.settings.margin + draw.settings.clearance
    room[only] = _room(points[only], centres, rotations, sizes) - spare
    return points, room


def _box_poses(robot: SpaceRobot, boxes, thetas, com: np.ndarray):
    """World centres (N, B, 3) [m] and rotations (N, B, 3, 3) of the collision boxes."""
    frames = [robot.model.getFrameId(name, pin.BODY) for name, _, _ in boxes]
    centres = np.empty((len(thetas), len(boxes), 3))
    rotations = np.empty((len(thetas), len(boxes), 3, 3))
    for j, theta in enumerate(thetas):
        q = robot.configuration(theta, robot.base_position(theta, com))
        pin.framesForwardKinematics(robot.model, robot.data, q)
        for b, (frame, (_, offset, _)) in enumerate(zip(frames, boxes, strict=True)):
            pose = robot.data.oMf[frame]
            rotations[j, b] = pose.rotation
            centres[j, b] = pose.translation + pose.rotation @ offset
    return centres, rotations


def _room(points, centres, rotations, sizes, chunk: int = 64) -> np.ndarray:
    """Distance [m] from each point (P, 3) to the nearest box at any sample.

    Point-box distances (0 inside) in the boxes' frames, ``Rᵀ (p - c)``, for
    boxes with centres (N, B, 3), rotations (N, B, 3, 3) and full extents (B, 3).
    """
    n, b = centres.shape[:2]
    rows = np.swapaxes(rotations, -1, -2).reshape(-1, 3)  # the rows of every Rᵀ
    local_centres = np.einsum("nbji,nbj->nbi", rotations, centres)[..., None]
    half = (sizes / 2)[None, :, :, None]
    out = np.empty(len(points))
    for i in range(0, len(points), chunk):
        local = (rows @ points[i : i + chunk].T).reshape(n, b, 3, -1) - local_centres
        gap = np.maximum(np.abs(local) - half, 0.0)
        out[i : i + chunk] = np.sqrt((gap * gap).sum(axis=2).min(axis=(0, 1)))
    return out
