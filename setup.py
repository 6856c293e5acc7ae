"""Build-time layout of the package; the rest of the metadata is in pyproject.toml.

The built-in robots' source is the checkout's top-level ``robots/urdf/``. A wheel
maps that folder into the package as ``reactionless_pin/robots/`` (``package_dir``),
so that an installed toolkit finds them with ``importlib.resources``
(:func:`reactionless_pin.robot.builtin_robots_dir`); a checkout (editable install
or ``PYTHONPATH``) reads ``robots/urdf/`` in place. The built-in scenarios live in
the package already (``reactionless_pin/scenarios/``). Packages are discovered,
so a new subpackage ships without an edit here.
"""

from setuptools import find_namespace_packages, setup

ROBOTS = "reactionless_pin.robots"
PACKAGES = find_namespace_packages(include=["reactionless_pin*"], exclude=["*.__pycache__"])

setup(
    packages=[*PACKAGES, ROBOTS],
    package_dir={ROBOTS: "robots/urdf"},
    package_data={"reactionless_pin.scenarios": ["*.toml"], ROBOTS: ["*.urdf"]},
)
