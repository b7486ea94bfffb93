"""The ROS 2 message definitions pinswarm writes, as the ``ros2msg`` schema text MCAP and Foxglove carry.

A schema is the top-level type's ``.msg`` fields followed by every type it uses, each after a line of
``=`` and ``MSG: package/Type`` (the layout ``ros2 bag record`` writes). Field order and types are the
ones of ROS 2 Humble and later (``common_interfaces``, ``rcl_interfaces``, ``geometry2``), so a ROS 2 tool
that decodes with its own compiled types reads the same bytes. Constants are left out: they are not on
the wire. Pure data, no import of ``mcap``.
"""

from __future__ import annotations

SEPARATOR = "=" * 80

# One entry per type: its fields, in wire order. Nested types are named in full (``pkg/msg/Type``).
FIELDS: dict[str, str] = {
    "builtin_interfaces/msg/Time": "int32 sec\nuint32 nanosec",
    "builtin_interfaces/msg/Duration": "int32 sec\nuint32 nanosec",
    "std_msgs/msg/Header": "builtin_interfaces/Time stamp\nstring frame_id",
    "std_msgs/msg/ColorRGBA": "float32 r\nfloat32 g\nfloat32 b\nfloat32 a",
    "std_msgs/msg/Float64": "float64 data",
    "std_msgs/msg/Int32": "int32 data",
    "std_msgs/msg/MultiArrayDimension": "string label\nuint32 size\nuint32 stride",
    "std_msgs/msg/MultiArrayLayout": "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset",
    "std_msgs/msg/Float64MultiArray": "std_msgs/MultiArrayLayout layout\nfloat64[] data",
    "geometry_msgs/msg/Point": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/msg/Vector3": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/msg/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1",
    "geometry_msgs/msg/Pose": "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation",
    "geometry_msgs/msg/PoseArray": "std_msgs/Header header\ngeometry_msgs/Pose[] poses",
    "geometry_msgs/msg/Transform": "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation",
    "geometry_msgs/msg/TransformStamped": (
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform"
    ),
    "tf2_msgs/msg/TFMessage": "geometry_msgs/TransformStamped[] transforms",
    "sensor_msgs/msg/CompressedImage": "std_msgs/Header header\nstring format\nuint8[] data",
    "visualization_msgs/msg/UVCoordinate": "float32 u\nfloat32 v",
    "visualization_msgs/msg/MeshFile": "string filename\nuint8[] data",
    "visualization_msgs/msg/Marker": "\n".join(
        [
            "std_msgs/Header header",
            "string ns",
            "int32 id",
            "int32 type",
            "int32 action",
            "geometry_msgs/Pose pose",
            "geometry_msgs/Vector3 scale",
            "std_msgs/ColorRGBA color",
            "builtin_interfaces/Duration lifetime",
            "bool frame_locked",
            "geometry_msgs/Point[] points",
            "std_msgs/ColorRGBA[] colors",
            "string texture_resource",
            "sensor_msgs/CompressedImage texture",
            "visualization_msgs/UVCoordinate[] uv_coordinates",
            "string text",
            "string mesh_resource",
            "visualization_msgs/MeshFile mesh_file",
            "bool mesh_use_embedded_materials",
        ]
    ),
    "visualization_msgs/msg/MarkerArray": "visualization_msgs/Marker[] markers",
    "rcl_interfaces/msg/Log": (
        "builtin_interfaces/Time stamp\nuint8 level\nstring name\nstring msg\nstring file\n"
        "string function\nuint32 line"
    ),
}


def short_name(full: str) -> str:
    """``geometry_msgs/msg/Pose`` -> ``geometry_msgs/Pose`` (the form used inside definitions)."""
    pkg, _, name = full.partition("/msg/")
    return f"{pkg}/{name}"


def _full_name(short: str) -> str:
    pkg, _, name = short.partition("/")
    return f"{pkg}/msg/{name}"


def dependencies(full: str) -> list[str]:
    """Every type ``full`` uses, directly or not, depth first in order of first use (``full`` excluded)."""
    out: list[str] = []

    def visit(t: str) -> None:
        for line in FIELDS[t].splitlines():
            ftype = line.split()[0].split("[")[0]
            if "/" not in ftype:
                continue
            dep = _full_name(ftype)
            if dep not in out and dep != full:
                out.append(dep)
                visit(dep)

    visit(full)
    return out


def schema_text(full: str) -> str:
    """The ``ros2msg`` schema of type ``full`` (e.g. ``geometry_msgs/msg/PoseArray``)."""
    if full not in FIELDS:
        raise KeyError(f"no message definition for {full}")
    parts = [FIELDS[full]]
    for dep in dependencies(full):
        parts.append(f"{SEPARATOR}\nMSG: {short_name(dep)}\n{FIELDS[dep]}")
    return "\n".join(parts) + "\n"
