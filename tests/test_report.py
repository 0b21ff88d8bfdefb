"""Figures, video, HTML report (in headless Chromium) and viewer (under Xvfb), from a small stored run.

The stored run is made here, at test time, by `gaitopt optimize`: two tiny runs (random search and
CMA-ES, 6 walks each) in a narrow box around the default gait, so most designs are feasible.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import fcntl
import io
import json
import os
import re
import select
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from html.parser import HTMLParser
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest
from PIL import Image

from gaitopt.cli.main import main
from gaitopt.gait import PARAMETER_NAMES
from gaitopt.problem.defaults import DEFAULT_GAIT
from gaitopt.report import figures
from gaitopt.report.html import write_report
from gaitopt.config import stored_config
from gaitopt.report.runs import find_runs
from gaitopt import verify
from gaitopt.simulation import WalkSimulator, walk_metrics
from gaitopt.simulation.metrics import support_margins_mm
from gaitopt.report.video import frame_count, write_video
from gaitopt.storage.walk_file import RECORDS, write_walk

BUDGET = 6
REPORT_SIZE = (320, 240)
REPORT_VIDEO_S = 1.0


@pytest.fixture(scope="module")
def runs_dir(tmp_path_factory):
    """A folder holding two stored runs (random, cmaes) of BUDGET walks each."""
    root = tmp_path_factory.mktemp("runs")
    config = root / "narrow.toml"
    config.write_text("[verify]\ndraws = 0\n[bounds]\n" + "".join(f"{n} = [{v - 0.4:.3f}, {v + 0.4:.3f}]\n"
                                             for n, v in zip(PARAMETER_NAMES, DEFAULT_GAIT)))
    for method in ("random", "cmaes"):
        rc = main(["optimize", "--objective", "paper", "--method", method, "--budget", str(BUDGET), "--workers", "serial", "--config",
                   str(config), "--out", str(root / method), "--no-report", "--no-verify", "--json"])
        assert rc == 0
    return root


@pytest.fixture(scope="module")
def recording(runs_dir):
    """The best stored design of the runs, re-simulated step by step at the setting it was searched at."""
    run, row = find_runs(runs_dir).best()
    return stored_config(run.config).problem("search").simulator().walk(row.x)


@pytest.fixture(scope="module")
def report(runs_dir):
    """The report of the two runs, with a short small video."""
    return write_report(runs_dir, width=REPORT_SIZE[0], height=REPORT_SIZE[1], video_duration_s=REPORT_VIDEO_S)


def png_size(path: Path) -> tuple[int, int]:
    """Width and height from a PNG's IHDR chunk, after checking the signature."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


# ---- the recording behind the figures ---------------------------------------------------------

def test_recording_is_the_walk_the_optimizer_scored(runs_dir, recording):
    run, row = find_runs(runs_dir).best()
    r = walk_metrics(recording)
    # The very simulation the database holds: every stored metric, exactly.
    for key, value in row.metrics.items():
        if key in r and key != "wall_s":
            assert r[key] == value or (value is None and not np.isfinite(r[key])), key
    steps = recording.settings.n_steps
    assert recording.valid_steps == steps and len(recording.time_s) == steps + 1
    # The CoP lies inside the support polygon, and the feet carry the body's weight once it stands still.
    margins = support_margins_mm(recording)
    margins = margins[np.isfinite(margins)]
    assert margins.min() > -1.0
    still = recording.time_s > 4.5
    weight = recording.total_mass_kg * figures.GRAVITY
    assert recording.foot_force_n[still].sum(axis=1).mean() == pytest.approx(weight, rel=0.03)


# ---- figures -------------------------------------------------------------------------------------

def test_figures_are_pngs_and_svgs_of_the_expected_size(report):
    folder = report.parent
    for name, (width, height) in figures.FIGURE_PX.items():
        png = folder / f"{name}.png"
        assert png_size(png) == (width, height)
        with Image.open(png) as image:
            image.verify()
        with Image.open(png) as image:
            pixels = np.asarray(image.convert("L"), dtype=float)
        assert pixels.std() > 10  # something is drawn
        root = ET.parse(folder / f"{name}.svg").getroot()
        assert root.tag.endswith("svg")


