"""`gaitopt log`: a walk written as a Rerun recording, read back with Rerun's own reader.

The file is opened with `rerun.chunk.RrdReader` (rerun-sdk's chunk reader), and what it holds is
compared with the same walk simulated here: entities, the time range of the timeline, the body
transforms, the CoM, the contacts and the joint series.
"""

import sys

import mujoco
import numpy as np
import pytest

from gaitopt.cli.main import main
from gaitopt.params_io import save_params
from gaitopt.problem import DEFAULT_GAIT
from gaitopt.robot import load_model
from gaitopt.robot.parameters import SIDES

rr_chunk = pytest.importorskip("rerun.chunk", reason="rerun-sdk (the 'rerun' extra; `make test` installs it)")
from gaitopt.report import recording  # noqa: E402


@pytest.fixture(scope="module")
def walk():
    from gaitopt.simulation import WalkSimulator

    return WalkSimulator("toed").walk(DEFAULT_GAIT)


@pytest.fixture(scope="module")
def written(tmp_path_factory, walk):
    """`gaitopt log RUN_DIR -o walk.rrd` of a run directory holding the default gait; its chunks by entity."""
    root = tmp_path_factory.mktemp("log")
    run = root / "run"
    run.mkdir()
    save_params(run / "best.json", DEFAULT_GAIT, foot="toed")
    out = root / "walk.rrd"
    assert main(["log", str(run), "-o", str(out), "--fps", "50"]) == 0
    reader = rr_chunk.RrdReader(out)
    assert [r.application_id for r in reader.recordings()] == ["gaitopt"]
    chunks: dict[str, list] = {}
    for chunk in reader.stream():
        chunks.setdefault(chunk.entity_path, []).append(chunk)
    return out, chunks


def column(chunks, entity, name):
    """(time s, values per row) of the time-varying chunk(s) of an entity holding component `name`."""
    times, values = [], []
    for chunk in chunks[entity]:
        batch = chunk.to_record_batch()
        if chunk.is_static or name not in batch.schema.names:
            continue
        assert chunk.timeline_names == ["time"] or "time" in chunk.timeline_names
        times += [t.total_seconds() for t in batch.column("time").to_pylist()]
        values += batch.column(name).to_pylist()
    order = np.argsort(times, kind="stable")
    return np.array(times)[order], [values[i] for i in order]


def static_names(chunks, entity):
    return {n for c in chunks[entity] if c.is_static for n in c.to_record_batch().schema.names}


def test_the_recording_holds_every_body_geom_and_series_over_the_whole_walk(written, walk):
    path, chunks = written
    model = load_model("toed")
    bodies = [model.body(b).name for b in range(1, model.nbody)]
    for body in bodies:
        t, _ = column(chunks, f"/world/robot/{body}", "Transform3D:translation")
        assert t[0] == 0.0 and t[-1] == pytest.approx(walk.duration_s) and len(t) == 241  # 50 Hz over 4.8 s
    visual = [g for g in range(model.ngeom) if model.geom_group[g] == recording.VISUAL_GROUP]
    collision = [g for g in range(model.ngeom) if model.geom_group[g] == recording.COLLISION_GROUP]
    drawn = [e for e in chunks if "/visual/" in e]
    assert len(drawn) == len(visual) == 41
    assert len([e for e in chunks if "/collision/" in e]) == len(collision)
    shapes = set().union(*(static_names(chunks, e) for e in chunks if "/visual/" in e or "/collision/" in e))
    assert {"Boxes3D:half_sizes", "Capsules3D:lengths", "Transform3D:translation"} <= shapes
    for entity in ["/world/floor", "/world/com", "/world/com_path", "/world/contact/cop",
                   "/world/contact/support_polygon", "/feet/left_normal_force", "/com/height"] + \
                  [f"/world/contact/{side}_force" for side in SIDES]:
        assert entity in chunks, entity
    for a in range(model.nu):
        joint = model.actuator(a).name
        for kind in ("commanded", "measured"):
            t, _ = column(chunks, f"/joints/{joint}/{kind}", "Scalars:scalars")
            assert len(t) == len(walk.time_s) and t[-1] == pytest.approx(4.8)


