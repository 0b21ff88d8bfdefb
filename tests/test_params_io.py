"""Params files (Eq. 10, deg): save then load gives back the 16 numbers and their names, and a bad
file is one InputError on one line that names what is wrong."""

import json

import numpy as np
import pytest

from gaitopt.errors import InputError
from gaitopt.params_io import load_params, save_params

#: The paper's order: a1 b1 c1 d1 (roll) ... a4 b4 c4 d4 (ankle pitch).
NAMES = ["a1", "b1", "c1", "d1", "a2", "b2", "c2", "d2", "a3", "b3", "c3", "d3", "a4", "b4", "c4", "d4"]
#: Numbers whose decimal form is long or awkward, so a lossy writer would be caught.
DESIGN = np.array([0.1, -0.2, 1 / 3, -2 / 3, 1e-17, 35.0, -25.000000000000004, 12.3456789012345678,
                   0.0, -0.0, 5e-324, 7.0, 2 ** -30, -18.5, 3.141592653589793, 40.0])


def test_save_then_load_gives_the_same_16_numbers_and_names(tmp_path):
    path = save_params(tmp_path / "best.json", DESIGN, foot="flat", metrics={"forward_mm": 301.25})
    x, data = load_params(path)
    assert x.dtype == np.float64 and x.shape == (16,)
    assert x.tobytes() == DESIGN.tobytes()  # bit for bit, signs of zero included
    assert data["names"] == NAMES and data["foot"] == "flat" and data["metrics"] == {"forward_mm": 301.25}
    assert [p.name for p in tmp_path.iterdir()] == ["best.json"]  # the temp file was renamed, not left


def test_a_toml_file_with_the_same_numbers_loads_the_same(tmp_path):
    path = tmp_path / "gait.toml"
    path.write_text("foot = \"toed\"\nx = [" + ", ".join(repr(float(v)) for v in DESIGN) + "]\n")
    x, data = load_params(path)
    assert x.tobytes() == DESIGN.tobytes() and data["foot"] == "toed"


def test_integers_are_numbers_too(tmp_path):
    path = tmp_path / "ints.json"
    path.write_text(json.dumps({"x": list(range(16))}))
    assert load_params(path)[0].tolist() == [float(k) for k in range(16)]


ROW = ["0"] * 16


def with_entry(k, text):
    """The JSON of a params file whose k-th number is `text`."""
    row = list(ROW)
    row[k] = text
    return '{"x": [' + ", ".join(row) + "]}"


BAD = {
    # name: (file name, content or None for a missing file, words the message must contain)
    "missing": ("none.json", None, ["params", "none.json", "does not exist"]),
    "malformed json": ("bad.json", '{"x": [1, 2', ["params", "not valid JSON", "line 1"]),
    "malformed toml": ("bad.toml", "x = [1, 2", ["params", "not valid TOML"]),
    "not an object": ("list.json", json.dumps([0.0] * 16), ["params", "object with key 'x'", "list"]),
    "no x": ("nox.json", json.dumps({"foot": "toed"}), ["params", "missing key 'x'"]),
    "unknown key": ("extra.json", json.dumps({"x": [0.0] * 16, "speed": 3}), ["params", "unknown key 'speed'"]),
    "x not a list": ("scalar.json", json.dumps({"x": 3.0}), ["params.x", "list of 16 numbers", "float"]),
    "15 numbers": ("short.json", json.dumps({"x": [0.0] * 15}), ["params.x", "16 numbers", "got 15"]),
    "17 numbers": ("long.json", json.dumps({"x": [0.0] * 17}), ["params.x", "got 17"]),
    "text in c2": ("text.json", with_entry(6, '"a"'), ["params.x", "c2", "not a number"]),
    "bool in a1": ("bool.json", with_entry(0, "true"), ["params.x", "a1", "not a number"]),
    "null in d4": ("null.json", with_entry(15, "null"), ["params.x", "d4", "not a number"]),
    "nan in b3": ("nan.json", with_entry(9, "NaN"), ["params.x", "b3", "not finite"]),
    "infinity in a2": ("inf.json", with_entry(4, "-Infinity"), ["params.x", "a2", "not finite"]),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_file_is_one_line_naming_the_field(tmp_path, case):
    name, content, words = BAD[case]
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    with pytest.raises(InputError) as err:
        load_params(path)
    message = str(err.value)
    assert "\n" not in message
    for word in words:
        assert word in message, (word, message)


def test_a_directory_or_undecodable_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        load_params(tmp_path)
    binary = tmp_path / "binary.json"
    binary.write_bytes(b"\xff\xfe\x00\x81" * 10)
    with pytest.raises(InputError, match="cannot read"):
        load_params(binary)
