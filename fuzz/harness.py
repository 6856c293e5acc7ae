"""Inputs and targets of the loader fuzzers (``fuzz/fuzz_*.py``, ``tests/test_fuzz.py``).

The contract under test: the scenario loader (:func:`load_scenario` on TOML files,
:func:`scenario_from_dict` on dicts) and the trajectory loader
(:meth:`Trajectory.load` on ``.npz`` files) either succeed, with a result that
keeps the loader's promises (finite numbers, positive limits, the ``.npz``
contract), or raise a :class:`~reactionless_pin.errors.ReactionlessError`.
Anything else (KeyError, TypeError, OverflowError, RecursionError, ...) is a
leak: :func:`check` turns it into :class:`LoaderLeak`.

Inputs start from valid files and are mutated: structurally (delete, rename,
duplicate or insert keys; change types; NaN/inf, huge and negative numbers;
wrong shapes and dtypes; deep nesting; random unicode), line by line (TOML),
inside the ``.npy`` headers of an ``.npz`` (with correct CRCs, so numpy parses
them), and byte by byte.
"""

from __future__ import annotations

import copy
import datetime as dt
import io
import math
import traceback
import warnings
import zipfile
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomllib
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import seed as hypothesis_seed
from hypothesis import strategies as st

from reactionless_pin.errors import ReactionlessError
from reactionless_pin.record import PlanRecord
from reactionless_pin.scenario import (
    BUILTIN_SCENARIOS,
    Scenario,
    load_scenario,
    scenario_from_dict,
)
from reactionless_pin.trajectory import Trajectory

# ===================================================================== targets


class LoaderLeak(AssertionError):
    """A loader raised something other than the project's own errors.

    Attributes:
        target: Which loader.
        error: The exception that escaped.
        where: ``file:line`` of the innermost frame inside reactionless_pin.
    """

    def __init__(self, target: str, error: BaseException):
        self.target = target
        self.error = error
        frames = traceback.extract_tb(error.__traceback__)
        inside = [f for f in frames if "reactionless_pin" in f.filename] or frames
        last = inside[-1]
        self.where = f"{Path(last.filename).name}:{last.lineno}" if inside else "?"
        super().__init__(
            f"{target} leaked {type(error).__name__} at {self.where}: {str(error)[:200]}"
        )

    @property
    def signature(self) -> tuple[str, str, str]:
        """(target, exception type, location): one bug, however many inputs hit it."""
        return self.target, type(self.error).__name__, self.where


def check(target: str, call: Callable[[], object], verify: Callable[[object], None]) -> str:
    """Run one loader call: ``"accepted"`` (and verified), ``"rejected"``, or raise LoaderLeak.

    Args:
        target: Name of the loader, for reports.
        call: The loader call.
        verify: Checks the promises of an accepted result (raises AssertionError).

    Raises:
        LoaderLeak: ``call`` raised anything but a ReactionlessError.
    """
    try:
        result = call()
    except ReactionlessError:
        return "rejected"
    except Exception as exc:  # the point of fuzzing: anything else is a bug
        raise LoaderLeak(target, exc) from exc
    try:
        verify(result)
    except AssertionError as exc:  # accepted, but not what the loader promises
        raise LoaderLeak(f"{target} (accepted input breaks its promise)", exc) from exc
    return "accepted"


def _finite(*arrays) -> bool:
    return all(a is None or bool(np.all(np.isfinite(np.asarray(a, float)))) for a in arrays)


def verify_scenario(sc: Scenario) -> None:
    """What an accepted scenario promises: types, finite numbers, ranges, one capture form."""
    assert isinstance(sc, Scenario)
    assert isinstance(sc.name, str) and sc.name
    cap, lim = sc.capture, sc.limits
    assert (cap.joints is None) != (cap.ee_position is None)
    assert cap.ee_velocity is None or cap.joint_velocity is None
    assert _finite(sc.start, cap.joints, cap.ee_position, cap.ee_orientation, cap.ee_velocity)
    assert _finite(cap.joint_velocity, lim.acceleration, lim.jerk, lim.velocity)
    for value in (lim.acceleration, lim.jerk, lim.velocity):
        assert value is None or np.all(np.asarray(value) > 0)
    assert all(isinstance(e, str) and e for e in sc.robot.end_effectors)
    assert len(set(sc.robot.end_effectors)) == len(sc.robot.end_effectors)
    assert sc.robot.urdf.is_file()
    for ob in sc.obstacles:
        assert ob.shape in ("box", "sphere", "cylinder")
        assert _finite(ob.size, ob.position, ob.orientation) and np.all(ob.size > 0)
        assert abs(np.linalg.norm(ob.orientation) - 1.0) < 1e-9
    assert sc.collision.margin >= 0 and math.isfinite(sc.collision.margin)
    p = sc.planner
    assert isinstance(p.seed, int) and not isinstance(p.seed, bool) and p.seed >= 0
    assert 0 < p.goal_bias <= 1 and p.goal_tolerance > 0 and p.time_limit > 0
    assert _finite(p.goal_bias, p.goal_tolerance, p.time_limit)
    assert sc.timing.duration is None or 0 < sc.timing.duration < math.inf


