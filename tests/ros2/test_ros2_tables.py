"""The ROS 2 side's tables and files: topics in docs/foxglove.md, the shipped Foxglove layout, the schemas."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from pinswarm.ros2 import topics as tp
from pinswarm.ros2.layout import LAYOUT_FILE, layout, layout_text, layout_topics
from pinswarm.ros2.msgdefs import FIELDS, dependencies, schema_text

DOC = Path(__file__).resolve().parents[2] / "docs" / "foxglove.md"


def test_the_topic_table_in_the_docs_is_topics():
    documented = re.findall(r"^\| `([^`]+)` \| `([^`]+)` \|", DOC.read_text(), flags=re.M)
    assert documented == [(t.name, t.type) for t in tp.TOPICS], "docs/foxglove.md must list exactly TOPICS"
    assert all(t.type in FIELDS for t in tp.TOPICS)
    assert tp.topic_of("/swarm/group_12/agents").name == tp.GROUP_AGENTS
    assert tp.topic_of("/swarm/group_x/agents") is None


def test_the_shipped_layout_is_the_built_one_and_names_only_our_topics():
    assert LAYOUT_FILE.read_text() == layout_text(), "rewrite it: python -m pinswarm.ros2.layout"
    doc = json.loads(LAYOUT_FILE.read_text())
    assert doc == layout()
    names = layout_topics(doc)
    assert tp.AGENTS in names and tp.ROSOUT in names and tp.OBSTACLES in names
    for name in names:
        assert tp.topic_of(name) is not None, name
    for ref in (doc["layout"]["first"], doc["layout"]["second"]["second"]):
        assert ref in doc["configById"]
    assert doc["configById"]["3D!pinswarm-map"]["followTf"] == tp.MAP_FRAME


def test_schemas_carry_every_nested_type_and_decode_roundtrip():
    dynamic = pytest.importorskip("mcap_ros2._dynamic")
    from pinswarm.ros2.cdr import Encoder

    text = schema_text(tp.MARKER_ARRAY)
    for dep in dependencies(tp.MARKER_ARRAY):
        pkg, _, name = dep.partition("/msg/")
        assert f"MSG: {pkg}/{name}\n" in text
    enc = Encoder()
    msg = {
        "header": {"stamp": {"sec": 3, "nanosec": 20}, "frame_id": "map"},
        "poses": [{"position": {"x": 1.5}}],
    }
    data = enc.encode(tp.POSE_ARRAY, msg)
    back = dynamic.generate_dynamic(tp.POSE_ARRAY, schema_text(tp.POSE_ARRAY))[tp.POSE_ARRAY](data)
    assert back.header.stamp.sec == 3 and back.header.frame_id == "map"
    assert back.poses[0].position.x == 1.5 and back.poses[0].orientation.w == 1.0  # the msg default
