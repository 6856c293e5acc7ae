"""Shared fixtures: the built-in planar robot and robots written by the tests."""

from __future__ import annotations

import os

import numpy as np
import pytest

from reactionless_pin.limits import Limits
from reactionless_pin.robot import SpaceRobot

from .urdf_factory import OTHER_PLANAR, SMALL_SPATIAL, dual_arm_urdf

# Native builds of the solvers' knot functions (reactionless_pin.native) give the same
# values to the bit, but start compilers in the background: off for the tests (the
# CLI's subprocesses inherit it) unless the environment asks; tests/test_native.py
# turns them on in a cache of its own.
os.environ.setdefault("REACTIONLESS_NATIVE", "0")
# The mesh cache (reactionless_pin.meshes) likewise: off, so that the tests write
# nothing under ~/.cache; tests/test_meshes.py turns it on in a folder of its own.
os.environ.setdefault("REACTIONLESS_MESH_CACHE", "0")

#: Paper Table 1.
TABLE1_START = np.array([2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708])
TABLE1_CAPTURE = np.array([0.7854, -0.7854, 0.5236, -0.7854, 1.0472, 0.5236])
TABLE1_EE_VELOCITY = np.array([[0.01, -0.02, 0.0], [0.0, 0.015, 0.0]])


@pytest.fixture(scope="session")
def planar_robot() -> SpaceRobot:
    return SpaceRobot.from_urdf("planar_dual_arm")


@pytest.fixture(scope="session")
def planar_limits(planar_robot) -> Limits:
    return Limits.for_robot(planar_robot, 1.0, 10.0)


@pytest.fixture(scope="session")
def other_planar_urdf(tmp_path_factory):
    path = tmp_path_factory.mktemp("robots") / "other_planar.urdf"
    path.write_text(dual_arm_urdf(**OTHER_PLANAR))
    return path


@pytest.fixture(scope="session")
def spatial_urdf(tmp_path_factory):
    path = tmp_path_factory.mktemp("robots") / "small_spatial.urdf"
    path.write_text(dual_arm_urdf(**SMALL_SPATIAL))
    return path


@pytest.fixture(scope="module")
def dask_address():
    """A local Dask cluster of two worker processes; its scheduler's address."""
    distributed = pytest.importorskip("distributed")
    environment = dict(os.environ)
    try:
        cluster = distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        )
    finally:
        # LocalCluster exports OMP_NUM_THREADS=1 (and OpenBLAS', MKL's) for its workers into
        # this process too: a BLAS loaded later in the test run would then sum in another
        # order and plan other bits (tests/test_digests.py). Put the environment back.
        os.environ.clear()
        os.environ.update(environment)
    yield cluster.scheduler_address
    cluster.close()
