"""Collision checking: URDF collision geometry, Pinocchio poses, python-fcl queries.

A :class:`CollisionModel` holds one python-fcl object per ``<collision>`` element
of the robot's URDF (read by :mod:`reactionless_pin.urdf_geometry`; meshes
loaded with trimesh, imported only for a URDF that has some, into BVH models) and
one per static obstacle of the scenario. For a state (θ, COM) it places the robot
geometry by Pinocchio forward kinematics, with the base position that keeps the
system COM fixed (paper eq. 4, base attitude the identity), and queries python-fcl:
pair by pair for the free-state test (the checked pairs whose bounding balls come
within the margin), through broadphase managers (robot against itself, robot against
obstacles) whose callbacks skip the pairs that are not checked for distances.

Checked pairs: every pair of robot links except links of the same rigid body
(links joined by fixed joints), bodies joined by a movable joint (adjacent), and
the user's ``ignore_pairs``; plus every robot link against every obstacle.
Obstacles are never checked against each other. A state is *free* iff every
checked distance is ≥ ``margin`` [m].

Distances are signed. Separated pairs get fcl's unsigned distance, with boxes
as 12-triangle meshes (fcl's GJK box–box distance is wrong when faces are
parallel, fcl issue #508, which is every other pose of a planar robot; see
notes/collision.md). Whether a pair intersects is decided by fcl's collision query on the
primitives (exact separating-axis test for boxes, containment included), and an
intersecting pair gets minus its penetration depth: the contact depth fcl
reports for two primitives (exact for boxes and spheres, a rough MPR estimate
with a cylinder), or ``CONTACT_DEPTH`` (2.2e-16 m: depth unknown) for a pair
involving a mesh. Either way an intersecting pair is below every margin ≥ 0.
(fcl's signed-distance mode is not used: it errs for a sphere and its EPA can
abort the process, fcl issues #493, #578; see notes/collision.md.)

The free-state test is the fast path: with no margin a collision query; with a
margin a collision query on every shape grown by margin/2 (a superset of the
shape's margin/2 neighbourhood), where only the pairs that touch are measured,
stopping at the first one closer than the margin. Either way only the checked pairs
whose bounding balls are within the margin are queried: a broadphase would query
every pair whose boxes overlap, adjacent links included, before skipping them.

Sequences of states (an edge's sub-steps, a trajectory's samples) reuse what was
measured at other states of the sequence through conservative lower bounds on
each pair's distance (:class:`_PairBounds`: a bounding ball per element, and
how far either element can have moved relative to the other since the pair
was measured). Bounds only decide which pairs need not be measured; every
reported distance is fcl's. :meth:`CollisionModel.first_collision` skips a
pair without a cylinder whose bound proves it beyond the margin (the same
answers as :meth:`CollisionModel.is_free` at every state);
:meth:`CollisionModel.min_clearance` searches (pair, state) best-first by
bound for the trajectory's minimum (the same as the smallest
:meth:`CollisionModel.clearance`). No convex hull is used anywhere.

Conventions: python-fcl quaternions are (w, x, y, z), Pinocchio's and the
scenario's (x, y, z, w); this module hands fcl rotation *matrices* only.
"""

from __future__ import annotations

import functools
import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote

import fcl
import numpy as np
import pinocchio as pin

from .errors import CollisionError, InputError, RobotError
from .meshes import read_mesh
from .obstacles import ObstacleSpec, check_obstacle, obstacle_rotation
from .robot import SpaceRobot
from .urdf_geometry import UrdfGeometry, UrdfShape, read_geometry

#: Depth [m] reported for an intersecting pair whose depth fcl cannot compute
#: (meshes), and the least depth reported for any intersecting pair.
CONTACT_DEPTH = float(np.finfo(float).eps)

#: Broadphase pruning floor [m] of distance queries. fcl visits a pair only if
#: its bounding boxes are closer than the pruning distance; once a pair
#: penetrates, pairs with overlapping boxes (box distance 0) must still be
#: visited to find the deepest, so the pruning distance never drops below this.
_PRUNE_FLOOR = 1e-12

#: Slack [m] subtracted from every lower bound on a pair's distance (see
#: :class:`_PairBounds`): it covers the round-off of the poses, of the bounds and
#: of fcl's distances of boxes, spheres and meshes (~1e-15 m at robot scale)
#: many times over, so that a pair is skipped only if fcl's distance could not
#: be below the bound.
_BOUND_SLACK = 1e-9

#: States per block of :meth:`CollisionModel.min_clearance` (its poses take
#: 96 bytes per state and element).
_BLOCK = 4096

#: Initial half-width [states] of the window a motion bound is computed on.
_WINDOW = 16

#: Allowance [m] for fcl's GJK distance of a pair with a cylinder, which stops
#: short of convergence: it is an over-estimate (the distance of a simplex inside
#: the Minkowski difference), by up to ~1e-4 m (see :class:`CollisionModel`).
#: A bound built on such a measured distance is lowered by this much more.
_GJK_ALLOWANCE = 1e-3


@dataclass(frozen=True)
class Clearance:
    """Smallest signed distance over the checked pairs of one state.

    Attributes:
        distance: Minimum signed distance [m]. Negative: the pair penetrates, by
            ``-distance`` for boxes and spheres, by a rough estimate with a
            cylinder, by an unknown depth for a mesh pair (then
            ``distance = -CONTACT_DEPTH``). ``inf`` when no pair is checked,
            and then ``pair`` is ``("", "")``.
        pair: Names of the two links, or the link and the obstacle, attaining it.
    """

    distance: float
    pair: tuple[str, str]


@dataclass(frozen=True)
class SequenceClearance(Clearance):
    """Smallest signed distance over the checked pairs of every state of a sequence.

    Attributes:
        sample: Index of the first state attaining ``distance`` (0 when no pair
            is checked).
    """

    sample: int


@dataclass(frozen=True)
class Proximity:
    """A checked pair near the margin at one state, with its witness points.

    Attributes:
        distance: Signed distance [m] (negative: penetration).
        pair: Names of the two elements (links or obstacle).
        elements: Their element indices (robot geometries first, then obstacles).
        points: World points [m] of the two elements that attain the distance (for a
            penetrating pair: the contact point moved half the depth along the normal).
        normal: Unit vector from the first element toward the second.
    """

    distance: float
    pair: tuple[str, str]
    elements: tuple[int, int]
    points: tuple[np.ndarray, np.ndarray]
    normal: np.ndarray