def verify_trajectory(traj: Trajectory) -> None:
    """What an accepted trajectory promises: the .npz contract of DESIGN.md."""
    for key in ("t", "q", "qd", "qdd", "base"):
        arr = getattr(traj, key)
        assert isinstance(arr, np.ndarray) and arr.dtype == np.float64, key
        assert np.all(np.isfinite(arr)), key
    N = traj.t.size
    assert traj.t.ndim == 1 and N >= 2 and abs(traj.t[0]) <= 1e-12
    assert np.all(np.diff(traj.t) > 0)
    assert traj.q.shape == traj.qd.shape == traj.qdd.shape == (N, len(traj.joint_names))
    assert traj.base.shape == (N, 7)
    assert all(isinstance(n, str) for n in traj.joint_names)
    assert len(set(traj.joint_names)) == len(traj.joint_names)
    assert isinstance(traj.record, PlanRecord)


def check_scenario_text(data: bytes, folder: Path) -> str:
    """Write ``data`` as a ``.toml`` file in ``folder`` and load it with load_scenario."""
    path = Path(folder) / "scenario.toml"
    path.write_bytes(data)
    return check("load_scenario", lambda: load_scenario(path), verify_scenario)


def check_scenario_dict(data: object) -> str:
    """scenario_from_dict on any Python object (a dict in the TOML layout, mutated)."""
    return check("scenario_from_dict", lambda: scenario_from_dict(data), verify_scenario)


def check_trajectory_bytes(data: bytes, folder: Path) -> str:
    """Write ``data`` as a ``.npz`` file in ``folder`` and load it with Trajectory.load."""
    path = Path(folder) / "traj.npz"
    path.write_bytes(data)
    return check("Trajectory.load", lambda: Trajectory.load(path), verify_trajectory)


# ======================================================================= seeds

#: Every key of the scenario format (DESIGN.md), for renames and insertions.
SCENARIO_KEYS = (
    "name",
    "robot",
    "start",
    "capture",
    "limits",
    "obstacles",
    "collision",
    "planner",
    "timing",
    "urdf",
    "end_effectors",
    "planar",
    "joints",
    "ee_position",
    "ee_orientation",
    "ee_velocity",
    "joint_velocity",
    "acceleration",
    "jerk",
    "velocity",
    "shape",
    "size",
    "position",
    "orientation",
    "margin",
    "ignore_pairs",
    "seed",
    "goal_bias",
    "goal_tolerance",
    "time_limit",
    "exact_start",
    "duration",
)


def seed_scenario_text() -> str:
    """planar_table1.toml with its URDF as the built-in name (resolves from any folder)."""
    text = (BUILTIN_SCENARIOS / "planar_table1.toml").read_text()
    lines = [
        'urdf = "planar_dual_arm"' if line.startswith("urdf =") else line
        for line in text.splitlines()
    ]
    return "\n".join(lines) + "\n"


def seed_scenario_dicts() -> list[dict]:
    """Valid scenarios covering every table: planar_table1 with obstacles, collision and
    timing added, and a task-space capture (ee_position, ee_orientation, joint_velocity)."""
    table1 = tomllib.loads(seed_scenario_text())
    table1["obstacles"] = [
        {"shape": "box", "size": [0.4, 0.4, 0.4], "position": [3.0, 1.0, 0.0]},
        {
            "shape": "sphere",
            "size": 0.2,
            "position": [-3.0, 1.0, 0.0],
            "orientation": [0.0, 0.0, 0.0, 1.0],
            "name": "ball",
        },
        {"shape": "cylinder", "size": [0.1, 0.5], "position": [0.0, 4.0, 0.0]},
    ]
    table1["collision"] = {"margin": 0.01, "ignore_pairs": [["base", "arm1_link1"]]}
    table1["timing"] = {"duration": 20.0}
    table1["planner"]["exact_start"] = True
    table1["limits"]["velocity"] = [1.0] * 6
    task = copy.deepcopy(table1)
    task["capture"] = {
        "ee_position": [[1.5, 1.0, 0.0], [-1.5, 1.0, 0.0]],
        "ee_orientation": [
            [0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, 0.7071067811865476, 0.7071067811865476],
        ],
        "joint_velocity": [0.0] * 6,
    }
    return [table1, task]


