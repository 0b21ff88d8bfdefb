"""Every sub-command that writes to a path it is given refuses a path it cannot write as one line on
stderr (`gaitopt: error: FIELD: ...`), exit status 2 and no traceback, before it walks or renders anything.

The output options are found in the argparse parser itself (options named -o, --out, --output, --log,
--write-*, --*-out...), so a new command's output is covered as soon as it is added; its other
required arguments go into BASE_ARGS. The paths are unwritable whoever runs the tests (root included,
so no chmod): under /proc or /sys (no new files there), under a regular file, or an existing node of
the wrong kind (a directory where a file is written, a file where a directory is).

Excluded on purpose: none. (`verify` writes RUN_DIR/verify.json or FILE.verify.json beside its input:
it has no output option, and a gait it cannot write beside is found by its inputs' checks.)
"""

import contextlib
import io
import json
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gaitopt.cli.main import build_parser, main
from gaitopt.cli.reference import subcommands

FIXTURES = Path(__file__).parent / "fixtures"

#: Option names that name a path the command writes.
OUTPUT_OPTION = re.compile(r"^(-o|--out|--output|--log|--write-[\w-]+|--[\w-]+-out(put)?|--out(put)?-[\w-]+)$")

#: (command, option) -> why it is left out of the property. Empty: every output option is covered.
EXCLUDED: dict[tuple[str, str], str] = {}

#: Each command's other required arguments, small valid values ({params}: a fixture gait's params file,
#: {frames}: its frames file), chosen so that even a command that did write would stay short.
BASE_ARGS = {
    "model": [],
    "optimize": ["--method", "random", "--budget", "2", "--workers", "serial", "--no-verify", "--no-report"],
    "report": ["--params", "{params}", "--no-video"],
    "video": ["--params", "{params}", "--size", "64x48", "--duration", "0.1"],
    "log": ["--params", "{params}", "--fps", "5"],
    "export": ["--params", "{params}"],
    "play": ["{frames}", "--dry-run"],
    "sysid": ["--make-test", "left_knee_pitch"],
    "zmp": ["--steps", "2"],
}


def output_options():
    """(command, option, kind, file name) of every output option of every sub-command: kind "dir" when
    its metavar says DIR, else "file", named with the suffix its default or metavar gives (walk.rrd)."""
    found = []
    for command, parser in subcommands(build_parser()).items():
        for action in parser._actions:
            if action.nargs == 0 or not any(OUTPUT_OPTION.match(s) for s in action.option_strings):
                continue
            option = max(action.option_strings, key=len)
            if (command, option) in EXCLUDED:
                continue
            metavar = str(action.metavar or action.dest)
            kind = "dir" if "DIR" in metavar.upper() else "file"
            suffix = Path(action.default).suffix if isinstance(action.default, str) else Path(metavar).suffix
            found.append((command, option, kind, f"out{suffix.lower()}"))
    return found


OPTIONS = output_options()
IDS = [f"{c} {o}" for c, o, _, _ in OPTIONS]


def test_the_output_options_are_found_in_the_parser():
    """The finder sees the outputs there are (so the property below is not vacuous), and every command
    with one has its other arguments in BASE_ARGS."""
    found = {(c, o) for c, o, _, _ in OPTIONS}
    assert {("model", "--write-mjcf"), ("model", "--write-urdf"), ("optimize", "--out"), ("report", "--out"),
            ("video", "--output"), ("log", "--output"), ("export", "--output"), ("play", "--log"),
            ("sysid", "--output"), ("zmp", "--out")} <= found
    assert not any(o == "--json" for _, o in found)
    missing = sorted({c for c, _ in found} - set(BASE_ARGS))
    assert not missing, f"add the other required arguments of {missing} to BASE_ARGS"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A fixture gait as a params file and as a frames file, a regular file and a directory."""
    root = tmp_path_factory.mktemp("outputs")
    gait = json.loads((FIXTURES / "fidelity_gaits.json").read_text())["gaits"]["default"]
    params = root / "gait.json"
    params.write_text(json.dumps({"x": gait}))
    frames = root / "frames.csv"
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert main(["export", "--params", str(params), "-o", str(frames)]) == 0
    regular = root / "a-file"
    regular.write_text("not a folder\n")
    (root / "a-dir").mkdir()
    return {"root": root, "params": params, "frames": frames, "file": regular, "dir": root / "a-dir"}


@pytest.fixture(scope="module", autouse=True)
def no_walks():
    """A walk simulated before the output path is checked fails the test (and keeps it short)."""
    from gaitopt.simulation import WalkSimulator

    def refuse(*args, **kwargs):
        raise AssertionError("a walk was simulated before the output path was checked")

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(WalkSimulator, "walk", refuse)
        mp.setattr(WalkSimulator, "simulate", refuse)
        yield


def cli(*argv):
    """`gaitopt ARGV...` in this process: (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse's usage errors
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def assert_refused(files, command, option, path):
    base = [a.format(**{k: str(v) for k, v in files.items()}) for a in BASE_ARGS[command]]
    code, out, err = cli(command, *base, option, path)
    field = option.lstrip("-")
    lines = err.strip().splitlines()
    assert code == 2, (command, option, path, code, err)
    assert len(lines) == 1 and "Traceback" not in err, (command, option, path, err)
    assert lines[0].startswith(f"gaitopt: error: {field}: "), (field, lines[0])
    assert not list(Path(files["root"]).glob(".gaitopt-write-test-*")), "the write probe was left behind"


CASES = ("under /proc", "under /sys", "under a file", "wrong kind")


def bad_path(files, kind: str, name: str, case: str) -> str:
    if case == "under /proc":
        return f"/proc/gaitopt-test/{name}"
    if case == "under /sys":
        return f"/sys/gaitopt-test-{name}"
    if case == "under a file":
        return str(files["file"] / name)
    return str(files["file"] if kind == "dir" else files["dir"])  # a file as a folder, a folder as a file


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("command,option,kind,name", OPTIONS, ids=IDS)
def test_each_output_refuses_each_kind_of_unwritable_path(files, command, option, kind, name, case):
    assert_refused(files, command, option, bad_path(files, kind, name, case))


#: One path component: any printable text but a separator or a line break ("." and ".." left out).
SEGMENT = st.text(st.characters(blacklist_categories=("Cs", "Cc", "Zl", "Zp"), blacklist_characters="/\\"),
                  min_size=1, max_size=8).filter(lambda s: s.strip(".") != "")


@st.composite
def unwritable(draw, name: str):
    """An unwritable path: in or under /proc or /sys (its first name made gaitopt-..., so that it is never
    a real entry there), or under a regular file ({file}, filled in by the test), at any depth, ending in
    the option's own file name or any other with its suffix."""
    root = draw(st.sampled_from(["/proc", "/sys", "{file}"]))
    parts = draw(st.lists(SEGMENT, max_size=3))
    leaf = draw(st.one_of(st.just(name), SEGMENT.map(lambda s: s + Path(name).suffix)))
    names = [*parts, leaf]
    if root != "{file}":
        names[0] = "gaitopt-" + names[0]
    return "/".join([root, *names])


@pytest.mark.parametrize("command,option,kind,name", OPTIONS, ids=IDS)
@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_unwritable_output_paths_are_one_line_and_exit_2(files, command, option, kind, name, data):
    path = data.draw(unwritable(name), label="path").replace("{file}", str(files["file"]))
    assert_refused(files, command, option, path)
