"""The Foxglove layout shipped in ``deploy/foxglove/pinswarm-layout.json`` (import it in Foxglove: Layouts,
Import from file), built here so that a test keeps the file equal to it and its topics in the table.

The map (3D panel, top view in the ``map`` frame: obstacles, bounds, goals, groups in their colours,
edges, broken edges, plans, waypoints, virtual nodes, agents with their headings), the swarm's plots
(groups, connectivity threshold, tracking error and pin effort of groups 0 and 1), the safety plots, and
the events (``/rosout``). Run ``python -m pinswarm.ros2.layout`` to rewrite the file.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from pinswarm.ros2 import topics as tp

LAYOUT_FILE = Path(__file__).resolve().parents[3] / "deploy" / "foxglove" / "pinswarm-layout.json"

MAP_TOPICS = (
    tp.BOUNDS,
    tp.OBSTACLES,
    tp.GOALS,
    tp.EDGES,
    tp.BROKEN_EDGES,
    tp.PLANS,
    tp.WAYPOINTS,
    tp.VIRTUAL_NODES,
    tp.GROUPS,
    tp.AGENTS,
)


def _series(topic: str, label: str, field: str = "data") -> dict:
    return {"value": f"{topic}.{field}", "enabled": True, "timestampMethod": "receiveTime", "label": label}


def layout() -> dict:
    """The layout document (Foxglove's layout JSON: panels by id, and their arrangement)."""
    topics = {t: {"visible": True} for t in MAP_TOPICS}
    topics[tp.AGENTS] = {
        "visible": True,
        "type": "arrow",
        "arrowScale": [0.35, 0.06, 0.06],
        "color": "#ffffffcc",
    }
    three_d = {
        "followTf": tp.MAP_FRAME,
        "followMode": "follow-none",
        "cameraState": {
            "perspective": False,
            "distance": 36,
            "phi": 0,
            "thetaOffset": 90,
            "targetOffset": [15, 7, 0],
            "target": [0, 0, 0],
            "targetOrientation": [0, 0, 0, 1],
            "fovy": 45,
            "near": 0.5,
            "far": 5000,
        },
        "scene": {"transforms": {"showLabel": False}},
        "transforms": {},
        "topics": topics,
        "layers": {
            "grid": {
                "visible": True,
                "frameLocked": True,
                "label": "Grid",
                "instanceId": "grid",
                "layerId": "foxglove.Grid",
                "size": 40,
                "divisions": 40,
                "lineWidth": 0.5,
                "color": "#248eff40",
                "position": [15, 7, -0.01],
                "rotation": [0, 0, 0],
                "order": 1,
            }
        },
    }
    plot = {"showLegend": True, "legendDisplay": "floating", "isSynced": True, "xAxisVal": "timestamp"}
    swarm = {
        **plot,
        "paths": [
            _series(tp.GROUP_COUNT, "groups"),
            _series(tp.THRESHOLD, "connectivity threshold"),
            *[_series(tp.group_topic(tp.TRACKING_ERROR, g), f"tracking error g{g} [m]") for g in (0, 1)],
            *[_series(tp.group_topic(tp.PIN_EFFORT, g), f"pin effort g{g} [m/s^2]") for g in (0, 1)],
        ],
    }
    safety = {
        **plot,
        "paths": [
            _series(tp.MIN_DISTANCE, "min inter-agent distance [m]"),
            _series(tp.D_SAFE, "d_safe [m]"),
            _series(tp.MIN_CLEARANCE, "min obstacle clearance [m]"),
            _series(tp.SAFETY_FILTERED, "agents the safety filter bound"),
        ],
    }
    return {
        "configById": {
            "3D!pinswarm-map": three_d,
            "Plot!pinswarm-swarm": swarm,
            "Plot!pinswarm-safety": safety,
            "RosOut!pinswarm-events": {"searchTerms": [], "minLogLevel": 1, "topicToRender": tp.ROSOUT},
        },
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {
            "direction": "row",
            "first": "3D!pinswarm-map",
            "second": {
                "direction": "column",
                "first": {
                    "direction": "column",
                    "first": "Plot!pinswarm-swarm",
                    "second": "Plot!pinswarm-safety",
                },
                "second": "RosOut!pinswarm-events",
                "splitPercentage": 65,
            },
            "splitPercentage": 60,
        },
    }


def layout_text() -> str:
    return json.dumps(layout(), indent=2) + "\n"


def layout_topics(doc: dict | None = None) -> set[str]:
    """Every topic the layout names (3D panel topics, plot paths, the log panel)."""
    doc = doc or layout()
    out = set()
    for cfg in doc["configById"].values():
        out |= set(cfg.get("topics", {}))
        out |= {p["value"].rsplit(".", 1)[0] for p in cfg.get("paths", [])}
        if "topicToRender" in cfg:
            out.add(cfg["topicToRender"])
    return out


if __name__ == "__main__":
    LAYOUT_FILE.parent.mkdir(parents=True, exist_ok=True)
    LAYOUT_FILE.write_text(layout_text())
    print(f"wrote {LAYOUT_FILE}", file=sys.stderr)