def seed_trajectory() -> Trajectory:
    """A valid trajectory (planar robot joint names, 25 samples, typical metadata)."""
    t = 0.01 * np.arange(25)
    phase = np.linspace(0.0, 1.0, 6)
    q = np.sin(t[:, None] + phase)
    base = np.zeros((25, 7))
    base[:, 6] = 1.0
    base[:, 0] = 0.01 * t
    meta = {
        "urdf": "planar_dual_arm",
        "planar": True,
        "limits": {"acceleration": [1.0] * 6, "jerk": [10.0] * 6, "velocity": [1.0] * 6},
        "start": q[0].tolist(),
        "seed": 0,
    }
    names = [f"joint{i}" for i in range(1, 7)]
    record = PlanRecord.from_json(meta)
    return Trajectory(t, q, np.cos(t[:, None] + phase), -q, base, names, record)


def seed_trajectory_bytes(folder: Path) -> bytes:
    """The seed trajectory as written by :meth:`Trajectory.save`."""
    return seed_trajectory().save(Path(folder) / "seed.npz").read_bytes()


# ================================================================= primitives
_TOML_CHARS = st.characters(blacklist_categories=("Cs",))  # UTF-8 encodable
_SPECIAL_FLOATS = (0.0, -0.0, 1e308, -1e308, 5e-324, -5e-324, math.nan, math.inf, -math.inf)
#: 10**400 overflows a float; 10**5000 exceeds Python's int-to-str limit (4300 digits).
_SPECIAL_INTS = (0, -1, 1, 2**31, 2**63, -(2**63) - 1, 10**20)
#: Drawn by exponent (hypothesis prints sampled values, and 10**5000 has no repr).
_HUGE_INTS = st.sampled_from((400, 5000)).flatmap(
    lambda e: st.sampled_from((1, -1)).map(lambda sign: sign * 10**e)
)
_SPECIAL_STRINGS = (
    "",
    " ",
    "planar_dual_arm",
    "box",
    "sphere",
    "arm1_ee",
    "arm2_ee",
    "base",
    "..",
    "/",
    "/dev/null",
    "~",
    "nan",
    "\x00",
    "a\x00b",
    "a" * 300,
    "é" * 200,
    "../" * 120,
    "\u202e\ufeff",
    "😀" * 5,
)
_NUMBER_LITERALS = (
    "nan",
    "-nan",
    "inf",
    "-inf",
    "+inf",
    "1e999",
    "-1e999",
    "1e-999",
    "0",
    "-0",
    "-0.0",
    "1_000",
    "0x10",
    "0o7",
    "0b1",
    "1.",
    ".5",
    "1e",
    "9" * 400,
    "-" + "9" * 400,
    "9" * 5000,
    "1979-05-27",
    "07:32:00",
    "true",
    '"1.0"',
    "[]",
    "{}",
    "[1, [2]]",
)


def _strings(toml_only: bool):
    chars = _TOML_CHARS if toml_only else st.characters()
    return st.one_of(
        st.text(chars, max_size=20),
        st.sampled_from(_SPECIAL_STRINGS),
        st.text(chars, min_size=250, max_size=400),
    )


def _scalars(toml_only: bool):
    options = [
        st.booleans(),
        st.integers(),
        st.sampled_from(_SPECIAL_INTS),
        _HUGE_INTS,
        st.floats(),
        st.sampled_from(_SPECIAL_FLOATS),
        _strings(toml_only),
        st.datetimes(),
        st.dates(),
        st.times(),
    ]
    if not toml_only:  # Python values no TOML file can hold
        options += [
            st.none(),
            st.binary(max_size=10),
            st.tuples(st.floats(), st.floats()),
            st.frozensets(st.integers(), max_size=3),
            st.complex_numbers(),
            st.sampled_from([np.float64(1.0), np.int64(3), np.nan, np.array([1.0, 2.0])]),
        ]
    return st.one_of(options)


def _keys(toml_only: bool):
    options = [st.sampled_from(SCENARIO_KEYS), st.text(_TOML_CHARS, max_size=12)]
    if not toml_only:
        options += [st.integers(), st.none(), st.tuples(st.integers()), st.floats()]
    return st.one_of(options)


def _values(toml_only: bool):
    return st.recursive(
        _scalars(toml_only),
        lambda inner: (
            st.lists(inner, max_size=5) | st.dictionaries(_keys(toml_only), inner, max_size=4)
        ),
        max_leaves=10,
    )