def test_convergence_figure_draws_a_line_per_run_and_the_paper_reference(runs_dir):
    runset = find_runs(runs_dir)
    fig = figures.convergence_figure(runset)
    top = fig.axes[0]
    labels = [line.get_label() for line in top.get_lines()]
    assert any(label.startswith("random") for label in labels) and any(label.startswith("cmaes") for label in labels)
    reference = [line for line in top.get_lines() if line.get_label().startswith("paper")]
    assert reference and reference[0].get_ydata()[0] == pytest.approx(-177.96)
    for run in runset.runs:
        h = run.history()
        assert len(h["n_walks"]) == BUDGET
        finite = h["objective"][np.isfinite(h["objective"])]
        assert np.all(np.diff(finite) <= 0)  # best-so-far never gets worse


# ---- video ---------------------------------------------------------------------------------------

def test_video_has_the_frames_size_and_shows_the_robot(recording, tmp_path):
    fps, seconds, size = 30, 2.0, (160, 120)
    info = write_video(recording, tmp_path / "walk.mp4", *size, fps=fps, duration_s=seconds)
    assert info.frames == frame_count(seconds, fps) == 60
    reader = imageio.get_reader(tmp_path / "walk.mp4", format="FFMPEG")
    frames = [frame for frame in reader]
    reader.close()
    assert len(frames) == 60
    assert all(f.shape == (size[1], size[0], 3) for f in frames)
    first, last = frames[0].astype(float), frames[-1].astype(float)
    assert np.abs(first - last).mean() > 1.0  # the robot moves (and the camera follows)
    # Robot in view: the same camera without the robot's geoms shows the empty floor.
    write_video(recording, tmp_path / "empty.mp4", *size, fps=fps, duration_s=2 / fps, show_robot=False)
    empty = imageio.get_reader(tmp_path / "empty.mp4", format="FFMPEG").get_data(0).astype(float)
    robot = np.abs(first - empty).max(axis=2) > 40
    assert robot.mean() > 0.02
    rows, cols = np.nonzero(robot)
    assert size[1] * 0.15 < rows.mean() < size[1] * 0.85 and size[0] * 0.25 < cols.mean() < size[0] * 0.75
    assert info.render_s_per_frame > 0


def test_video_falls_back_to_osmesa_without_egl(recording, tmp_path, monkeypatch):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setenv("__EGL_VENDOR_LIBRARY_FILENAMES", str(tmp_path / "no-egl-vendor.json"))  # glvnd finds no EGL
    info = write_video(recording, tmp_path / "walk.mp4", 64, 48, fps=10, duration_s=0.2)
    assert info.backend == "osmesa" and info.frames == 2
    assert len(imageio.mimread(tmp_path / "walk.mp4", format="FFMPEG")) == 2


def test_video_command_writes_a_gif(tmp_path, capsys):
    out = tmp_path / "walk.mp4"
    assert main(["video", "--gif", "--duration", "0.4", "--size", "64x48", "-o", str(out)]) == 0
    gif = out.with_suffix(".gif")
    assert "10 frames" in capsys.readouterr().out
    frames = imageio.mimread(gif)
    assert len(frames) == frame_count(0.4, 25) == 10 and frames[0].shape[:2] == (48, 64)


def test_video_calls_its_progress_callback_with_the_frame_counts(recording, tmp_path):
    calls = []
    info = write_video(recording, tmp_path / "walk.mp4", 32, 24, fps=10, duration_s=0.3,
                       progress=lambda done, total: calls.append((done, total)))
    assert info.frames == 3 and calls == [(1, 3), (2, 3), (3, 3)]


