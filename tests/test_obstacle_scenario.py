"""Issue 3 end to end: planar_obstacle collides on the biased path; the plan does not.

The clearance of the result is re-measured independently of python-fcl and
yourdfpy: Pinocchio's own URDF geometry and coal (hpp-fcl) distances, at ten
times the sample density (cubic Hermite interpolation of the saved samples).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from reactionless_pin.pipeline import collision_model, plan_scenario
from reactionless_pin.scenario import load_scenario

coal = pytest.importorskip("coal")


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("planar_obstacle")


@pytest.fixture(scope="module")
def outcome(scenario):
    return plan_scenario(scenario)


def hermite(traj, factor):
    """Positions at ``factor`` points per sample interval (cubic Hermite of q, qd)."""
    out = []
    for j in range(len(traj.t) - 1):
        h = traj.t[j + 1] - traj.t[j]
        for s in np.arange(factor) / factor:
            h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
            h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
            out.append(
                h00 * traj.q[j]
                + h10 * h * traj.qd[j]
                + h01 * traj.q[j + 1]
                + h11 * h * traj.qd[j + 1]
            )
    out.append(traj.q[-1])
    return np.array(out)


def coal_min_distance(robot, scenario, thetas, com):
    """Smallest robot-obstacle distance [m] with Pinocchio + coal, independent of collision.py."""
    model = robot.model
    geom = pin.buildGeomFromUrdf(model, str(robot.urdf_path), pin.GeometryType.COLLISION)
    robot_ids = list(range(len(geom.geometryObjects)))
    for obs in scenario.obstacles:
        assert obs.shape == "sphere"
        placement = pin.SE3(pin.Quaternion(obs.orientation.reshape(4, 1)).matrix(), obs.position)
        gid = geom.addGeometryObject(
            pin.GeometryObject(obs.name, 0, placement, coal.Sphere(float(obs.size[0])))
        )
        for rid in robot_ids:
            geom.addCollisionPair(pin.CollisionPair(rid, gid))
    data = model.createData()
    gdata = pin.GeometryData(geom)
    best = np.inf
    for theta in thetas:
        q = robot.configuration(theta, robot.base_position(theta, com))
        pin.computeDistances(model, data, geom, gdata, q)
        best = min(best, min(r.min_distance for r in gdata.distanceResults))
    return best


def test_the_fully_biased_path_collides_with_the_obstacle(scenario):
    """The planar_table1 plan (100 % bias, no obstacle) runs into planar_obstacle's obstacle."""
    free = plan_scenario("planar_table1")
    collision = collision_model(scenario, free.robot)
    com = np.asarray(free.trajectory.record.com)
    hits = [k for k, th in enumerate(free.trajectory.q) if not collision.is_free(th, com)]
    assert len(hits) > 10
    assert collision.is_free(free.trajectory.q[0], com) and collision.is_free(
        free.trajectory.q[-1], com
    )


def test_the_plan_goes_around_with_the_margin(outcome, scenario):
    report = outcome.report
    assert report.ok, report.format()
    assert report.min_clearance >= scenario.collision.margin
    assert report.max_base_rate <= 1e-12 and report.max_base_rate_between <= 1e-6
    assert report.attitude_change <= 1e-5
    assert report.start_error <= 1e-9 and report.capture_error <= 1e-9
    assert outcome.plan.rejected > 0  # the obstacle did cut extensions


def test_independent_clearance_at_ten_times_the_density(outcome, scenario):
    traj = outcome.trajectory
    dense = hermite(traj, 10)
    com = np.asarray(traj.record.com)
    distance = coal_min_distance(outcome.robot, scenario, dense, com)
    # coal's sphere-box distance is exact to round-off; the margin must hold
    # between samples too (the planner checked the knots only).
    assert distance >= scenario.collision.margin - 1e-9, distance