def test_the_recorded_values_are_the_walk(written, walk):
    _, chunks = written
    model = load_model("toed")
    rows = np.arange(0, len(walk.time_s), 20)  # 50 Hz at 1 ms
    # Body transforms: the torso's world position at every frame, from the walk's qpos.
    data = mujoco.MjData(model)
    torso = model.body("torso").id
    t, pos = column(chunks, "/world/robot/torso", "Transform3D:translation")
    np.testing.assert_allclose(t, walk.time_s[rows], atol=1e-9)
    for i in (0, 120, 240):
        data.qpos[:] = walk.qpos[rows[i]]
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(pos[i][0], data.xpos[torso], atol=1e-6)
    _, quat = column(chunks, "/world/robot/torso", "Transform3D:quaternion")
    for i in (0, 120, 240):  # Rerun's x y z w from MuJoCo's w x y z
        data.qpos[:] = walk.qpos[rows[i]]
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(quat[i][0], np.roll(data.xquat[torso], -1), atol=1e-6)
    # A geom's pose in its body, static: position and orientation as the model has them.
    turned = [g for g in range(model.ngeom) if model.geom_group[g] == recording.COLLISION_GROUP
              and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE and abs(model.geom_quat[g][0]) < 0.999][0]
    entity = f"/world/robot/{model.body(model.geom_bodyid[turned]).name}/collision/" + \
        (model.geom(turned).name or f"geom{turned}")
    batch = [c for c in chunks[entity] if c.is_static][0].to_record_batch()
    np.testing.assert_allclose(batch.column("Transform3D:translation").to_pylist()[0][0], model.geom_pos[turned], atol=1e-6)
    np.testing.assert_allclose(batch.column("Transform3D:quaternion").to_pylist()[0][0], np.roll(model.geom_quat[turned], -1),
                               atol=1e-6)
    assert batch.column("Capsules3D:lengths").to_pylist()[0] == [pytest.approx(2 * model.geom_size[turned][1])]
    # The robot walked: the torso ends ahead of where it started.
    assert pos[-1][0][0] - pos[0][0][0] > 0.02
    # CoM per frame.
    _, com = column(chunks, "/world/com", "Points3D:positions")
    np.testing.assert_allclose(np.array([c[0] for c in com]), walk.com_m[rows], atol=1e-6)
    # Contacts: an arrow per foot exactly while it touches, as long as its force says (1 cm per N).
    for k, side in enumerate(SIDES):
        _, arrows = column(chunks, f"/world/contact/{side}_force", "Arrows3D:vectors")
        touching = walk.contact[rows, k]
        assert [len(a) for a in arrows] == [int(c) for c in touching]
        lengths = np.array([np.linalg.norm(a[0]) for a in arrows if a])
        assert (lengths >= walk.foot_force_n[rows, k][touching] * recording.FORCE_SCALE_M_PER_N - 1e-6).all()
        assert all(a[0][2] > 0 for a in arrows if a)  # the floor pushes up
    # CoP: a point whenever a foot touches, and inside the support polygon drawn at that frame.
    _, cop = column(chunks, "/world/contact/cop", "Points3D:positions")
    _, polygons = column(chunks, "/world/contact/support_polygon", "LineStrips3D:strips")
    assert [len(p) for p in cop] == [int(np.isfinite(c).all()) for c in walk.cop_m[rows]]
    from matplotlib.path import Path as Polygon

    inside = [Polygon(np.array(s[0])[:, :2]).contains_point(p[0][:2], radius=-1e-4) or
              Polygon(np.array(s[0])[:, :2]).contains_point(p[0][:2], radius=1e-4)
              for p, s in zip(cop, polygons) if p and s]
    assert len(inside) > 200 and np.mean(inside) > 0.95
    # Joint series: commands and measured angles, deg, at every physics step.
    a = model.actuator("left_knee_pitch").id
    _, commanded = column(chunks, "/joints/left_knee_pitch/commanded", "Scalars:scalars")
    _, measured = column(chunks, "/joints/left_knee_pitch/measured", "Scalars:scalars")
    np.testing.assert_allclose([v[0] for v in commanded], np.degrees(walk.ctrl[:, a]), atol=1e-9)
    knee = list(walk.index.leg_qpos)[list(walk.index.leg_actuators).index(a)]
    np.testing.assert_allclose([v[0] for v in measured], np.degrees(walk.qpos[:, knee]), atol=1e-9)
    assert max(v[0] for v in commanded) > 30  # the knee bends


def test_log_takes_params_like_walk_and_says_what_it_wrote(tmp_path, capsys):
    params = tmp_path / "gait.json"
    save_params(params, DEFAULT_GAIT, foot="flat")
    out = tmp_path / "flat.rrd"
    assert main(["log", "--params", str(params), "-o", str(out), "--fps", "10"]) == 0
    said = capsys.readouterr().out
    assert said.startswith(f"wrote {out}: 49 3-D frames and 4801 time-series rows over 4.80 s") and "flat foot" in said
    chunks = list(rr_chunk.RrdReader(out).stream())
    paths = {c.entity_path for c in chunks}
    assert "/world/robot/left_toe1_1" not in paths  # the flat foot has no toes
    assert "/world/robot/left_foot" in paths


@pytest.mark.parametrize("argv, words", [
    (["-o", "walk.txt"], ["output:", "must end in .rrd"]),
    (["-o", "nowhere/walk.rrd"], ["output: folder", "does not exist"]),
    (["--fps", "0"], ["fps = 0", "1..1000"]),
    (["--params", "none.json"], ["does not exist"]),
])
def test_log_bad_input_is_one_line_exit_2(tmp_path, capsys, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    assert main(["log"] + argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("gaitopt: error: ")
    for word in words:
        assert word in err
    assert not list(tmp_path.glob("*.rrd"))


def test_without_rerun_sdk_log_says_how_to_install_it_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "rerun", None)  # `import rerun` now raises ImportError
    assert main(["log", "-o", str(tmp_path / "walk.rrd")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "rerun-sdk" in err and "gaitopt[rerun]" in err
    assert not (tmp_path / "walk.rrd").exists()