def test_video_command_shows_a_frames_bar_when_asked(tmp_path, capsys):
    out = tmp_path / "walk.gif"
    assert main(["video", "--duration", "0.2", "--size", "32x24", "-o", str(out)]) == 0
    assert "frame" not in capsys.readouterr().err  # stderr is not a terminal here: no bar unless asked
    assert main(["video", "--progress", "--duration", "0.2", "--size", "32x24", "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "video" in err and "5/5" in err and "frame" in err


@pytest.mark.parametrize("argv, field", [
    (["video", "--size", "640by480"], "size:"),
    (["video", "--size", "641x480"], "width:"),
    (["video", "--fps", "0"], "fps = 0"),
    (["video", "-o", "walk.avi"], "output:"),
    (["report", "/nonexistent/run"], "run_dir:"),
])
def test_bad_input_is_one_line_and_status_2(argv, field, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err


def test_video_refuses_both_a_run_and_a_params_file(runs_dir, capsys):
    assert main(["video", str(runs_dir / "random"), "--params", str(runs_dir / "random" / "best.json")]) == 2
    assert "not both" in capsys.readouterr().err


# ---- the report draws verify's nominal walk ----------------------------------------------------------

@pytest.fixture
def runs_copy(runs_dir, tmp_path):
    """A copy of the stored runs without their report, so that what a test writes there stays there."""
    root = tmp_path / "runs"
    shutil.copytree(runs_dir, root, ignore=shutil.ignore_patterns("report"))
    return root


def count_walks(monkeypatch) -> list:
    """Walks simulated from now on: WalkSimulator.run (the one path every walk takes) counted, a number per call."""
    walks = []
    run = WalkSimulator.run

    def counted(self, ctrls, *args, **kwargs):
        walks.append(len(ctrls))
        return run(self, ctrls, *args, **kwargs)

    monkeypatch.setattr(WalkSimulator, "run", counted)
    return walks


def figure_bytes(report_page: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(report_page.parent.glob("*.png")) + sorted(
        report_page.parent.glob("*.svg"))}


def test_report_draws_verify_nominal_walk_and_walks_nothing(runs_copy, monkeypatch, capsys):
    run, row = find_runs(runs_copy).best()
    problem = stored_config(run.config).problem()
    verify_json = run.directory / "verify.json"
    monkeypatch.setattr(verify, "PUSH_FORCES_N", ())  # verify in 3 walks: nominal, dt/2, other contact model
    walks = count_walks(monkeypatch)
    assert main(["verify", str(run.directory), "--draws", "0", "--factor-draws", "0", "--json", "--progress"]) == 0
    out = capsys.readouterr()
    assert sum(walks) == 3 and len(out.out.strip().splitlines()) == 1 and json.loads(out.out)["draws"] == 0
    assert "walk/s" not in out.err and "verify" not in out.err  # no bar with --json, --progress or not
    kept = verify.nominal_walk_path(verify_json, row.x)
    assert verify_json.is_file() and kept.is_file() and kept.name.startswith("verify.nominal-")
    # Other draws than the run's own ([verify] draws = 0, the default seed) are written beside, not over it.
    before = verify_json.read_bytes()
    assert main(["verify", str(run.directory), "--draws", "0", "--seed", "7", "--json"]) == 0
    capsys.readouterr()
    beside = run.directory / "verify.draws0-seed7.json"
    assert beside.is_file() and json.loads(beside.read_text())["seed"] == 7 and verify_json.read_bytes() == before
    assert kept.is_file() and verify.nominal_walk_path(beside, row.x).is_file()
    walks.clear()

    # The walk kept is the design's walk at the verify setting, to the last bit.
    rec, _, why = verify.read_nominal_walk(verify_json, problem, row.x)
    walked = problem.simulator().walk(row.x)
    assert why == "" and all(np.array_equal(getattr(rec, k), getattr(walked, k)) for k in RECORDS + ("x",))

    walks.clear()
    page = write_report(runs_copy, video=False)
    assert walks == []  # nothing walked
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "drawing verify's nominal walk" in err[0] and kept.name in err[0]
    drawn, drawn_facts = figure_bytes(page), json.loads((page.parent / "report.json").read_text())

    # A file of another design under this design's name is stale: not used, the design walked again.
    other = np.asarray(row.x, dtype=float) + 0.01
    write_walk(kept, dataclasses.replace(rec, x=other), verify.walk_identity(problem, other))
    assert main(["report", str(runs_copy), "--no-video", "--progress"]) == 0
    err = capsys.readouterr().err
    assert sum(walks) == 2  # at the verify setting, and at the search setting against the database
    lines = [line for line in err.splitlines() if "gaitopt report:" in line]
    assert len(lines) == 1 and "walking the design again" in lines[0] and "stale (another design)" in lines[0]
    assert "walk" in err.replace(lines[0], "")  # the walks bar (--progress: stderr is not a terminal here)
    # The figures are the same either way, byte for byte, and so are the numbers.
    assert figure_bytes(page) == drawn
    facts = json.loads((page.parent / "report.json").read_text())
    drop = ("wall_s",)
    assert {k: v for k, v in facts["metrics"].items() if k not in drop} == \
        {k: v for k, v in drawn_facts["metrics"].items() if k not in drop}

    # Another problem or setting, or no file at all: not used either.
    write_nominal = verify.write_nominal_walk(verify_json, problem, row.x, rec)
    halved = problem.with_settings(problem.settings.halved())
    assert verify.read_nominal_walk(verify_json, halved, row.x)[2] == "stale (another problem)"
    write_nominal.unlink()
    assert verify.read_nominal_walk(verify_json, problem, row.x)[2] == "missing"


# ---- report in headless Chromium -----------------------------------------------------------------

class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.urls = []

    def handle_starttag(self, tag, attrs):
        self.urls += [v for k, v in attrs if k in ("src", "href", "action", "poster", "srcset", "data") and v]


class Chromium:
    """Headless Chromium driven over the DevTools protocol on a pipe (fds 3 and 4)."""

    def __init__(self, width: int = 1280, height: int = 1600):
        self.profile = tempfile.mkdtemp(prefix="gaitopt-chromium-")
        ours_r, theirs_w = os.pipe()
        theirs_r, ours_w = os.pipe()

        def child_fds():
            r = fcntl.fcntl(theirs_r, fcntl.F_DUPFD, 10)
            w = fcntl.fcntl(theirs_w, fcntl.F_DUPFD, 10)
            os.dup2(r, 3)
            os.dup2(w, 4)

        args = [shutil.which("chromium"), "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--disable-default-apps", "--disable-extensions", "--mute-audio",
                "--host-resolver-rules=MAP * ~NOTFOUND", f"--user-data-dir={self.profile}",
                f"--window-size={width},{height}", "--remote-debugging-pipe", "about:blank"]
        self.proc = subprocess.Popen(args, preexec_fn=child_fds, close_fds=False, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL)
        os.close(theirs_r)
        os.close(theirs_w)
        self.rfd, self.wfd = ours_r, ours_w
        self.buffer = b""
        self.last_id = 0
        self.events: list[dict] = []
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        self.session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Runtime", "Log", "Network", "Page"):
            self.call(f"{domain}.enable", session=True)

    def _read(self, timeout_s: float = 30.0) -> dict:
        end = time.monotonic() + timeout_s
        while b"\0" not in self.buffer:
            ready, _, _ = select.select([self.rfd], [], [], max(0.0, end - time.monotonic()))
            if not ready:
                raise TimeoutError("no answer from chromium")
            chunk = os.read(self.rfd, 1 << 20)
            if not chunk:
                raise EOFError("chromium closed the pipe")
            self.buffer += chunk
        message, self.buffer = self.buffer.split(b"\0", 1)
        return json.loads(message)

    def call(self, method: str, params: dict | None = None, session: bool = False) -> dict:
        self.last_id += 1
        message = {"id": self.last_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = self.session
        os.write(self.wfd, json.dumps(message).encode() + b"\0")
        while True:
            reply = self._read()
            if reply.get("id") == self.last_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def wait_for(self, event: str, timeout_s: float = 60.0) -> None:
        end = time.monotonic() + timeout_s
        while not any(e.get("method") == event for e in self.events):
            self.events.append(self._read(max(0.1, end - time.monotonic())))

    def evaluate(self, expression: str):
        result = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True}, session=True)
        assert "exceptionDetails" not in result, result
        return result["result"].get("value")

    def close(self) -> None:
        try:
            self.call("Browser.close")
        except (EOFError, OSError, TimeoutError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self.rfd)
        os.close(self.wfd)
        shutil.rmtree(self.profile, ignore_errors=True)


def test_report_results_table_shows_the_walks_energy_and_rollover(report):
    """The table's energy rows are the metrics of the walk the report shows (report.json), formatted."""
    from gaitopt.report.html import EXTRA, _e, _num

    metrics = json.loads((report.parent / "report.json").read_text())["metrics"]
    text = report.read_text()
    table = text[text.index('<table id="results">'):]
    table = table[:table.index("</table>")]
    for key, label, _unit, digits in EXTRA:
        if key in ("work_j", "electrical_j", "cost_of_transport", "toe_spring_stored_j", "rollover_share"):
            assert f"<td class=l>{_e(label)}</td><td></td><td>{_num(metrics.get(key), digits)}</td>" in table, key
    assert metrics["electrical_j"] > metrics["work_j"] > 0.0


def test_report_page_refers_to_nothing_outside_itself(report):
    text = report.read_text()
    assert not re.search(r"(?i)\b(https?|wss?|ftp):", text)
    parser = _Links()
    parser.feed(text)
    assert parser.urls and all(u.startswith("data:") or u.startswith("#") for u in parser.urls)
    facts = json.loads((report.parent / "report.json").read_text())
    assert facts["video"]["frames"] == frame_count(REPORT_VIDEO_S, 30)
    assert (report.parent / "walk.mp4").stat().st_size > 1000


@pytest.mark.skipif(shutil.which("chromium") is None, reason="needs Debian's chromium (make system-deps installs it)")
def test_report_opens_in_chromium_without_errors_or_network(report, recording):
    browser = Chromium()
    try:
        browser.call("Page.navigate", {"url": report.resolve().as_uri()}, session=True)
        browser.wait_for("Page.loadEventFired")
        time.sleep(1.0)  # let the replay animate and the video load
        table = browser.evaluate("document.getElementById('results').innerText")
        deadline = time.time() + 20.0  # decoding the first frame can take seconds on a busy machine
        while True:
            video = browser.evaluate("(function(v){return [v.readyState, v.videoWidth, v.videoHeight, !!v.error]})"
                                     "(document.getElementById('walk-video'))")
            if video[0] >= 2 or video[3] or time.time() > deadline:
                break
            time.sleep(0.25)
        replay = browser.evaluate("[window.gaitoptReplay.frames, window.gaitoptReplay.boxes, "
                                  "window.gaitoptReplay.state.frame]")
        rect = browser.evaluate("(function(r){return [r.left, r.top, r.width, r.height]})"
                                "(document.getElementById('results').getBoundingClientRect())")
        shot = browser.call("Page.captureScreenshot", {"format": "png"}, session=True)["data"]
    finally:
        browser.close()
    problems = [e for e in browser.events if e.get("method") == "Runtime.exceptionThrown"
                or (e.get("method") == "Runtime.consoleAPICalled" and e["params"]["type"] in ("error", "warning", "assert"))
                or (e.get("method") == "Log.entryAdded" and e["params"]["entry"]["level"] in ("error", "warning"))
                or e.get("method") == "Network.loadingFailed"]
    assert not problems, problems
    urls = [e["params"]["request"]["url"] for e in browser.events if e.get("method") == "Network.requestWillBeSent"]
    assert urls and all(u.startswith(("file:", "data:")) for u in urls), [u[:60] for u in urls]
    # The table is there, with the paper's numbers beside ours.
    assert "Z_f" in table and "177.960" in table and "paper" in table
    assert f"{walk_metrics(recording)['forward_mm']:.3f}" in table
    assert video[0] >= 2 and video[1:3] == list(REPORT_SIZE) and not video[3]
    assert replay[0] == 241 and replay[1] == 41 and replay[2] > 0
    # The screenshot shows the table: its area is inside the picture and not blank.
    image = np.asarray(Image.open(io.BytesIO(base64.b64decode(shot))).convert("L"), dtype=float)
    left, top, width, height = (int(round(v)) for v in rect)
    assert width > 200 and height > 100 and top + height <= image.shape[0] and left + width <= image.shape[1]
    region = image[top:top + height, left:left + width]
    assert region.std() > 20 and (region < 100).mean() > 0.01  # dark text on a light table


# ---- viewer ----------------------------------------------------------------------------------------

@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs Debian's xvfb (make system-deps installs it)")
def test_viewer_starts_and_exits_under_xvfb(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 800x600x24", sys.executable, "-m", "gaitopt.cli.main",
                           "view", "--duration", "1.5"], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "viewer closed after" in proc.stdout
    assert "Traceback" not in proc.stderr


def test_viewer_without_display_says_so_and_points_to_video(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "no display" in lines[0] and "gaitopt video" in lines[0]


@pytest.fixture(scope="module")
def robust_run(tmp_path_factory):
    """A tiny robust run (walking required, K = 2, 2 hold-out draws) around the default gait, asked for 30
    steps in 4.8 s (it takes about 9): no evaluation meets the chance constraint."""
    root = tmp_path_factory.mktemp("robust")
    config = root / "robust.toml"
    config.write_text("[gait]\nfamily = \"paper\"\n"
                      "[robust]\nstages = [1, 2]\nholdout_top = 2\nholdout_draws = 2\n[walking]\nmin_steps = 30\n"
                      "[bounds]\n"
                      + "".join(f"{n} = [{v - 0.2:.3f}, {v + 0.2:.3f}]\n" for n, v in zip(PARAMETER_NAMES, DEFAULT_GAIT)))
    out = root / "run"
    rc = main(["optimize", "--method", "random", "--budget", "6", "--workers", "serial", "--config", str(config),
               "--out", str(out), "--no-report", "--no-verify"])
    assert rc == 0
    return out


def test_a_robust_run_with_no_chance_feasible_evaluation_is_labelled_as_what_it_is(robust_run, capsys):
    """The printed result and the report name each constraint set: Eq. 11-14 judged on the nominal walk by
    the paper's bounds, walking required on the same walk, the chance constraint on the hold-out walks;
    the banner says how the result was chosen; Fig. 5 draws the run's progress, not an empty plot."""
    capsys.readouterr()
    assert main(["optimize", "--out", str(robust_run), "--no-report", "--no-verify", "--method", "random",
                 "--budget", "6", "--workers", "serial", "--config", str(robust_run.parent / "robust.toml")]) == 0
    printed = capsys.readouterr().out
    runset = find_runs(robust_run)
    run, row = runset.best()
    assert not any(r.feasible for r in run.rows if r.status == "ok")  # the case under test
    page = write_report(robust_run, video=False)
    facts = json.loads((page.parent / "report.json").read_text())
    m = facts["metrics"]
    paper_ok = (abs(m["lateral_mm"]) <= 20 and abs(m["yaw_deg"]) <= 5 and m["samples"] == 240
                and m["com_height_mm"] >= m["start_com_height_mm"] - 25.1)
    judged = facts["judged"]
    eq = "nominal walk: Eq. 11-14 (straight, upright, no fall)"
    assert judged[eq].startswith("holds" if paper_ok else "fails")
    walking_ok = (m["steps"] >= 30 and m["air_fraction"] >= 0.5 and m["clearance_mm"] >= 5.0
                  and m["slip_mm"] <= max(max(m["forward_mm"], 0.0) / 3,
                                          min(4.0 * m["steps"], 2 * max(m["forward_mm"], 0.0) / 3)))
    assert judged["nominal walk: walking required"].startswith(
        "holds" if walking_ok else "fails")
    chance = [k for k in judged if k.startswith("hold-out: chance constraint")]
    assert len(chance) == 1 and judged[chance[0]].startswith("fails") and "of 3 feasible" in judged[chance[0]]
    assert "of 3 walks" in chance[0]
    assert "search: chance constraint" in " ".join(judged) and not any("P = 0" in k for k in judged)
    text = page.read_text()
    assert "Eq. 11-14 all hold" not in text and "smallest penalized objective" not in text
    assert "on the nominal walk and 2 hold-out draws" in facts["chosen_by"]
    assert html.escape(facts["chosen_by"]) in text
    for what in (eq, chance[0]):  # the printed table uses the report's words and values
        assert re.search(re.escape(what) + r"\s+" + re.escape(judged[what]), printed), what
    assert "feasible  " not in printed.split("how it is judged")[0]
    fig = figures.convergence_figure(runset)
    top, bottom = fig.axes[:2]
    assert "robust score" in top.get_ylabel() and "share" in bottom.get_ylabel()
    steps = [ln for ln in top.get_lines() if len(ln.get_xdata()) > 1]
    assert steps and np.nanmin(steps[0].get_ydata()) == pytest.approx(min(r.objective for r in run.rows))


def test_a_paper_run_prints_the_nominal_walks_constraints_under_their_names(runs_dir, capsys):
    """A finished paper-objective run reprints its result: Eq. 11-14 of its nominal walk, no walking row
    (the paper's problem has none), its F, no hold-out rows."""
    capsys.readouterr()
    assert main(["optimize", "--objective", "paper", "--method", "random", "--budget", str(BUDGET), "--workers",
                 "serial", "--config", str(runs_dir / "narrow.toml"), "--out", str(runs_dir / "random"),
                 "--no-report", "--no-verify"]) == 0
    printed = capsys.readouterr().out
    assert "nominal walk: Eq. 11-14 (straight, upright, no fall)" in printed
    assert "walking required" not in printed and "hold-out" not in printed
    assert "nominal walk: F = -Z_f + 1000 P (Eq. 16), mm" in printed
