"""`pinswarm export --mcap`: every message of the paper-navigation MCAP, decoded with mcap-ros2-support's
decoder, against run.npz and run.json."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest

from pinswarm.cli.main import main
from pinswarm.record import load_run
from pinswarm.ros2 import topics as tp
from pinswarm.ros2.messages import ADD, DELETE, DELETEALL
from pinswarm.ros2.msgdefs import FIELDS
from pinswarm.scenario import parse_scenario
from pinswarm.timeline import convert as cv

mcap_reader = pytest.importorskip("mcap.reader")
ros2_decoder = pytest.importorskip("mcap_ros2.decoder")


def ns_of(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


@pytest.fixture(scope="module")
def exported(nav_run, tmp_path_factory):
    run_dir, arrays, doc = nav_run
    out = tmp_path_factory.mktemp("mcap") / "nav.mcap"
    assert main(["export", str(run_dir), "--mcap", str(out)]) == 0
    by_topic = defaultdict(list)  # topic -> [(log_time, decoded)]
    with open(out, "rb") as fh:
        reader = mcap_reader.make_reader(fh, decoder_factories=[ros2_decoder.DecoderFactory()])
        header = reader.get_header()
        schemas = {}
        last = -1
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            assert message.log_time >= last, "messages are written in time order"
            last = message.log_time
            assert message.publish_time == message.log_time
            schemas[channel.topic] = (schema.name, schema.encoding, channel.message_encoding)
            by_topic[channel.topic].append((message.log_time, decoded))
    return out, header, schemas, by_topic


def test_every_channel_is_a_documented_ros2_topic(exported):
    _, header, schemas, _ = exported
    assert header.profile == "ros2"
    for topic, (name, encoding, msg_encoding) in schemas.items():
        t = tp.topic_of(topic)
        assert t is not None, f"{topic} is not in pinswarm.ros2.topics.TOPICS"
        assert name == t.type and name in FIELDS
        assert (encoding, msg_encoding) == ("ros2msg", "cdr")


def test_positions_equal_the_record_at_every_recorded_tick(nav_run, exported):
    _, arrays, doc = nav_run
    _, _, _, by_topic = exported
    sc = parse_scenario(doc["scenario"], source="run.json")
    ticks = arrays["tick"]
    times = cv.sim_time_ns(ticks, sc.dt)
    agents = by_topic[tp.AGENTS]
    assert len(agents) == len(ticks)
    for k, (log_time, msg) in enumerate(agents):
        assert log_time == times[k] == ns_of(msg.header.stamp)
        assert msg.header.frame_id == tp.MAP_FRAME
        xy = np.array([(p.position.x, p.position.y) for p in msg.poses])
        assert np.array_equal(xy, arrays["q"][k]), f"tick {ticks[k]}"
        assert all(p.position.z == 0.0 for p in msg.poses)
    # One array per group, at every tick the group has a live member: its members in id order.
    group = arrays["group"]
    per_group = {
        int(g): iter(by_topic[tp.group_topic(tp.GROUP_AGENTS, g)]) for g in np.unique(group[group >= 0])
    }
    assert set(per_group) == {0, 1}, "paper-navigation splits once"
    for k in range(len(ticks)):
        for g in sorted(set(group[k][group[k] >= 0].tolist())):
            log_time, msg = next(per_group[g])
            assert log_time == times[k]
            xy = np.array([(p.position.x, p.position.y) for p in msg.poses])
            assert np.array_equal(xy, arrays["q"][k, group[k] == g])
    for g, rest in per_group.items():
        assert next(rest, None) is None, f"group {g}: more arrays than ticks it exists"


def test_events_match_run_json(nav_run, exported):
    _, arrays, doc = nav_run
    _, _, _, by_topic = exported
    sc = parse_scenario(doc["scenario"], source="run.json")
    expected = []
    for e in sorted(doc["events"], key=lambda e: int(e["tick"])):
        text, level = cv.event_text(e)
        expected.append(
            (int(cv.sim_time_ns(max(0, e["tick"]), sc.dt)), f"pinswarm.{e['kind']}", e["kind"], text)
        )
    got = [(ns_of(m.stamp), m.name, m.function, m.msg) for _, m in by_topic[tp.ROSOUT]]
    assert got == expected and len(got) == len(doc["events"]) > 0
    assert any(name == "pinswarm.split" for _, name, _, _ in got)
    levels = {m.name: m.level for _, m in by_topic[tp.ROSOUT]}
    assert levels["pinswarm.split"] == 30 and levels["pinswarm.group_created"] == 20


def test_marker_counts_match_the_obstacles_and_groups(nav_run, exported):
    _, arrays, doc = nav_run
    _, _, _, by_topic = exported
    sc = parse_scenario(doc["scenario"], source="run.json")
    obs = sc.obstacles
    [(t0, obstacles)] = by_topic[tp.OBSTACLES]
    assert t0 == 0 and len(obstacles.markers) == obs.n_circles + obs.n_walls + obs.n_areas > 0
    circles = [m for m in obstacles.markers if m.ns == "circles"]
    assert [m.id for m in circles] == list(range(obs.n_circles))
    for m, c, r in zip(circles, obs.circle_centers, obs.circle_radii, strict=True):
        assert (m.pose.position.x, m.pose.position.y) == (c[0], c[1]) and m.scale.x == 2 * r
    group = arrays["group"]
    groups = by_topic[tp.GROUPS]
    assert len(groups) == len(arrays["tick"])
    deletes = 0
    for k, (_, msg) in enumerate(groups):
        added = [m for m in msg.markers if m.action == ADD]
        live = sorted(set(group[k][group[k] >= 0].tolist()))
        assert [m.id for m in added] == live and len(added) == cv.group_count(group[k : k + 1])[0]
        for m in added:
            xy = np.array([(p.x, p.y) for p in m.points])
            assert np.array_equal(xy, arrays["q"][k, group[k] == m.id])
            c = cv.group_rgba(m.id)
            assert round(m.color.r * 255) == (int(c) >> 24) & 255
        gone = set(group[k - 1][group[k - 1] >= 0].tolist()) - set(live) if k else set()
        assert sorted(m.id for m in msg.markers if m.action == DELETE) == sorted(gone)
        deletes += len(gone)
    # The goals: a DELETEALL then one sphere per distinct goal in force.
    _, first = by_topic[tp.GOALS][0]
    assert first.markers[0].action == DELETEALL and len(first.markers) == 2
    g = first.markers[1].pose.position
    assert (g.x, g.y) == tuple(sc.goal)
    # Edges, waypoints and the static frame are there at every tick / once.
    for topic in (
        tp.EDGES,
        tp.BROKEN_EDGES,
        tp.WAYPOINTS,
        tp.VIRTUAL_NODES,
        tp.CONNECTIVITY,
        tp.MIN_DISTANCE,
    ):
        assert len(by_topic[topic]) == len(arrays["tick"]), topic
    [(_, tf)] = by_topic[tp.TF_STATIC]
    assert tf.transforms[0].child_frame_id == tp.MAP_FRAME
    k = len(arrays["tick"]) - 1
    _, conn = by_topic[tp.CONNECTIVITY][k]
    np.testing.assert_array_equal(np.array(conn.data), arrays["metric"][k])
    assert deletes == 1  # the two groups merge again


def test_a_plan_marker_follows_each_plan_event(nav_run, exported):
    _, arrays, doc = nav_run
    _, _, _, by_topic = exported
    plans = [e for e in doc["events"] if e["kind"] in ("plan", "operator_idle")]
    assert len(by_topic[tp.PLANS]) == len(plans) > 0
    for (_, msg), e in zip(by_topic[tp.PLANS], plans, strict=True):
        [m] = msg.markers
        assert m.id == e["operator"]
        if e["kind"] == "plan":
            assert [(p.x, p.y) for p in m.points] == [tuple(w) for w in e["waypoints"]]


def test_simulate_mcap_and_the_bad_input_of_export(tmp_path, capsys):
    out, mcap = tmp_path / "run", tmp_path / "short.mcap"
    assert (
        main(
            [
                "simulate",
                "paper-navigation",
                "--duration",
                "0.5",
                "--quiet",
                "--out",
                str(out),
                "--mcap",
                str(mcap),
            ]
        )
        == 0
    )
    assert mcap.exists() and "ROS 2 messages" in capsys.readouterr().out
    with open(mcap, "rb") as fh:
        reader = mcap_reader.make_reader(fh, decoder_factories=[ros2_decoder.DecoderFactory()])
        n = sum(1 for _, ch, _, _ in reader.iter_decoded_messages() if ch.topic == tp.AGENTS)
    assert n == len(load_run(out)[0]["tick"]) > 0
    # An existing file is kept unless --force; a missing run folder or an unwritable path exits 2.
    cases = [
        (["export", str(out), "--mcap", str(mcap)], "--mcap"),
        (["export", str(tmp_path / "nothing"), "--mcap", str(tmp_path / "x.mcap")], "RUN_DIR"),
        (["export", str(tmp_path), "--mcap", str(tmp_path / "x.mcap")], "RUN_DIR"),
        (["export", str(out), "--mcap", str(tmp_path / "no" / "x.mcap")], "--mcap"),
        (["export", str(out), "--mcap", str(tmp_path)], "--mcap"),
        (["simulate", "paper-navigation", "--out", str(tmp_path / "r2"), "--mcap", "/proc/x.mcap"], "--mcap"),
    ]
    for argv, named in cases:
        assert main(argv) == 2, argv
        assert f"error: {named}" in capsys.readouterr().err, argv
    assert not (tmp_path / "r2" / "run.npz").exists() and not (tmp_path / "x.mcap").exists()
    before = mcap.read_bytes()
    assert main(["export", str(out), "--mcap", str(mcap), "--force"]) == 0
    assert mcap.read_bytes() == before  # deterministic: sim time only, no wall clock
    assert not list(tmp_path.glob(".*tmp*"))


def test_other_commands_do_not_import_mcap_or_foxglove():
    import subprocess
    import sys

    code = (
        "import sys; from pinswarm.cli.main import build_parser; build_parser(); "
        "heavy = ('mcap', 'mcap_ros2', 'foxglove', 'rerun'); "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in heavy))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60)
    assert out.stdout.strip() == "[]"