@dataclass(frozen=True)
class Nested:
    """``value`` wrapped ``depth`` times in lists (or one-key tables), kept flat in memory.

    The TOML writer prints it without recursion; :func:`materialise` builds the real
    nested object for the dict target.
    """

    value: object
    depth: int
    kind: str = "list"


def materialise(obj):
    """Replace every :class:`Nested` by the nested lists or dicts it stands for."""
    if isinstance(obj, Nested):
        out = materialise(obj.value)
        for _ in range(obj.depth):
            out = [out] if obj.kind == "list" else {"a": out}
        return out
    if isinstance(obj, dict):
        return {k: materialise(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [materialise(v) for v in obj]
    return obj


def _typo(key: str, draw) -> str:
    if not key:
        return "x"
    i = draw(st.integers(0, len(key) - 1))
    op = draw(st.sampled_from(("drop", "double", "swap", "upper", "space", "dash")))
    if op == "drop":
        return key[:i] + key[i + 1 :]
    if op == "double":
        return key[:i] + key[i] + key[i:]
    if op == "swap" and len(key) > 1:
        j = min(i + 1, len(key) - 1)
        chars = list(key)
        chars[i], chars[j] = chars[j], chars[i]
        return "".join(chars)
    if op == "upper":
        return key.upper()
    if op == "space":
        return key + " "
    return key.replace("_", "-")


def _nodes(obj, out=None) -> list[tuple[object, object]]:
    """Every (container, key) pair below ``obj`` (dict keys and list indices)."""
    out = [] if out is None else out
    if isinstance(obj, dict):
        for k in list(obj):
            out.append((obj, k))
            _nodes(obj[k], out)
    elif isinstance(obj, list):
        for i in range(len(obj)):
            out.append((obj, i))
            _nodes(obj[i], out)
    return out


_OPS = ("delete", "rename", "duplicate", "insert", "retype", "number", "reshape", "nest", "text")


def _mutate_once(root: dict, draw, toml_only: bool) -> None:
    nodes = _nodes(root)
    container, key = draw(st.sampled_from(nodes)) if nodes else (root, None)
    op = draw(st.sampled_from(_OPS))
    is_dict = isinstance(container, dict)
    if key is None or op == "insert":
        target = draw(st.sampled_from([root] + [c for c, _ in nodes if isinstance(c, dict)]))
        target[draw(_keys(toml_only))] = draw(_values(toml_only))
        return
    value = container[key]
    if op == "delete":
        del container[key]
    elif op == "rename" and is_dict:
        new = _typo(key, draw) if isinstance(key, str) and draw(st.booleans()) else None
        new = draw(_keys(toml_only)) if new is None else new
        container[new] = container.pop(key)
    elif op == "duplicate":
        if is_dict:  # the same value under another key (e.g. both capture forms)
            container[draw(st.sampled_from(SCENARIO_KEYS))] = copy.deepcopy(value)
        else:
            container.insert(draw(st.integers(0, len(container))), copy.deepcopy(value))
    elif op == "number" or (op == "retype" and draw(st.booleans())):
        new = draw(st.sampled_from(_SPECIAL_FLOATS + _SPECIAL_INTS) | _HUGE_INTS)
        if isinstance(value, int | float) and not isinstance(value, bool) and draw(st.booleans()):
            scale = draw(st.sampled_from((-1.0, 1e300, 1e-300, -1e300)))
            new = value * scale
        container[key] = new
    elif op == "retype":
        container[key] = draw(_values(toml_only))
    elif op == "reshape" and isinstance(value, list):
        how = draw(
            st.sampled_from(("truncate", "extend", "wrap_items", "flatten", "empty", "wrap"))
        )
        if how == "truncate":
            container[key] = value[: draw(st.integers(0, max(len(value) - 1, 0)))]
        elif how == "extend":
            container[key] = value + copy.deepcopy(value[:1]) * draw(st.integers(1, 3))
        elif how == "wrap_items":
            container[key] = [[v] for v in value]
        elif how == "flatten":
            container[key] = [x for v in value for x in (v if isinstance(v, list) else [v])]
        elif how == "empty":
            container[key] = []
        else:
            container[key] = [value]
    elif op == "nest":
        depth = draw(st.integers(1, 30) | st.integers(500, 5000))
        container[key] = Nested(value, depth, draw(st.sampled_from(("list", "table"))))
    elif op == "text":
        container[key] = draw(_strings(toml_only))


@st.composite
def mutated_scenario_dicts(draw, toml_only: bool = False) -> dict:
    """A seed scenario after 1-4 structural mutations (may contain :class:`Nested`)."""
    root = copy.deepcopy(draw(st.sampled_from(seed_scenario_dicts())))
    for _ in range(draw(st.integers(1, 4))):
        try:
            _mutate_once(root, draw, toml_only)
        except (ArithmeticError, TypeError, ValueError):  # e.g. a huge int times a float
            continue
    return root


# ----------------------------------------------------------------- TOML writer
def _toml_string(s: str) -> str:
    out = []
    for ch in s:
        code = ord(ch)
        if ch in '"\\':
            out.append("\\" + ch)
        elif code < 0x20 or code == 0x7F:
            out.append(f"\\u{code:04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _int_text(v: int) -> str:
    """Decimal digits of any int (str() refuses more than 4300 digits), in 1000-digit chunks."""
    if abs(v) < 10**1000:
        return str(v)
    chunks, rest = [], abs(v)
    while rest:
        rest, low = divmod(rest, 10**1000)
        chunks.append(low)
    text = str(chunks[-1]) + "".join(f"{c:01000d}" for c in reversed(chunks[:-1]))
    return "-" + text if v < 0 else text


def _toml_value(v) -> str:
    if isinstance(v, Nested):
        open_, close = ("[", "]") if v.kind == "list" else ("{a = ", "}")
        return open_ * v.depth + _toml_value(v.value) + close * v.depth
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return _int_text(v)
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, dt.date | dt.time):  # datetime is a date
        return v.isoformat()
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return (
            "{"
            + ", ".join(f"{_toml_string(str(k))} = {_toml_value(x)}" for k, x in v.items())
            + "}"
        )
    raise TypeError(f"no TOML form for {type(v).__name__}")


def to_toml(data: dict) -> str:
    """TOML text of a dict: one ``key = value`` line per top-level key, inline tables below."""
    return "".join(f"{_toml_string(str(k))} = {_toml_value(v)}\n" for k, v in data.items())


# ---------------------------------------------------------------- text / bytes
@st.composite
def mutated_lines(draw, text: str) -> str:
    """Delete, duplicate (duplicate keys and tables), swap, insert or edit lines."""
    lines = text.splitlines()
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(lines) - 1)) if lines else 0
        op = draw(st.sampled_from(("delete", "duplicate", "swap", "insert", "value", "cut")))
        if not lines:
            op = "insert"
        if op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(draw(st.integers(0, len(lines))), lines[i])
        elif op == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "insert":
            new = draw(
                st.sampled_from(("[robot]", "[[obstacles]]", "[limits]", "[capture.x]", "[]", "="))
                | st.builds(
                    lambda k, v: f"{k} = {v}",
                    st.sampled_from(SCENARIO_KEYS),
                    st.sampled_from(_NUMBER_LITERALS),
                )
                | st.text(_TOML_CHARS, max_size=40)
            )
            lines.insert(draw(st.integers(0, len(lines))), new)
        elif op == "value" and "=" in lines[i]:
            key = lines[i].split("=", 1)[0]
            lines[i] = f"{key}= {draw(st.sampled_from(_NUMBER_LITERALS))}"
        else:
            lines[i] = lines[i][: draw(st.integers(0, len(lines[i])))]
    return "\n".join(lines) + "\n"


