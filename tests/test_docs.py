"""docs/: the user-facing contracts name everything the code accepts and reports.

The pages are written from the code; these tests fail when the code grows a scenario
key, a record key, a verb, a flag, a gate or a tolerance that its page does not
mention (or changes a planner default the scenario page states), so that the page is
updated with the change. They read no more than names: what the pages say of each is
for a reader to judge.
"""

from __future__ import annotations

import argparse
import re
from dataclasses import fields, is_dataclass
from pathlib import Path

import numpy as np
import pytest

from reactionless_pin.cli import VERBS, build_parser
from reactionless_pin.limits import Limits
from reactionless_pin.record import PlanRecord
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.scenario import _KEYS
from reactionless_pin.settings import OptimizeSettings, PlannerSettings
from reactionless_pin.trajectory import Trajectory
from reactionless_pin.verdict import Tolerances

from .conftest import TABLE1_START

DOCS = Path(__file__).resolve().parents[1] / "docs"
README = DOCS.parent / "README.md"
PAGES = ("scenario", "trajectory", "cli", "verdict")


def page(name: str) -> str:
    return (DOCS / f"{name}.md").read_text()


def test_readme_links_every_page_and_nothing_outside_the_repository():
    readme = README.read_text()
    for name in PAGES:
        assert f"(docs/{name}.md)" in readme, f"README.md does not link docs/{name}.md"
    assert "../shared" not in readme and "DESIGN.md" not in readme


@pytest.mark.parametrize("name", PAGES)
def test_local_links_and_images_exist(name):
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", page(name)):
        if "://" not in target:
            assert (DOCS / target).exists(), f"docs/{name}.md links {target}, which is missing"


@pytest.mark.parametrize("table", sorted(_KEYS))
def test_scenario_page_names_every_key(table):
    text = page("scenario")
    for key in _KEYS[table]:
        heading = f"[[{key}]]" if key == "obstacles" else f"[{key}]"
        assert f"`{key}`" in text or f"`{heading}`" in text, f"docs/scenario.md lacks {key!r}"


def _section_rows(heading: str) -> dict[str, str]:
    """{key: its table row} of the section ``## `[heading]` `` of docs/scenario.md."""
    text = page("scenario").split(f"## `[{heading}]`\n", 1)[1].split("\n## ", 1)[0]
    return {m.group(1): m.group(0) for m in re.finditer(r"^\| `(\w+)` \|.*$", text, re.M)}


@pytest.mark.parametrize(
    ("heading", "defaults"),
    [("planner", PlannerSettings()), ("planner.optimizer", OptimizeSettings())],
)
def test_scenario_page_states_the_planner_defaults(heading, defaults):
    rows = _section_rows(heading)
    for key in _KEYS[heading]:
        value = getattr(defaults, key)
        if is_dataclass(value):  # a nested table: its own section
            assert f"(#{heading.replace('.', '')}{key})" in rows[key]
            continue
        text = str(value).lower() if isinstance(value, bool) else f"{value:g}"
        assert f"| {text} |" in rows[key], f"docs/scenario.md: [{heading}] {key} default {text}"


def test_trajectory_page_names_every_meta_key():
    text = page("trajectory")
    keys = ["record_version"] + [
        f.metadata.get("key") or f.name for f in fields(PlanRecord) if f.name != "extra"
    ]
    missing = [key for key in keys if f"| `{key}` |" not in text]
    assert not missing, f"docs/trajectory.md lacks meta keys {missing}"


def _verbs() -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


@pytest.mark.parametrize("verb", VERBS)
def test_cli_page_has_every_verb_with_its_flags(verb):
    text = page("cli")
    heading = f"## `{verb}`"
    assert heading in text, f"docs/cli.md has no section {heading}"
    section = text.split(heading, 1)[1].split("\n## ", 1)[0]
    flags = [
        option
        for action in _verbs()[verb]._actions
        for option in action.option_strings
        if option.startswith("--") and option not in ("--help", "--debug", "--json", "--quiet")
    ]
    missing = [flag for flag in flags if f"`{flag}" not in section and f"{flag} " not in section]
    assert not missing, f"docs/cli.md, {heading}: flags {missing} are not described"


def test_verdict_page_names_every_gate_and_tolerance():
    robot = SpaceRobot.from_urdf("planar_dual_arm")
    t = np.linspace(0.0, 0.1, 11)
    traj = Trajectory.from_samples(
        t, np.tile(TABLE1_START, (t.size, 1)), robot.joint_names, robot=robot
    )
    report = traj.check(robot, limits=Limits.for_robot(robot, 1.0, 10.0))
    text = page("verdict")
    missing = [g.key for g in report.gates if f"| `{g.key}` |" not in text]
    assert not missing, f"docs/verdict.md lacks gates {missing}"
    names = [f.name for f in fields(Tolerances)]
    undocumented = [n for n in names if n not in page("trajectory")]
    assert not undocumented, f"docs/trajectory.md (meta.tolerances) lacks {undocumented}"
