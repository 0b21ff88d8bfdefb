"""Reading and writing design vectors (Eq. 10, deg) as JSON or TOML params files.

Format: an object with key `x` holding the 16 numbers a1 b1 c1 d1 ... a4 b4 c4 d4 in degrees;
optional keys `foot` ('toed' or 'flat') and `metrics` (ignored on reading), as written by
`gaitopt optimize` into DIR/best.json. A gait of a widened space (gait.space) also has key
`space` (clearance, free_cycle, stabilizer, codesign) and its extra numbers after the 16, in `names`
order; a design of the ZMP walk engine (zmp.space) has `space` {"family": "zmp", "stabilizer": ...}
and its own numbers in `names` order. A co-designed gait (codesign = "foot") carries its foot in those numbers; `foot_params` repeats
that foot in mm, N*mm/deg and g for a reader (written, not read: the numbers of `x` are the foot).
"""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

import numpy as np

from .errors import InputError, check_number, parse_user_toml, read_user_file
from .gait.functions import PARAMETER_NAMES
from .gait.space import PAPER_SPACE, GaitSpace
from .robot.foot_design import describe_foot
from .zmp.space import ZmpSpace, design_space

ALLOWED_KEYS = {"x", "foot", "metrics", "objective", "method", "seed", "verify", "names", "feasible", "space",
                "settings", "foot_params"}


def _read_mapping(path: Path, source: str = "params") -> dict:
    text = read_user_file(path, source)
    if path.suffix.lower() == ".toml":
        return parse_user_toml(text, path, source)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{source}: '{path}' is not valid JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(data, dict):
        raise InputError(f"{source}: '{path}' must hold an object with key 'x', not a {type(data).__name__}")
    return data


def gait_space_of(data: dict, source: str = "params"):
    """The design space a params mapping names (key `space`: zmp.space.design_space), the paper's by default."""
    value = data.get("space")
    if value is None:
        return PAPER_SPACE
    allowed = sorted({f.name for f in fields(GaitSpace)} | {f.name for f in fields(ZmpSpace)})
    if not isinstance(value, dict) or set(value) - set(allowed):
        raise InputError(f"{source}.space: expected a table with keys {', '.join(allowed)}")
    try:
        return design_space(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{source}.space: {exc}") from None


def design_from_mapping(data: dict, source: str = "params") -> np.ndarray:
    """Validate a mapping's `x` into a finite float array (16 numbers, deg, plus its space's extras)."""
    unknown = set(data) - ALLOWED_KEYS
    if unknown:
        raise InputError(f"{source}: unknown key '{sorted(unknown)[0]}' (allowed: x, foot, space, metrics)")
    if "x" not in data:
        raise InputError(f"{source}: missing key 'x' (the 16 numbers a1 b1 c1 d1 ... a4 b4 c4 d4, deg)")
    space = gait_space_of(data, source)
    x = design_vector(data["x"], f"{source}.x", space.names)
    try:
        space.foot_params(x)
    except ValueError as exc:  # a co-designed foot outside what the foot can be
        raise InputError(f"{source}.x: {exc}") from None
    return x


def design_vector(values, field: str = "x", names: tuple = PARAMETER_NAMES) -> np.ndarray:
    """Validate a sequence of finite numbers, one per design variable in `names`, into an array."""
    if not isinstance(values, (list, tuple, np.ndarray)):
        raise InputError(f"{field}: expected a list of {len(names)} numbers, got {type(values).__name__}")
    if len(values) != len(names):
        raise InputError(f"{field}: expected {len(names)} numbers ({' '.join(names[:4])} ... {names[-1]}), "
                         f"got {len(values)}")
    return np.array([check_number(f"{field}: {name}", v) for name, v in zip(names, values)])


def load_params(path: str | Path, source: str = "params") -> tuple[np.ndarray, dict]:
    """Read a params file: (design vector, the whole mapping); `gait_space_of(mapping)` names its space.
    Errors name `source` (the flag that gave the file)."""
    data = _read_mapping(Path(path), source)
    return design_from_mapping(data, source), data


def save_params(path: str | Path, x: np.ndarray, space: GaitSpace = PAPER_SPACE, **extra) -> Path:
    """Write a params file (JSON) atomically: temp file, then rename."""
    path = Path(path)
    payload = {"x": [float(v) for v in x], "names": list(space.names), **extra}
    if not space.is_paper:
        payload["space"] = space.as_dict()
    foot = space.foot_params(x)
    if foot is not None:
        payload["foot_params"] = describe_foot(foot)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(payload, indent=2, default=float) + "\n")
    tmp.replace(path)
    return path