@dataclass(frozen=True)
class _Shape:
    """The fcl geometries of one element, in its own frame.

    ``collide`` is what the broadphase managers hold (tight bounding boxes) and
    answers collision queries: a primitive (exact separating-axis box test,
    containment included) or a mesh's BVH. ``distance`` measures separated
    pairs: a box's 12-triangle BVH (fcl's GJK box–box distance is wrong by up
    to 0.2 m for boxes with parallel faces, fcl issue #508), else the same
    object as ``collide``.
    """

    kind: str  # "box" | "sphere" | "cylinder" | "mesh"
    size: np.ndarray  # box / mesh bounding box: extents; sphere: [r]; cylinder: [r, length]
    centre: np.ndarray  # centre of the mesh's bounding box; zeros for primitives
    radius: float  # radius [m] of a ball about ``centre`` containing the shape
    collide: fcl.CollisionGeometry
    distance: fcl.CollisionGeometry

    def grown(self, margin: float) -> fcl.CollisionGeometry:
        """A shape containing every point within margin/2 of this one (centred at ``centre``)."""
        half = margin / 2
        if self.kind == "sphere":
            return fcl.Sphere(self.size[0] + half)
        if self.kind == "cylinder":
            return fcl.Cylinder(self.size[0] + half, self.size[1] + margin)
        return fcl.Box(*(self.size + margin))  # a box, or a mesh's bounding box


@dataclass(frozen=True)
class _RobotGeometry:
    """One ``<collision>`` element of the URDF."""

    shape: _Shape
    link: str
    body: int  # rigid body index: links joined by fixed joints share one
    frame: int  # Pinocchio BODY frame of the link
    offset: pin.SE3  # the element's origin in the link frame


@dataclass(frozen=True)
class _Obstacle:
    """A static obstacle, validated, in the world frame."""

    name: str
    shape: _Shape
    rotation: np.ndarray  # (3, 3)
    position: np.ndarray  # (3,) m


class _Objects:
    """fcl objects of a set of elements, and broadphase managers over them.

    ``manager`` holds the collide objects (distance queries); ``grown`` (margin > 0
    only) the shapes grown by margin/2 (free-state tests, pair by pair).
    """

    def __init__(self, shapes: Sequence[_Shape], margin: float):
        self.collide = [fcl.CollisionObject(s.collide, fcl.Transform()) for s in shapes]
        self.distance = [
            c if s.distance is s.collide else fcl.CollisionObject(s.distance, fcl.Transform())
            for s, c in zip(shapes, self.collide, strict=True)
        ]
        self.grown_geometries = [s.grown(margin) for s in shapes] if margin > 0 else []
        self.grown = [fcl.CollisionObject(g, fcl.Transform()) for g in self.grown_geometries]
        self._centres = [s.centre if s.centre.any() else None for s in shapes]
        self.manager = self._manager(self.collide)

    @staticmethod
    def _manager(objects: list[fcl.CollisionObject]) -> fcl.DynamicAABBTreeCollisionManager:
        manager = fcl.DynamicAABBTreeCollisionManager()
        manager.registerObjects(objects)
        manager.setup()
        return manager

    def move(self, k: int, rotation: np.ndarray, translation: np.ndarray) -> None:
        """Place element k's frame at (rotation, translation) [world]."""
        pose = fcl.Transform(rotation, translation)
        self.collide[k].setTransform(pose)
        if self.distance[k] is not self.collide[k]:
            self.distance[k].setTransform(pose)
        if self.grown:
            centre = self._centres[k]
            if centre is not None:
                pose = fcl.Transform(rotation, translation + rotation @ centre)
            self.grown[k].setTransform(pose)

    def refit(self) -> None:
        """Update the manager after :meth:`move`."""
        self.manager.update()


class _PairBounds:
    """Lower bounds [m] on the distances of the checked pairs at a block of states.

    ``lower[p, c]`` bounds pair p's distance at state c. Both bounds below hold
    for the true distance of the shapes:

    - *Balls*: element k lies in a ball of radius ``r_k`` about its ``centre``,
      so elements i and j are at least ``|w_i - w_j| - r_i - r_j`` apart
      (``w``: the ball centres in the world).
    - *Motion* (after :meth:`record`): the distance of i and j depends only on
      j's pose in i's frame, ``(Q, t) = (R_i^T R_j, R_i^T (p_j - p_i))``.
      Moving a set so that none of its points moves more than δ changes its
      distance to another set by at most δ. A point ``c_j + u`` (``|u| <= r_j``)
      of j sits at ``a + Q u`` in i's frame (``a``: j's ball centre there), so
      between states k and c it moved at most ``δ = |a_c - a_k| + ||Q_c - Q_k||_2
      r_j``, and a pair measured at ``d_k`` at state k is at least ``d_k - δ``
      apart at c. For rotations ``||Q_c - Q_k||_2 = ||Q_c - Q_k||_F / √2`` (the
      singular values of ``I - Q_k^T Q_c`` are ``2 sin(φ/2)`` twice and 0). The
      same with i moving in j's frame; the smaller δ is kept.

    Each bound is lowered by :data:`_BOUND_SLACK`. fcl's distances of boxes,
    spheres and meshes are exact to round-off; with a cylinder they are GJK's
    over-estimates, so ``d_k`` may exceed the true distance and the motion bound
    of such a pair is lowered by its ``allowance`` (:data:`_GJK_ALLOWANCE`),
    while the ball bound, below the true distance, is below fcl's too. A
    measured state's bound is ``inf``: it is never measured again.
    """

    def __init__(
        self,
        pairs: np.ndarray,
        centre: np.ndarray,
        radius: np.ndarray,
        allowance: np.ndarray,
        rotations: np.ndarray,
        positions: np.ndarray,
    ):
        """Bounds at C states; element k at state c: ``rotations[k, c]``, ``positions[k, c]``."""
        self._i, self._j = pairs[:, 0], pairs[:, 1]
        self._radius, self._allowance = radius, allowance
        self._rotations, self._positions = rotations, positions
        self._w = positions + np.matmul(rotations, centre[:, None, :, None])[..., 0]
        gap = np.linalg.norm(self._w[self._i] - self._w[self._j], axis=2)
        self.lower = gap - radius[self._i, None] - radius[self._j, None] - _BOUND_SLACK

    def record(self, p: int, c: int, distance: float) -> None:
        """Pair p was measured at ``distance`` [m] at state c: raise its bounds around c.

        The motion bound is computed on a window about c that grows (×4) while
        it still raises the bounds at its edges.
        """
        row = self.lower[p]
        row[c] = np.inf
        width = _WINDOW
        while True:
            lo, hi = max(0, c - width), min(len(row), c + width + 1)
            bound = self._motion_bound(p, c, distance, lo, hi)
            grow = (lo > 0 and bound[0] > row[lo]) or (hi < len(row) and bound[-1] > row[hi - 1])
            np.maximum(row[lo:hi], bound, out=row[lo:hi])
            if not grow:
                return
            width *= 4

    def _motion_bound(self, p: int, c: int, distance: float, lo: int, hi: int) -> np.ndarray:
        """Pair p's motion bound [m] at states lo..hi-1 from its distance at state c."""
        i, j = self._i[p], self._j[p]
        R, x, w = self._rotations, self._positions, self._w
        Q, a, b = _pair_frames(
            R[i, lo:hi], x[i, lo:hi], w[i, lo:hi], R[j, lo:hi], x[j, lo:hi], w[j, lo:hi]
        )
        k = c - lo
        moved = _moved((Q, a, b), (Q[k], a[k], b[k]), self._radius[i], self._radius[j])
        bound = distance - moved - self._allowance[p] - _BOUND_SLACK
        bound[k] = np.inf
        return bound