@st.composite
def mutated_bytes(draw, data: bytes, max_ops: int = 8) -> bytes:
    """Flip, overwrite, insert, delete, duplicate bytes, or truncate."""
    buf = bytearray(data)
    for _ in range(draw(st.integers(1, max_ops))):
        op = draw(st.sampled_from(("flip", "set", "insert", "delete", "duplicate", "truncate")))
        i = draw(st.integers(0, max(len(buf) - 1, 0)))
        if op == "flip" and buf:
            buf[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "set" and buf:
            buf[i] = draw(st.integers(0, 255))
        elif op == "insert":
            buf[i:i] = draw(st.binary(min_size=1, max_size=8))
        elif op == "delete":
            del buf[i : i + draw(st.integers(1, 16))]
        elif op == "duplicate":
            buf[i:i] = buf[i : i + draw(st.integers(1, 16))]
        else:
            del buf[i:]
    return bytes(buf)


def scenario_texts():
    """TOML files (bytes): structured mutations written as TOML, line and byte mutations of
    planar_table1.toml, and random text and bytes."""
    seed = seed_scenario_text()
    structured = mutated_scenario_dicts(toml_only=True).map(to_toml)
    return st.one_of(
        structured.map(lambda s: s.encode("utf-8", "surrogatepass")),
        mutated_lines(seed).map(lambda s: s.encode("utf-8", "surrogatepass")),
        mutated_bytes(seed.encode()),
        structured.flatmap(lambda s: mutated_bytes(s.encode("utf-8", "surrogatepass"), 3)),
        st.text(_TOML_CHARS, max_size=200).map(str.encode),
        st.binary(max_size=200),
    )


def scenario_dicts():
    """Python objects for scenario_from_dict: mutated seeds (with values and keys no TOML
    file can hold) and random nested values, not always a dict."""
    return st.one_of(
        mutated_scenario_dicts(toml_only=False).map(materialise),
        mutated_scenario_dicts(toml_only=False).map(materialise),
        mutated_scenario_dicts(toml_only=False).map(materialise),
        _values(toml_only=False),
    )


# ================================================================ .npz inputs
_DTYPES = (
    "<f4",
    "<f2",
    ">f8",
    "<i8",
    "|i1",
    "|u1",
    "|b1",
    "<c16",
    "<U8",
    "|S8",
    "<M8[s]",
    "<m8[ms]",
    "|V8",
    [("a", "<f8")],
    object,
)


def _npy_bytes(arr: np.ndarray) -> bytes:
    out = io.BytesIO()
    np.lib.format.write_array(out, np.asanyarray(arr), allow_pickle=True)
    return out.getvalue()


def _npy_data(payload: bytes) -> bytes:
    """The data part of a .npy member (what follows its header)."""
    width = 2 if payload[6:8] == b"\x01\x00" else 4  # header length field, by version
    return payload[8 + width + int.from_bytes(payload[8 : 8 + width], "little") :]


def npz_bytes(members: list[tuple[str, bytes]]) -> bytes:
    """A stored (uncompressed) zip with these members, duplicates allowed, CRCs correct."""
    out = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # zipfile warns about duplicate names
        with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as zf:
            for name, payload in members:
                name = name.replace("\x00", "").lstrip("/") or "_"  # zipfile cannot store these
                zf.writestr(name, payload)
    return out.getvalue()


@st.composite
def _npy_header(draw, data: bytes) -> bytes:
    """A .npy member with a generated header: magic, version, length and dict text."""
    magic = draw(st.sampled_from((b"\x93NUMPY", b"\x93NUMPX", b"PK\x03\x04\x00\x00", b"")))
    version = draw(st.sampled_from((b"\x01\x00", b"\x02\x00", b"\x03\x00", b"\x09\x09")))
    descr = draw(
        st.sampled_from(("<f8", "<i4", "|b1", "<c16", "|O", "<U5", "|S3", "<M8[s]", "|V0"))
        | st.sampled_from(("[('a', '<f8')]", "'x'", "None", "1", "''", "[]"))
        | st.text(max_size=10).map(repr)
    )
    shape = draw(
        st.lists(st.integers(-2, 10**6) | st.sampled_from((10**12, 2**62, 0)), max_size=3).map(
            lambda s: repr(tuple(s))
        )
        | st.sampled_from(("()", "(-1,)", "'a'", "None", "(1.5,)", "[3]"))
    )
    order = draw(st.sampled_from(("False", "True", "0", "'no'")))
    text = f"{{'descr': {descr}, 'fortran_order': {order}, 'shape': {shape}, }}"
    text = draw(st.just(text) | st.text(max_size=60))
    header = text.encode("utf-8", "surrogatepass")
    header += b" " * ((64 - (len(magic) + len(version) + 2 + len(header) + 1) % 64) % 64) + b"\n"
    length = draw(st.just(len(header)) | st.integers(0, 2**16 - 1))
    width = 4 if version != b"\x01\x00" else 2
    length_bytes = (length % 256**width).to_bytes(width, "little")
    body = draw(st.just(data) | st.binary(max_size=64) | st.just(data[: len(data) // 2]))
    return magic + version + length_bytes + header + body


def _reshape(arr: np.ndarray, draw) -> np.ndarray:
    if arr.ndim == 0:
        return draw(st.sampled_from((arr.reshape(1), arr.reshape(1, 1), np.stack([arr, arr]))))
    how = draw(
        st.sampled_from(("T", "ravel", "row", "axis", "rows", "cols", "empty", "scalar", "tile"))
    )
    if how == "T":
        return arr.T
    if how == "ravel":
        return arr.ravel()
    if how == "row":
        return arr.reshape(1, -1)
    if how == "axis":
        return arr[None, ...]
    if how == "rows":
        return arr[: draw(st.integers(0, max(len(arr) - 1, 0)))]
    if how == "cols" and arr.ndim == 2:
        return arr[:, : draw(st.integers(0, arr.shape[1]))]
    if how == "empty":
        return arr[:0]
    if how == "scalar":
        return np.asarray(arr.ravel()[0] if arr.size else 0.0)
    return np.concatenate([arr, arr]) if arr.ndim else arr


def _values_array(arr: np.ndarray, draw) -> np.ndarray:
    out = np.array(arr, dtype=float, copy=True)
    if out.size:
        for _ in range(draw(st.integers(1, 3))):
            flat = out.reshape(-1)
            flat[draw(st.integers(0, out.size - 1))] = draw(
                st.sampled_from(_SPECIAL_FLOATS + (1e10, -1e10)) | st.floats()
            )
    return out


def _time_array(t: np.ndarray, draw) -> np.ndarray:
    t = np.asarray(t, dtype=float).ravel() if np.asarray(t).dtype.kind in "biuf" else t
    if t.ndim != 1 or t.size < 2:  # an earlier mutation broke it already
        return np.asarray(draw(st.sampled_from(([], [0.0], [0.0, 0.01]))), dtype=float)
    how = draw(st.sampled_from(("reverse", "shift", "stretch", "repeat", "tiny", "one", "jitter")))
    if how == "reverse":
        return t[::-1].copy()
    if how == "shift":
        return t + draw(st.sampled_from((1e-13, 1e-11, 1.0, -1.0)))
    if how == "stretch":
        return t * draw(st.sampled_from((1.0000002, 1.01, 2.0, -1.0, 0.0)))
    if how == "repeat":
        i = draw(st.integers(1, len(t) - 1))
        out = t.copy()
        out[i] = out[i - 1]
        return out
    if how == "tiny":
        return t * 1e-300
    if how == "one":
        return t[:1].copy()
    out = t.copy()
    out[draw(st.integers(0, len(t) - 1))] += draw(st.floats(-0.02, 0.02))
    return out


def _meta_array(draw) -> np.ndarray:
    depth = draw(st.integers(1, 200_000))
    text = draw(
        st.sampled_from(("", "null", "[]", "1", '"x"', "{", '{"a": NaN}', '{"a": Infinity}'))
        | st.just("[" * depth + "]" * depth)
        | st.just('{"a":' * depth + "1" + "}" * depth)
        | st.text(max_size=50)
    )
    form = draw(st.sampled_from(("str", "bytes", "list", "number")))
    if form == "bytes":
        return np.array(text.encode("utf-8", "surrogatepass"))
    if form == "list":
        return np.array([text, text])
    if form == "number":
        return np.array(draw(st.floats()))
    return np.array(text)


def _names_array(names: np.ndarray, draw) -> np.ndarray:
    how = draw(
        st.sampled_from(
            ("ints", "2d", "dup", "empty", "unicode", "nul", "bytes", "scalar", "count")
        )
    )
    if how == "ints":
        return np.arange(len(names))
    if how == "2d":
        return names.reshape(2, -1)
    if how == "dup":
        return np.array([names[0]] * len(names))
    if how == "empty":
        return np.array([""] * len(names))
    if how == "unicode":
        return np.array(
            draw(st.lists(st.text(min_size=1), min_size=len(names), max_size=len(names)))
        )
    if how == "nul":
        return np.array([f"{n}\x00x" for n in names])
    if how == "bytes":
        return names.astype("S")
    if how == "scalar":
        return np.array(names[0])
    return names[: draw(st.integers(0, len(names) + 2))]


def _mutate_array(arr: np.ndarray, key: str, op: str, draw) -> np.ndarray:
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")  # lossy casts and overflows are the point
        if op == "dtype":
            return arr.astype(draw(st.sampled_from(_DTYPES)))
        if op == "values":
            return _values_array(arr, draw)
        if op == "shape":
            return _reshape(arr, draw)
        if op == "special":
            special = {"t": _time_array, "joint_names": _names_array}.get(key, _values_array)
            return _meta_array(draw) if key == "meta" else special(arr, draw)
    return arr


_TRAJ_KEYS = ("t", "q", "qd", "qdd", "base", "joint_names", "meta")
_TRAJ_OPS = (
    "delete",
    "rename",
    "extra",
    "duplicate",
    "dtype",
    "values",
    "shape",
    "special",
    "header",
)


class SeedArrays(dict):
    """The arrays of a seed file (short repr: hypothesis prints strategy arguments)."""

    def __repr__(self) -> str:
        return f"SeedArrays({', '.join(self)})"


@st.composite
def mutated_npz(draw, seed: SeedArrays) -> bytes:
    """The seed's arrays after 1-4 structural mutations, written as a (maybe odd) .npz."""
    members = [[f"{k}.npy", _npy_bytes(v)] for k, v in seed.items()]
    arrays = dict(seed)
    for _ in range(draw(st.integers(1, 4))):
        key = draw(st.sampled_from(_TRAJ_KEYS))
        op = draw(st.sampled_from(_TRAJ_OPS))
        index = next((i for i, m in enumerate(members) if m[0] == f"{key}.npy"), None)
        if op == "delete" and index is not None:
            del members[index]
            continue
        if op == "rename" and index is not None:
            members[index][0] = draw(
                st.sampled_from((key, key.upper(), f"{key}.npz", f"{key}.npy.npy", f"x/{key}.npy"))
                | st.text(min_size=1, max_size=10).map(lambda s: s + ".npy")
            )
            continue
        if op == "extra":
            members.append([draw(st.text(min_size=1, max_size=8)) + ".npy", _npy_bytes(np.ones(3))])
            continue
        try:
            arr = _mutate_array(arrays[key], key, op, draw)
        except Exception:  # numpy refuses this edit of an already odd array: skip it
            continue
        payload = _npy_bytes(arr)
        if op == "header":
            payload = draw(_npy_header(_npy_data(payload)))
        arrays[key] = arr
        if op == "duplicate" or index is None:
            members.append([f"{key}.npy", payload])
        else:
            members[index][1] = payload
    return npz_bytes([(name, payload) for name, payload in members])


def trajectory_files(seed_bytes: bytes):
    """.npz files (bytes): structural mutations of the seed trajectory, byte mutations of
    the saved file and of mutated files, and random bytes (some with a zip signature)."""
    with np.load(io.BytesIO(seed_bytes), allow_pickle=False) as data:
        seed = SeedArrays({k: data[k] for k in data.files})
    structured = mutated_npz(seed)
    return st.one_of(
        structured,
        structured,
        mutated_bytes(seed_bytes),
        structured.flatmap(lambda b: mutated_bytes(b, 2)),
        st.binary(max_size=300),
        st.binary(max_size=300).map(lambda b: b"PK\x03\x04" + b),
        st.binary(max_size=300).map(lambda b: b"\x93NUMPY\x01\x00" + b),
    )


# =================================================================== campaigns
@dataclass
class Campaign:
    """Counts of one fuzzing run and the distinct leaks it found."""

    name: str
    inputs: int = 0
    outcomes: Counter = field(default_factory=Counter)
    leaks: dict = field(default_factory=dict)  # signature -> [count, first message, input]
    warnings: Counter = field(default_factory=Counter)  # (category, file:line) -> count

    def record(self, leak: LoaderLeak, data: object) -> None:
        entry = self.leaks.setdefault(leak.signature, [0, str(leak), _preview(data)])
        entry[0] += 1

    @property
    def failures(self) -> int:
        return sum(entry[0] for entry in self.leaks.values())

    def format(self) -> str:
        lines = [
            f"{self.name}: {self.inputs} inputs, {self.outcomes['accepted']} accepted, "
            f"{self.outcomes['rejected']} rejected with the project's errors, "
            f"{self.failures} failures ({len(self.leaks)} distinct)"
        ]
        for (category, where), count in sorted(self.warnings.items()):
            lines.append(f"  note: {count} inputs warned {category} at {where} (not a failure)")
        for (target, kind, where), (count, message, data) in sorted(self.leaks.items()):
            lines.append(f"  FAILURE x{count}: {target} raised {kind} at {where}")
            lines.append(f"    {message}")
            lines.append(f"    input: {data}")
        return "\n".join(lines)


def _preview(data: object, size: int = 240) -> str:
    try:
        text = repr(data)
    except (RecursionError, ValueError):  # deep nesting, or an int of > 4300 digits
        text = f"<{type(data).__name__} too deep or too large to print>"
    return text if len(text) <= size else text[:size] + f"... ({len(text)} chars)"


def run_campaign(
    name: str, strategy, target: Callable[[object], str], count: int, seed: int = 0
) -> Campaign:
    """Feed ``count`` inputs drawn from ``strategy`` to ``target``, recording every leak.

    Hypothesis generates (``max_examples = count``, generation phase only: no
    shrinking, the run goes on after a failure); ``seed`` makes it reproducible.
    """
    campaign = Campaign(name)

    @hypothesis_seed(seed)
    @settings(
        max_examples=count,
        database=None,
        deadline=None,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(strategy)
    def feed(data):
        campaign.inputs += 1
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                campaign.outcomes[target(data)] += 1
            except LoaderLeak as leak:
                campaign.record(leak, data)
        for w in {(w.category.__name__, f"{Path(w.filename).name}:{w.lineno}") for w in caught}:
            campaign.warnings[w] += 1

    feed()
    return campaign