def _pair_frames(
    Ri: np.ndarray, xi: np.ndarray, wi: np.ndarray, Rj: np.ndarray, xj: np.ndarray, wj: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Relative pose of elements i and j from their world poses (R, x) and ball centres w.

    Batched over leading axes. Returns ``Q = R_i^T R_j``, ``a`` (j's ball centre
    in i's frame) and ``b`` (i's ball centre in j's frame).
    """
    Q = np.matmul(np.swapaxes(Ri, -1, -2), Rj)
    a = np.matmul((wj - xi)[..., None, :], Ri)[..., 0, :]
    b = np.matmul((wi - xj)[..., None, :], Rj)[..., 0, :]
    return Q, a, b


def _moved(now: tuple, then: tuple, ri: float, rj: float) -> np.ndarray:
    """Bound [m] on how far any point of one element moved relative to the other.

    ``now`` and ``then`` are :func:`_pair_frames` of the pair at two states;
    ``ri``, ``rj`` the radii of the elements' balls (see :class:`_PairBounds`).
    """
    (Q, a, b), (Q0, a0, b0) = now, then
    turn = np.sqrt(((Q - Q0) ** 2).sum(axis=(-2, -1)) / 2.0)  # ||Q - Q0||_2
    return np.minimum(
        np.sqrt(((a - a0) ** 2).sum(axis=-1)) + turn * rj,
        np.sqrt(((b - b0) ** 2).sum(axis=-1)) + turn * ri,
    )


@dataclass(frozen=True)
class _Elements:
    """The elements a model checks and which of their pairs it checks.

    Elements are indexed 0..m-1 (the robot's, in URDF order), then m.. (the
    obstacles, in the order given).

    Attributes:
        geoms: The robot's elements.
        names: Link of each robot element, then the name of each obstacle.
        mesh: Whether each element is a mesh (fcl reports no depth for it).
        refine: ``refine[i][j]``: a separated pair is re-measured on the distance
            objects (a box is involved and the other is not a sphere: fcl's
            sphere–box distance is closed form).
        checked: ``checked[i][j]``: whether the pair is checked.
        pairs: The checked pairs (P, 2), ``i < j``, in row-major order.
        pair_index: Row of each checked pair ``(i, j)``, ``i < j``, in ``pairs``.
        allowance: Per checked pair, :data:`_GJK_ALLOWANCE` with a cylinder, else 0 [m].
        centres: Centre (E, 3) [m] of each element's bounding ball in its own frame.
        radii: Radius (E,) [m] of each element's bounding ball.
    """

    geoms: list[_RobotGeometry]
    names: list[str]
    mesh: list[bool]
    refine: list[list[bool]]
    checked: list[list[bool]]
    pairs: np.ndarray
    pair_index: dict[tuple[int, int], int]
    allowance: np.ndarray
    centres: np.ndarray
    radii: np.ndarray

    @classmethod
    def build(
        cls,
        geometries: Sequence[_RobotGeometry],
        obstacles: Sequence[_Obstacle],
        checked_bodies: set[tuple[int, int]],
    ) -> _Elements:
        """The tables of the robot's elements and the obstacles.

        Robot pairs are checked iff their rigid bodies are in ``checked_bodies``;
        every robot element is checked against every obstacle, obstacles never
        against each other.
        """
        geoms = list(geometries)
        m = len(geoms)
        shapes = [g.shape for g in geoms] + [o.shape for o in obstacles]
        kinds = [s.kind for s in shapes]
        total = len(shapes)
        checked = [[(i < m) != (j < m) for j in range(total)] for i in range(total)]
        for i in range(m):
            for j in range(m):
                a, b = sorted((geoms[i].body, geoms[j].body))
                checked[i][j] = (a, b) in checked_bodies
        pairs = [(i, j) for i in range(total) for j in range(i + 1, total) if checked[i][j]]
        return cls(
            geoms=geoms,
            names=[g.link for g in geoms] + [o.name for o in obstacles],
            mesh=[k == "mesh" for k in kinds],
            refine=[[("box" in (a, b)) and "sphere" not in (a, b) for b in kinds] for a in kinds],
            checked=checked,
            pairs=np.array(pairs, dtype=int).reshape(-1, 2),
            pair_index={pair: p for p, pair in enumerate(pairs)},
            allowance=np.array(
                [_GJK_ALLOWANCE if "cylinder" in (kinds[i], kinds[j]) else 0.0 for i, j in pairs]
            ),
            centres=np.array([s.centre for s in shapes], dtype=float).reshape(-1, 3),
            radii=np.array([s.radius for s in shapes], dtype=float),
        )


@dataclass(frozen=True)
class _Fcl:
    """The fcl objects of a model's elements, their broadphase managers and the requests.

    Attributes:
        robot: The robot's elements (placed at every query).
        obstacles: The obstacles' (placed once, in the world frame).
        collide: Collide object of every element (robot, then obstacles).
        distance: Distance object of every element.
        grown: Every element grown by margin/2 (empty without a margin).
        index: Element index of every collide geometry by ``id``: python-fcl hands
            the callbacks wrappers of the objects, and the geometries identify them.
        distance_request: Distance only.
        collision_request: Collision only.
        contact_request: Collision with the contact (point, normal, depth).
    """

    robot: _Objects
    obstacles: _Objects
    collide: list[fcl.CollisionObject]
    distance: list[fcl.CollisionObject]
    grown: list[fcl.CollisionObject]
    index: dict[int, int]
    distance_request: fcl.DistanceRequest
    collision_request: fcl.CollisionRequest
    contact_request: fcl.CollisionRequest

    @classmethod
    def build(
        cls, geometries: Sequence[_RobotGeometry], obstacles: Sequence[_Obstacle], margin: float
    ) -> _Fcl:
        """fcl objects of the elements (grown by margin/2 [m] too if margin > 0)."""
        robot = _Objects([g.shape for g in geometries], margin)
        fixed = _Objects([o.shape for o in obstacles], margin)
        for k, o in enumerate(obstacles):
            fixed.move(k, o.rotation, o.position)
        fixed.refit()
        shapes = [g.shape for g in geometries] + [o.shape for o in obstacles]
        return cls(
            robot=robot,
            obstacles=fixed,
            collide=robot.collide + fixed.collide,
            distance=robot.distance + fixed.distance,
            grown=robot.grown + fixed.grown,
            index={id(s.collide): i for i, s in enumerate(shapes)},
            distance_request=fcl.DistanceRequest(),
            collision_request=fcl.CollisionRequest(),
            contact_request=fcl.CollisionRequest(enable_contact=True),
        )


@dataclass(frozen=True)
class _Placed:
    """World poses of every element at the last placed state (obstacles fixed).

    Attributes:
        data: Pinocchio data the robot's poses are computed in.
        rotations: Rotation (E, 3, 3) of every element.
        positions: Position (E, 3) [m, world] of every element.
    """

    data: pin.Data
    rotations: np.ndarray
    positions: np.ndarray

    @classmethod
    def build(
        cls, robot: SpaceRobot, geometries: Sequence[_RobotGeometry], obstacles: Sequence[_Obstacle]
    ) -> _Placed:
        """Zero robot poses (none placed yet) and the obstacles' poses."""
        m = len(geometries)
        total = m + len(obstacles)
        rotations, positions = np.zeros((total, 3, 3)), np.zeros((total, 3))
        for k, o in enumerate(obstacles):
            rotations[m + k], positions[m + k] = o.rotation, o.position
        return cls(robot.model.createData(), rotations, positions)


@dataclass
class _Query:
    """What a query shares with its fcl callbacks.

    Attributes:
        best: Least signed distance [m] found so far (distance queries).
        best_pair: The elements attaining it.
        raised: What a callback raised, until the query re-raises it (see
            :func:`_keeps_exception`).
        recent: Within :meth:`CollisionModel.first_collision`: pair ->
            (distance [m], :func:`_pair_frames`) at its last measurement.
    """

    best: float = math.inf
    best_pair: tuple[int, int] | None = None
    raised: BaseException | None = None
    recent: dict[int, tuple[float, tuple]] | None = None


def _keeps_exception(stop):
    """Decorate an fcl manager callback so that what it raises reaches the query's caller.

    python-fcl calls the callback from Cython, which prints and drops anything it
    raises (a KeyboardInterrupt from a signal handler, a bug). The decorated
    callback keeps the exception in the model's query state (:class:`_Query`),
    returns ``stop`` (ends the query) and :meth:`CollisionModel._raise_kept`
    raises it once the query returns.
    """

    def decorate(callback):
        @functools.wraps(callback)
        def kept(self, o1, o2, data):
            try:
                return callback(self, o1, o2, data)
            except BaseException as exc:  # re-raised by _raise_kept after the query
                self._query.raised = exc
                return stop

        return kept

    return decorate


class CollisionModel:
    """Collision geometry of a robot and static obstacles, with fast state queries.

    Build it with :meth:`from_robot`. Every query takes joint coordinates θ (n,)
    [rad or m] and the system COM ``com`` (3,) [m, world]; the base is placed at
    ``robot.base_position(theta, com)`` with the identity attitude.

    Accuracy: distances between boxes, spheres and meshes are exact to
    round-off (closed forms and triangle distances); with a cylinder they are
    fcl's GJK: ~1e-5 m against a box or mesh, ~1e-4 m against another cylinder
    (an over-estimate), exact against a sphere. A shape wholly inside a mesh is
    not detected (fcl tests a mesh's surface).

    Not thread-safe (the fcl objects hold the last queried state): one model per
    thread or process.

    Attributes:
        robot: The robot.
        margin: Required clearance [m].
        links: Link of each robot collision element, in URDF order.
        obstacle_names: Names of the obstacles, in the order given.
        checked_pairs: Robot link pairs checked for self-collision, each sorted,
            sorted.
    """

    def __init__(
        self,
        robot: SpaceRobot,
        geometries: Sequence[_RobotGeometry],
        obstacles: Sequence[_Obstacle],
        checked_bodies: set[tuple[int, int]],
        margin: float,
    ):
        """Use :meth:`from_robot`; this takes already validated parts."""
        self.robot = robot
        self.margin = float(margin)
        self.links = [g.link for g in geometries]
        self.obstacle_names = [o.name for o in obstacles]
        self._elements = _Elements.build(geometries, obstacles, checked_bodies)
        self._fcl = _Fcl.build(geometries, obstacles, self.margin)
        self._placed = _Placed.build(robot, geometries, obstacles)
        m, checked = len(geometries), self._elements.checked
        self.checked_pairs = sorted(
            {
                tuple(sorted((self.links[i], self.links[j])))
                for i in range(m)
                for j in range(i + 1, m)
                if checked[i][j]
            }
        )
        self._query = _Query()

    # ------------------------------------------------------------------ loading
    @classmethod
    def from_robot(
        cls,
        robot: SpaceRobot,
        obstacles: Sequence[ObstacleSpec] = (),
        margin: float = 0.0,
        ignore_pairs: Sequence[tuple[str, str]] = (),
        package_dirs: Sequence[Path] = (),
    ) -> CollisionModel:
        """Read the robot's ``<collision>`` geometry and build the checker.

        Args:
            robot: The robot; its URDF (``robot.urdf_path``) is read again for the
                collision elements.
            obstacles: Static obstacles in the world frame.
            margin: Required clearance [m], ≥ 0.
            ignore_pairs: Link pairs never checked (order-insensitive). A link
                rigidly attached through fixed joints stands for its whole body.
            package_dirs: Folders that ``package://pkg/rel`` mesh names are
                looked up in (``<dir>/pkg/rel``); meshes may also lie anywhere
                below the URDF's folder.

        Returns:
            The collision model.

        Raises:
            InputError: margin < 0 or not finite; an obstacle with an unknown
                shape, a non-positive or non-finite size, a bad pose or a
                duplicate name; an ``ignore_pairs`` entry naming an unknown link.
            RobotError: The URDF does not parse; a collision element has no
                geometry; a mesh is missing, unreadable or outside the allowed
                folders.
        """
        margin = float(margin)
        if not (math.isfinite(margin) and margin >= 0.0):
            raise InputError(f"collision margin must be a finite number >= 0 [m], got {margin:g}")
        urdf_path = Path(robot.urdf_path).resolve()
        urdf = read_geometry(urdf_path)
        body = _rigid_bodies(urdf)
        checked = _checked_bodies(urdf, body, ignore_pairs, urdf_path.name)
        roots = [urdf_path.parent] + [Path(d).resolve() for d in package_dirs]
        geometries = _robot_geometries(robot, urdf, body, urdf_path, roots)
        parsed = [_obstacle(spec, i) for i, spec in enumerate(obstacles)]
        names = [o.name for o in parsed]
        clash = sorted({n for n in names if names.count(n) > 1} | (set(names) & set(body)))
        if clash:
            raise InputError(
                f"obstacle names must be unique and differ from the link names; "
                f"rename {', '.join(map(repr, clash))}"
            )
        return cls(robot, geometries, parsed, checked, margin)

    # ------------------------------------------------------------------ queries
    def clearance(self, theta: np.ndarray, com: np.ndarray) -> Clearance:
        """Minimum signed distance over all checked pairs, and the pair attaining it.

        Args:
            theta: Joint coordinates (n,).
            com: System COM (3,) [m, world].

        Returns:
            The clearance (see :class:`Clearance` for the sign convention).

        Raises:
            InputError: θ or com has the wrong shape.
        """
        self._place(theta, com)
        self._fcl.robot.refit()
        self._query.best, self._query.best_pair = math.inf, None
        robot = self._fcl.robot.manager
        robot.distance(None, self._distance_callback)
        self._raise_kept()
        if self._fcl.obstacles.collide:
            robot.distance(self._fcl.obstacles.manager, None, self._distance_callback)
            self._raise_kept()
        if self._query.best_pair is None:
            return Clearance(math.inf, ("", ""))
        i, j = sorted(self._query.best_pair)
        names = self._elements.names
        return Clearance(float(self._query.best), (names[i], names[j]))

    def min_clearance(self, thetas: np.ndarray, com: np.ndarray) -> SequenceClearance:
        """Minimum signed distance over all checked pairs and states of a sequence.

        The same value and pair as the smallest :meth:`clearance` of the states
        (the first state attaining it; of pairs at exactly the same distance
        either may be named), measuring only what is needed: a best-first
        search over (pair, state) that always measures the one with the least
        lower bound (:class:`_PairBounds`: bounding balls, and the motion since
        the pair was measured at another state), until no bound is below the
        smallest distance found. Every distance is fcl's, measured as
        :meth:`clearance` measures it; the bounds only skip pairs and states
        that cannot be closer. States are searched in blocks of
        :data:`_BLOCK`, in order, each starting from the minimum so far.

        Precision: :meth:`clearance` may hand fcl the two objects of a pair in
        the other order, which changes a distance by round-off, or, for a pair
        with a cylinder (GJK), by up to GJK's tolerance. A pair with a cylinder
        is skipped on a motion bound only if fcl's GJK distance where it was
        measured over-estimated the true one by less than
        :data:`_GJK_ALLOWANCE`.

        Args:
            thetas: Finite joint coordinates (N, n), N ≥ 1, e.g. every sample of
                a trajectory.
            com: System COM (3,) [m, world], the same for every state.

        Returns:
            The clearance and the index of the state attaining it.

        Raises:
            InputError: thetas is not (N, n) with N ≥ 1 and finite, or com not (3,).
        """
        thetas = self._states(thetas)
        if len(thetas) == 0 or not np.all(np.isfinite(thetas)):
            raise InputError(
                f"min_clearance needs at least one state and finite joint coordinates, "
                f"got thetas of shape {thetas.shape}"
            )
        best: tuple[float, tuple[int, int] | None, int] = (math.inf, None, 0)
        for start in range(0, len(thetas), _BLOCK):
            best = self._block_min(thetas[start : start + _BLOCK], com, start, best)
        distance, pair, sample = best
        if pair is None:
            return SequenceClearance(math.inf, ("", ""), 0)
        i, j = pair
        names = self._elements.names
        return SequenceClearance(float(distance), (names[i], names[j]), sample)

    def is_free(self, theta: np.ndarray, com: np.ndarray) -> bool:
        """Whether every checked distance is ≥ :attr:`margin` (the fast path).

        With ``margin == 0`` this runs collision queries only. With a margin it
        runs collision queries on the shapes grown by margin/2 and measures only
        the checked pairs whose grown shapes touch, stopping at the first pair
        closer than the margin.

        Args:
            theta: Joint coordinates (n,).
            com: System COM (3,) [m, world].

        Raises:
            InputError: θ or com has the wrong shape.
        """
        self._place(theta, com)
        return self._free()

    def first_collision(self, thetas: np.ndarray, com: np.ndarray) -> int | None:
        """Index of the first state of a sequence that is not free, or None if all are.

        The answer of :meth:`is_free` at every state; a pair measured at an
        earlier state of the sequence is not measured again while its motion
        bound proves it beyond the margin (pairs with a cylinder are always
        measured: fcl's GJK distances are not exact).

        Args:
            thetas: Joint coordinates (N, n), e.g. every integration sub-step of
                an edge.
            com: System COM (3,) [m, world], the same for every state.

        Raises:
            InputError: thetas is not (N, n) or com not (3,).
        """
        self._query.recent = {}
        try:
            for k, theta in enumerate(self._states(thetas)):
                self._place(theta, com)
                if not self._free():
                    return k
            return None
        finally:
            self._query.recent = None

    def check_state(self, theta: np.ndarray, com: np.ndarray, what: str) -> None:
        """Raise if a given state (e.g. the start or the capture) is not free.

        Args:
            theta: Joint coordinates (n,).
            com: System COM (3,) [m, world].
            what: Name of the state in the message, e.g. ``"start"``.

        Raises:
            CollisionError: With the pair attaining the clearance and
                ``depth = margin - distance`` [m].
            InputError: θ or com has the wrong shape.
        """
        if self.is_free(theta, com):
            return
        worst = self.clearance(theta, com)
        raise CollisionError(what, worst.pair, self.margin - worst.distance)

    # ---------------------------------------------------------------- internals
    def proximities(self, theta: np.ndarray, com: np.ndarray, within: float) -> list[Proximity]:
        """The checked pairs closer than ``within`` [m] at (θ, com), with witness points.

        Candidates are the pairs whose bounding balls are closer than ``within``; each
        is measured as :meth:`clearance` measures it, and its witness points come from
        fcl's nearest points (or, for a penetrating pair, its contact).

        Raises:
            InputError: θ or com has the wrong shape.
        """
        self._place(theta, com)
        elements = self._elements
        centres, gaps = self._ball_gaps()
        out = []
        for (i, j), gap in zip(elements.pairs, gaps, strict=True):
            if gap >= within:
                continue
            d = self._measure(int(i), int(j))
            if d < within:
                points, normal = self._witness(int(i), int(j), d, centres)
                names = (elements.names[i], elements.names[j])
                out.append(Proximity(d, names, (int(i), int(j)), points, normal))
        return out

    def distance_gradient(self, theta: np.ndarray, com: np.ndarray, near: Proximity) -> np.ndarray:
        """Gradient (n,) [m/rad] of a pair's distance with respect to θ at (θ, com).

        ``nᵀ (J_b - J_a)`` with J the Jacobians of the witness points
        (:meth:`SpaceRobot.point_jacobian`; zero for an obstacle) and n the normal.
        """
        grad = np.zeros(self.robot.n)
        for sign, k, point in zip((-1.0, 1.0), near.elements, near.points, strict=True):
            if k < len(self._elements.geoms):
                J = self.robot.point_jacobian(theta, com, self._elements.geoms[k].frame, point)
                grad += sign * (near.normal @ J)
        return grad

    def _witness(self, i: int, j: int, d: float, centres: np.ndarray):
        """World witness points of elements i and j and the unit normal from i to j.

        fcl reports a mesh's nearest point in the mesh's own frame when the other shape
        is a sphere, and may report the two points in either order: the reading that
        matches the distance and the two bounding balls is taken.
        """
        if d <= 0.0:
            return self._contact_points(i, j, centres)
        result = fcl.DistanceResult()
        fcl.distance(self._fcl.distance[i], self._fcl.distance[j], _NEAREST, result)
        reported = [np.asarray(x, dtype=float) for x in result.nearest_points]
        best, best_cost = None, math.inf
        for first, second in (reported, reported[::-1]):
            for a in (first, self._to_world(i, first)):
                for b in (second, self._to_world(j, second)):
                    cost = (
                        abs(np.linalg.norm(b - a) - d)
                        + self._outside(i, a, centres)
                        + (self._outside(j, b, centres))
                    )
                    if cost < best_cost:
                        best, best_cost = (a, b), cost
        a, b = best
        gap = b - a
        length = np.linalg.norm(gap)
        normal = gap / length if length > 0 else _direction(centres[i], centres[j])
        return (a, b), normal

    def _contact_points(self, i: int, j: int, centres: np.ndarray):
        """Witness points and normal of an intersecting pair from fcl's contact (primitives),
        or from the element centres when fcl gives no contact (meshes)."""
        result = fcl.CollisionResult()
        fcl.collide(self._fcl.collide[i], self._fcl.collide[j], self._fcl.contact_request, result)
        if result.contacts and not (self._elements.mesh[i] or self._elements.mesh[j]):
            contact = result.contacts[0]
            normal = np.asarray(contact.normal, dtype=float)
            if self._fcl.index.get(id(contact.o1)) == j:
                normal = -normal
            if normal @ (centres[j] - centres[i]) < 0:
                normal = -normal
            half = 0.5 * contact.penetration_depth * normal
            pos = np.asarray(contact.pos, dtype=float)
            return (pos + half, pos - half), normal
        normal = _direction(centres[i], centres[j])
        return (centres[i], centres[j]), normal

    def _to_world(self, k: int, point: np.ndarray) -> np.ndarray:
        return self._placed.rotations[k] @ point + self._placed.positions[k]

    def _outside(self, k: int, point: np.ndarray, centres: np.ndarray) -> float:
        """How far [m] a point lies outside element k's bounding ball."""
        return max(float(np.linalg.norm(point - centres[k]) - self._elements.radii[k]), 0.0)

    def _states(self, thetas: np.ndarray) -> np.ndarray:
        thetas = np.asarray(thetas, dtype=float)
        if thetas.ndim != 2 or thetas.shape[1] != self.robot.n:
            raise InputError(f"thetas must have shape (N, {self.robot.n}), got {thetas.shape}")
        return thetas

    def _place(self, theta: np.ndarray, com: np.ndarray) -> None:
        """Move the robot geometry to state (θ, com) (the broadphase manager is updated
        only by the distance query that uses it, :meth:`clearance`)."""
        self._poses(theta, com, self._placed.rotations, self._placed.positions)
        for k in range(len(self._elements.geoms)):
            self._fcl.robot.move(k, self._placed.rotations[k], self._placed.positions[k])

    def _poses(
        self, theta: np.ndarray, com: np.ndarray, rotations: np.ndarray, positions: np.ndarray
    ) -> None:
        """Write the world pose of each robot element at (θ, com): oMf[link] · offset."""
        theta = np.asarray(theta, dtype=float)
        com = np.asarray(com, dtype=float)
        if theta.shape != (self.robot.n,) or com.shape != (3,):
            raise InputError(
                f"theta must have shape ({self.robot.n},) and com (3,), "
                f"got {theta.shape} and {com.shape}"
            )
        q = self.robot.configuration(theta, self.robot.base_position(theta, com))
        pin.framesForwardKinematics(self.robot.model, self._placed.data, q)
        oMf = self._placed.data.oMf
        for k, g in enumerate(self._elements.geoms):
            M = oMf[g.frame] * g.offset
            rotations[k], positions[k] = M.rotation, M.translation

    def _block_min(
        self,
        thetas: np.ndarray,
        com: np.ndarray,
        start: int,
        best: tuple[float, tuple[int, int] | None, int],
    ) -> tuple[float, tuple[int, int] | None, int]:
        """Fold the states ``start, start + 1, ...`` into ``best`` = (distance, pair, state).

        Leaves the robot's fcl objects at mixed states: every other query
        places them first.
        """
        elements, placed = self._elements, self._placed
        count, m = len(thetas), len(elements.geoms)
        rotations = np.broadcast_to(placed.rotations, (count, *placed.rotations.shape)).copy()
        positions = np.broadcast_to(placed.positions, (count, *placed.positions.shape)).copy()
        for c, theta in enumerate(thetas):
            self._poses(theta, com, rotations[c], positions[c])
        rotations = np.ascontiguousarray(rotations.transpose(1, 0, 2, 3))  # element-major
        positions = np.ascontiguousarray(positions.transpose(1, 0, 2))
        bounds = _PairBounds(
            elements.pairs,
            elements.centres,
            elements.radii,
            elements.allowance,
            rotations,
            positions,
        )
        heap = [(float(row.min()), p) for p, row in enumerate(bounds.lower)]
        heapq.heapify(heap)
        distance, pair, sample = best
        while heap:
            bound, p = heapq.heappop(heap)
            if bound > 0.0 and bound >= distance:
                break  # the least bound: nothing left can be closer
            c = int(np.argmin(bounds.lower[p]))
            i, j = (int(k) for k in elements.pairs[p])
            for k in (i, j):
                if k < m:
                    self._fcl.robot.move(k, rotations[k, c], positions[k, c])
            d = self._measure(i, j)
            bounds.record(p, c, d)
            if d < distance or (d == distance and start + c < sample):
                distance, pair, sample = d, (i, j), start + c
            heapq.heappush(heap, (float(bounds.lower[p].min()), p))
        return distance, pair, sample

    def _free(self) -> bool:
        """Whether the placed state is free: no checked pair closer than the margin.

        Only the checked pairs whose bounding balls come within the margin are tested,
        one by one: with no margin by a collision query, with one by a collision query
        of the shapes grown by margin/2, measuring the pairs that touch. (A broadphase
        manager tests every pair whose boxes overlap, the adjacent links' too, whose
        mesh-mesh contacts were most of a UR5 search, and skips the unchecked ones only
        after the narrow phase.)
        """
        objects = self._fcl
        for i, j in self._ball_candidates(self.margin):
            result = fcl.CollisionResult()
            if self.margin == 0.0:
                if fcl.collide(objects.collide[i], objects.collide[j],
                               objects.collision_request, result):  # fmt: skip
                    return False
            elif fcl.collide(objects.grown[i], objects.grown[j], objects.collision_request,
                             result) and self._closer_than_margin(i, j):  # fmt: skip
                return False
        return True

    def _ball_candidates(self, within: float) -> np.ndarray:
        """The checked pairs (C, 2) whose bounding balls at the placed state are closer
        than ``within`` [m] (with :data:`_BOUND_SLACK`): the only ones that can be."""
        _, gaps = self._ball_gaps()
        return self._elements.pairs[gaps < within + _BOUND_SLACK]

    def _ball_gaps(self) -> tuple[np.ndarray, np.ndarray]:
        """At the placed state: every element's ball centre (E, 3) [m, world], and every
        checked pair's distance between the balls (P,) [m], a lower bound on the pair's."""
        elements, placed = self._elements, self._placed
        centres = (
            placed.positions + np.matmul(placed.rotations, elements.centres[:, :, None])[..., 0]
        )
        i, j = elements.pairs[:, 0], elements.pairs[:, 1]
        gaps = np.linalg.norm(centres[i] - centres[j], axis=1) - elements.radii[i]
        return centres, gaps - elements.radii[j]

    def _signed_distance(self, i: int, j: int, d: float | None = None) -> float:
        """Signed distance [m] of elements i and j; ``d``: fcl's distance of their collide objects.

        The collision query decides whether the pair intersects and gives a
        primitive pair's depth; a separated pair with a box is measured on the
        triangles.
        """
        objects, mesh = self._fcl, self._elements.mesh
        contact = fcl.CollisionResult()
        if fcl.collide(objects.collide[i], objects.collide[j], objects.contact_request, contact):
            depth = 0.0 if mesh[i] or mesh[j] else contact.contacts[0].penetration_depth
            return -max(depth, CONTACT_DEPTH)
        if d is None or self._elements.refine[i][j]:
            d = fcl.distance(objects.distance[i], objects.distance[j], objects.distance_request)
        return max(d, 0.0)

    def _measure(self, i: int, j: int) -> float:
        """Signed distance [m] of elements i and j as :meth:`clearance`'s callback measures it."""
        d = None
        if not self._elements.refine[i][j]:
            d = fcl.distance(self._fcl.collide[i], self._fcl.collide[j], self._fcl.distance_request)
        return self._signed_distance(i, j, d)

    def _raise_kept(self) -> None:
        """Raise what a callback of the query that just returned raised (see _keeps_exception)."""
        if self._query.raised is not None:
            raised, self._query.raised = self._query.raised, None
            raise raised

    @_keeps_exception(stop=(True, 0.0))
    def _distance_callback(self, o1, o2, _data) -> tuple[bool, float]:
        # The distance query identifies the objects (python-fcl hands over wrappers).
        result = fcl.DistanceResult()
        d = fcl.distance(o1, o2, self._fcl.distance_request, result)
        i, j = self._fcl.index[id(result.o1)], self._fcl.index[id(result.o2)]
        if self._elements.checked[i][j]:
            d = self._signed_distance(i, j, d)
            if d < self._query.best:
                self._query.best, self._query.best_pair = d, (i, j)
        return False, max(self._query.best, _PRUNE_FLOOR)

    def _closer_than_margin(self, i: int, j: int) -> bool:
        """Whether elements i and j are closer than the margin at the placed state.

        Within :meth:`first_collision` (``_recent`` not None) a pair without a
        cylinder that was measured at an earlier state of the sequence is not
        measured again while its motion bound (:class:`_PairBounds`) still
        proves it at least the margin apart: fcl's distances of such pairs are
        exact to round-off, so the answer is the one measuring would give.
        """
        if self._query.recent is None:
            return self._signed_distance(i, j) < self.margin
        elements = self._elements
        p = elements.pair_index[min(i, j), max(i, j)]
        lo, hi = elements.pairs[p]
        R, x = self._placed.rotations, self._placed.positions
        w = x[[lo, hi]] + np.matmul(R[[lo, hi]], elements.centres[[lo, hi], :, None])[..., 0]
        frames = _pair_frames(R[lo], x[lo], w[0], R[hi], x[hi], w[1])
        last = self._query.recent.get(p)
        if last is not None and elements.allowance[p] == 0.0:
            gap = last[0] - _moved(frames, last[1], elements.radii[lo], elements.radii[hi])
            if gap - _BOUND_SLACK >= self.margin:
                return False
        d = self._signed_distance(i, j)
        self._query.recent[p] = (d, frames)
        return d < self.margin

    def __repr__(self) -> str:
        return (
            f"CollisionModel({self.robot.urdf_path.name!r}, {len(self._elements.geoms)} elements, "
            f"{len(self.checked_pairs)} self pairs, {len(self.obstacle_names)} obstacles, "
            f"margin={self.margin:g} m)"
        )


def _checked_bodies(
    urdf: UrdfGeometry,
    body: dict[str, int],
    ignore_pairs: Sequence[tuple[str, str]],
    urdf_name: str,
) -> set[tuple[int, int]]:
    """Pairs of rigid bodies to check: all, but those joined by a joint and the ignored ones.

    Raises:
        InputError: An ``ignore_pairs`` entry is not two links of the URDF.
    """
    adjacent = {
        tuple(sorted((body[j.parent], body[j.child]))) for j in urdf.joints if j.type != "fixed"
    }
    ignored = set()
    for pair in ignore_pairs:
        if len(pair) != 2:
            raise InputError(f"ignore_pairs entries are [link, link] pairs, got {pair!r}")
        for link in pair:
            if link not in body:
                raise InputError(
                    f"ignore_pairs names {link!r}, which is not a link of {urdf_name}; "
                    f"links: {', '.join(body)}"
                )
        ignored.add(tuple(sorted((body[pair[0]], body[pair[1]]))))
    n_bodies = max(body.values()) + 1
    every = {(a, b) for a in range(n_bodies) for b in range(a + 1, n_bodies)}
    return every - adjacent - ignored


def _robot_geometries(
    robot: SpaceRobot,
    urdf: UrdfGeometry,
    body: dict[str, int],
    urdf_path: Path,
    roots: Sequence[Path],
) -> list[_RobotGeometry]:
    """Every ``<collision>`` element of the URDF as a shape on its link's frame.

    Raises:
        RobotError: A link is not in the model, an element has no geometry, or a
            mesh is missing, unreadable or outside ``roots``.
    """
    geometries = []
    for element in urdf.collisions:
        if not robot.model.existFrame(element.link, pin.BODY):
            raise RobotError(urdf_path.name, f"link {element.link!r} is not in the model")
        frame = robot.model.getFrameId(element.link, pin.BODY)
        shape = _urdf_shape(element.shape, element.link, urdf_path, roots)
        offset = pin.SE3(element.origin[:3, :3].copy(), element.origin[:3, 3].copy())
        geometries.append(_RobotGeometry(shape, element.link, body[element.link], frame, offset))
    return geometries


#: fcl request for the nearest points of a pair.
_NEAREST = fcl.DistanceRequest(enable_nearest_points=True)


def _direction(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unit vector from a to b (x if they coincide)."""
    gap = b - a
    length = np.linalg.norm(gap)
    return gap / length if length > 0 else np.array([1.0, 0.0, 0.0])


def _rigid_bodies(urdf: UrdfGeometry) -> dict[str, int]:
    """Rigid body index of every link: links joined by fixed joints share one."""
    parent = {link: link for link in urdf.links}

    def root(name: str) -> str:
        while parent[name] != name:
            name = parent[name]
        return name

    for joint in urdf.joints:
        if joint.type == "fixed":
            parent[root(joint.child)] = root(joint.parent)
    index: dict[str, int] = {}
    body = {}
    for link in urdf.links:
        body[link] = index.setdefault(root(link), len(index))
    return body


def _urdf_shape(shape: UrdfShape, link: str, urdf_path: Path, roots: Sequence[Path]) -> _Shape:
    """fcl shape of a URDF ``<geometry>``."""
    if shape.kind != "mesh":
        return _primitive(shape.kind, shape.size)
    path = _resolve_mesh(shape.filename, link, urdf_path, roots)
    scale = 1.0 if shape.scale is None else shape.scale
    vertices, faces = _load_mesh(path, link)
    vertices = vertices * np.asarray(scale, dtype=float)
    bvh = _bvh(vertices, faces)
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    centre = (low + high) / 2
    radius = float(np.linalg.norm(vertices - centre, axis=1).max())
    return _Shape("mesh", high - low, centre, radius, bvh, bvh)


#: A unit box's corners, x slowest (trimesh's order), and its 12 triangles, outward.
_BOX_CORNERS = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)]) - 0.5
_BOX_TRIANGLES = np.array(
    [[1, 3, 0], [4, 1, 0], [0, 3, 2], [2, 4, 0], [1, 7, 3], [5, 1, 4],
     [5, 7, 1], [3, 7, 2], [6, 4, 2], [2, 7, 6], [6, 5, 4], [7, 5, 6]]
)  # fmt: skip


def _primitive(kind: str, size: np.ndarray) -> _Shape:
    """A box (full extents), sphere ([r]) or cylinder ([r, length]) [m]."""
    if kind == "box":  # primitive for collisions, triangles for distances
        distance = _bvh(_BOX_CORNERS * size, _BOX_TRIANGLES)
        radius = float(np.linalg.norm(size)) / 2
        return _Shape(kind, size, np.zeros(3), radius, fcl.Box(*size), distance)
    if kind == "sphere":
        primitive, radius = fcl.Sphere(size[0]), float(size[0])
    else:
        primitive, radius = fcl.Cylinder(*size), math.hypot(size[0], size[1] / 2)
    return _Shape(kind, size, np.zeros(3), radius, primitive, primitive)


def _resolve_mesh(filename: str, link: str, urdf_path: Path, roots: Sequence[Path]) -> Path:
    """Absolute path of a mesh below the URDF's folder or a package folder.

    ``roots[0]`` is the URDF's folder, the others the package folders.
    """
    allowed = ", ".join(str(r) for r in roots)
    where = f"link {link!r}: collision mesh {filename!r}"
    if filename.startswith("package://"):
        relative = filename[len("package://") :]
        if len(roots) == 1:
            raise RobotError(
                urdf_path.name,
                f"{where} needs a package folder; pass package_dirs (allowed folders: {allowed})",
            )
        candidates = [root / relative for root in roots[1:]]
    else:
        name = unquote(filename[len("file://") :]) if filename.startswith("file://") else filename
        candidates = [roots[0] / name]  # an absolute name replaces the folder
    for candidate in candidates:
        resolved = candidate.resolve()
        if not any(resolved.is_relative_to(root) for root in roots):
            raise RobotError(
                urdf_path.name,
                f"{where} resolves to {resolved}, outside the allowed folders ({allowed}); "
                f"move the mesh below one of them or add its package folder to package_dirs",
            )
        if resolved.is_file():
            return resolved
    looked = ", ".join(str(c.resolve()) for c in candidates)
    raise RobotError(
        urdf_path.name, f"{where} not found (looked at {looked}; allowed folders: {allowed})"
    )


def _load_mesh(path: Path, link: str) -> tuple[np.ndarray, np.ndarray]:
    """The mesh file's vertices (V, 3) and triangles (F, 3), read by trimesh or from the
    per-user mesh cache (:func:`~reactionless_pin.meshes.read_mesh`: trimesh takes ~0.6 s
    to import, and only a URDF with mesh collision geometry needs it).

    Raises:
        RobotError: The file cannot be read or has no triangles.
    """
    try:
        vertices, faces = read_mesh(path)
    except Exception as exc:  # trimesh raises ValueError, KeyError, ... by format
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotError(
            path.name, f"collision mesh of link {link!r} cannot be read: {first}"
        ) from exc
    if len(faces) == 0:
        raise RobotError(path.name, f"collision mesh of link {link!r} has no triangles")
    return vertices, faces


def _bvh(vertices: np.ndarray, faces: np.ndarray) -> fcl.BVHModel:
    model = fcl.BVHModel()
    model.beginModel(len(faces), len(vertices))
    model.addSubModel(np.asarray(vertices, dtype=float), np.asarray(faces, dtype=np.int64))
    model.endModel()
    return model


def _obstacle(spec: ObstacleSpec, i: int) -> _Obstacle:
    """Validate one obstacle and build its fcl geometry and world pose."""

    def fail(key: str, why: str):
        raise InputError(f"obstacle {spec.name or f'obstacle{i}'!r}: {key} {why}")

    checked = check_obstacle(spec, i, fail)
    rotation = obstacle_rotation(spec)  # the given quaternion, normalised once
    return _Obstacle(
        checked.name, _primitive(checked.shape, checked.size), rotation, checked.position.copy()
    )
