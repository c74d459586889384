"""Bags written the way another program writes them: rosbags' own writer and message classes.

Nothing here uses interpnav's conversions or its shipped ``.msg`` files: the people_msgs
definitions are given as text below, and every message is built field by field, so that a
reader test checks interpnav against ROS's layouts, not against itself.
"""

from __future__ import annotations

import math
import sqlite3
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from interpnav.io.run_dir import PlannerTrace, RunMetrics, RunRecord
from interpnav.types import EpisodeRecord

PEOPLE_MSG = "std_msgs/Header header\nPerson[] people\n"
PERSON_MSG = (
    "string name\ngeometry_msgs/Point position\ngeometry_msgs/Point velocity\n"
    "float64 reliability\nstring[] tagnames\nstring[] tags\n"
)
TRACKED_PERSONS_MSG = "std_msgs/Header header\nTrackedPerson[] tracks\n"
TRACKED_PERSON_MSG = (
    "uint64 track_id\nbool is_occluded\nbool is_matched\nuint64 detection_id\n"
    "builtin_interfaces/Duration age\ngeometry_msgs/PoseWithCovariance pose\n"
    "geometry_msgs/TwistWithCovariance twist\n"
)
#: Another SPENCER port's TrackedPerson (is_tracked, no is_occluded): a layout only a
#: definition (embedded, or given with msg_dirs) decodes right.
TRACKED_PERSON_VARIANT_MSG = (
    "uint64 track_id\nbool is_tracked\nbool is_matched\nuint64 detection_id\n"
    "builtin_interfaces/Duration age\nfloat64 extra_score\n"
    "geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n"
)

#: navigation2_dynamic's latest Obstacle, and a fork's (an int8 id and a header of its own).
OBSTACLE_ARRAY_MSG = "std_msgs/Header header\nObstacle[] obstacles\n"
OBSTACLE_MSG = (
    "unique_identifier_msgs/UUID uuid\nfloat32 score\ngeometry_msgs/Point position\n"
    "geometry_msgs/Vector3 velocity\ngeometry_msgs/Vector3 size\n"
)
OBSTACLE_FORK_MSG = (
    "std_msgs/Header header\nint8 id\nfloat32 score\ngeometry_msgs/Point position\n"
    "geometry_msgs/Vector3 velocity\ngeometry_msgs/Vector3 size\n"
)

NS = 1_000_000_000


def typestore(*, variant: bool = False, obstacle_fork: bool = False) -> Typestore:
    """Humble's types plus people_msgs, spencer_tracking_msgs and nav2_dynamic_msgs from the
    texts above."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    types.update(get_types_from_msg(PEOPLE_MSG, "people_msgs/msg/People"))
    types.update(get_types_from_msg(PERSON_MSG, "people_msgs/msg/Person"))
    types.update(
        get_types_from_msg(TRACKED_PERSONS_MSG, "spencer_tracking_msgs/msg/TrackedPersons")
    )
    person = TRACKED_PERSON_VARIANT_MSG if variant else TRACKED_PERSON_MSG
    types.update(get_types_from_msg(person, "spencer_tracking_msgs/msg/TrackedPerson"))
    types.update(get_types_from_msg(OBSTACLE_ARRAY_MSG, "nav2_dynamic_msgs/msg/ObstacleArray"))
    obstacle = OBSTACLE_FORK_MSG if obstacle_fork else OBSTACLE_MSG
    types.update(get_types_from_msg(obstacle, "nav2_dynamic_msgs/msg/Obstacle"))
    store.register(types)
    return store


def _t(store: Typestore, name: str) -> Any:
    return store.types[name]


def header(store: Typestore, stamp_ns: int, frame_id: str) -> Any:
    sec, nanosec = divmod(stamp_ns, NS)
    time = _t(store, "builtin_interfaces/msg/Time")(sec=sec, nanosec=nanosec)
    return _t(store, "std_msgs/msg/Header")(stamp=time, frame_id=frame_id)


def point(store: Typestore, x: float, y: float) -> Any:
    return _t(store, "geometry_msgs/msg/Point")(x=x, y=y, z=0.0)


def vector(store: Typestore, x: float, y: float, z: float = 0.0) -> Any:
    return _t(store, "geometry_msgs/msg/Vector3")(x=x, y=y, z=z)


def pose(store: Typestore, x: float, y: float, yaw: float) -> Any:
    quaternion = _t(store, "geometry_msgs/msg/Quaternion")(
        x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
    )
    return _t(store, "geometry_msgs/msg/Pose")(position=point(store, x, y), orientation=quaternion)


def odometry(
    store: Typestore,
    stamp_ns: int,
    x: float,
    y: float,
    yaw: float,
    forward_mps: float,
    turn_radps: float = 0.0,
    *,
    frame_id: str = "odom",
    child_frame_id: str = "base_footprint",
) -> Any:
    twist = _t(store, "geometry_msgs/msg/Twist")(
        linear=vector(store, forward_mps, 0.0), angular=vector(store, 0.0, 0.0, turn_radps)
    )
    return _t(store, "nav_msgs/msg/Odometry")(
        header=header(store, stamp_ns, frame_id),
        child_frame_id=child_frame_id,
        pose=_t(store, "geometry_msgs/msg/PoseWithCovariance")(
            pose=pose(store, x, y, yaw), covariance=np.zeros(36)
        ),
        twist=_t(store, "geometry_msgs/msg/TwistWithCovariance")(
            twist=twist, covariance=np.zeros(36)
        ),
    )


def people(
    store: Typestore,
    stamp_ns: int,
    persons: Sequence[tuple[str, float, float, float, float]],
    *,
    frame_id: str = "odom",
) -> Any:
    """``persons`` as (name, x, y, vx, vy)."""
    person = _t(store, "people_msgs/msg/Person")
    return _t(store, "people_msgs/msg/People")(
        header=header(store, stamp_ns, frame_id),
        people=[
            person(
                name=name,
                position=point(store, x, y),
                velocity=point(store, vx, vy),
                reliability=0.9,
                tagnames=["source"],
                tags=["test"],
            )
            for name, x, y, vx, vy in persons
        ],
    )


def tracked_persons(
    store: Typestore,
    stamp_ns: int,
    tracks: Sequence[tuple[int, float, float, float, float]],
    *,
    velocity_unset: bool = False,
    variant: bool = False,
    frame_id: str = "odom",
) -> Any:
    """``tracks`` as (track_id, x, y, vx, vy); SPENCER's unset marker when asked."""
    covariance = np.zeros(36)
    if velocity_unset:
        covariance[0] = covariance[7] = 1e6
    duration = _t(store, "builtin_interfaces/msg/Duration")(sec=1, nanosec=0)
    person = _t(store, "spencer_tracking_msgs/msg/TrackedPerson")
    flags = {"is_tracked": True} if variant else {"is_occluded": False}
    extra = {"extra_score": 0.5} if variant else {}
    return _t(store, "spencer_tracking_msgs/msg/TrackedPersons")(
        header=header(store, stamp_ns, frame_id),
        tracks=[
            person(
                track_id=track_id,
                is_matched=True,
                detection_id=track_id + 100,
                age=duration,
                pose=_t(store, "geometry_msgs/msg/PoseWithCovariance")(
                    pose=pose(store, x, y, 0.0), covariance=np.zeros(36)
                ),
                twist=_t(store, "geometry_msgs/msg/TwistWithCovariance")(
                    twist=_t(store, "geometry_msgs/msg/Twist")(
                        linear=vector(store, vx, vy), angular=vector(store, 0.0, 0.0)
                    ),
                    covariance=covariance,
                ),
                **flags,
                **extra,
            )
            for track_id, x, y, vx, vy in tracks
        ],
    )


def obstacle_array(
    store: Typestore,
    stamp_ns: int,
    obstacles: Sequence[tuple[int, float, float, float, float]],
    *,
    fork: bool = False,
    frame_id: str = "odom",
) -> Any:
    """``obstacles`` as (identity, x, y, vx, vy): the uuid's last byte (its first is 0xab),
    or the fork's id."""
    obstacle = _t(store, "nav2_dynamic_msgs/msg/Obstacle")
    items = []
    for identity, x, y, vx, vy in obstacles:
        if fork:
            key: dict[str, Any] = {"header": header(store, stamp_ns, frame_id), "id": identity}
        else:
            raw = np.zeros(16, dtype=np.uint8)
            raw[0], raw[-1] = 0xAB, identity
            key = {"uuid": _t(store, "unique_identifier_msgs/msg/UUID")(uuid=raw)}
        items.append(
            obstacle(
                **key,
                score=0.8,
                position=point(store, x, y),
                velocity=vector(store, vx, vy),
                size=vector(store, 0.5, 0.5, 1.7),
            )
        )
    return _t(store, "nav2_dynamic_msgs/msg/ObstacleArray")(
        header=header(store, stamp_ns, frame_id), obstacles=items
    )


def goal(store: Typestore, stamp_ns: int, x: float, y: float, frame_id: str = "odom") -> Any:
    return _t(store, "geometry_msgs/msg/PoseStamped")(
        header=header(store, stamp_ns, frame_id), pose=pose(store, x, y, 0.0)
    )


def write_bag(
    path: Path,
    store: Typestore,
    messages: Sequence[tuple[str, str, int, Any]],
    *,
    storage: str = "mcap",
    topics: Sequence[tuple[str, str]] = (),
    version: int = 8,
    compression: str = "none",
) -> Path:
    """A bag of ``messages`` as (topic, type, log time ns, message); ``topics`` adds
    connections without messages; ``compression`` is rosbag2's zstd mode: ``none``,
    ``file`` or ``message``."""
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    writer = Writer(path, version=9 if version == 9 else 8, storage_plugin=plugin)
    if compression != "none":
        writer.set_compression(CompressionMode[compression.upper()], CompressionFormat.ZSTD)
    with writer:
        connections: dict[str, Any] = {}
        for topic, msgtype in topics:
            connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
        for topic, msgtype, log_ns, message in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connections[topic], log_ns, store.serialize_cdr(message, msgtype))
    return path


def strip_definitions(bag: Path) -> None:
    """Make a sqlite3 bag look like Humble's: schema 3, no message definitions."""
    (database,) = bag.glob("*.db3")
    with sqlite3.connect(database) as connection:
        connection.execute("DROP TABLE message_definitions")
        connection.execute("UPDATE schema SET schema_version = 3")


RUN_ROWS = 6
RUN_DT_S = 0.1
RUN_SPEED_MPS = 0.5
RUN_SCENARIO = (
    "[world]\nsensing_range_m = 5.0\n\n[robot]\nradius_m = 0.4\n\n[humans]\nradius_m = 0.25\n"
)


def run_record() -> RunRecord:
    """A robot turning gently; person 3 near it, person 8 far (from row 2); a ghost at rows
    2-3; decisions at rows 0 (3 interfering) and 3 (3 not)."""
    times = RUN_DT_S * np.arange(RUN_ROWS)
    heading = 0.3 + 0.05 * np.maximum(np.arange(RUN_ROWS) - 2, 0)
    velocity = RUN_SPEED_MPS * np.column_stack([np.cos(heading), np.sin(heading)])
    position = np.vstack([np.zeros(2), np.cumsum(velocity[1:] * RUN_DT_S, axis=0)])
    human_position = np.full((RUN_ROWS, 2, 2), np.nan)
    human_velocity = np.full((RUN_ROWS, 2, 2), np.nan)
    human_position[:, 0] = np.column_stack([2.0 - 0.1 * np.arange(RUN_ROWS), np.ones(RUN_ROWS)])
    human_velocity[:, 0] = [-1.0, 0.0]
    human_position[2:, 1] = [9.0, 0.0]
    human_velocity[2:, 1] = [0.0, 0.0]
    episode = EpisodeRecord(
        dt_s=RUN_DT_S,
        delta_th_m=1.5,
        times=times,
        robot_position=position,
        robot_heading=heading,
        robot_velocity=velocity,
        human_ids=np.array([3, 8]),
        human_position=human_position,
        human_velocity=human_velocity,
        intended_position=human_position.copy(),
        events=(),
        robot_goal=np.array([5.0, 1.0]),
        reached_goal=False,
        terminated=False,
        truncated=True,
    )
    ghost = np.full((RUN_ROWS, 2), np.nan)
    ghost[2:4] = [[1.0, 0.8], [1.1, 0.8]]
    trace = PlannerTrace(
        ghost_position=ghost,
        mode=np.array(["nominal"] * RUN_ROWS),
        query_is_ghost=np.zeros(RUN_ROWS, dtype=bool),
        decision_ms=np.full(RUN_ROWS, 1.0),
    )
    metrics = RunMetrics(
        scenario="hand-made",
        seed=0,
        planner="dt-rh",
        interference_free=True,
        interference_events=0,
        min_distance_m=1.0,
        max_path_deviation_m=0.0,
        reached_goal=False,
        time_to_goal_s=None,
        path_length_m=0.25,
        corrections=0,
        explorations=0,
        failsafe_steps=0,
        samples_added=0,
        decision_ms={"p50": 1.0, "p95": 1.0, "max": 1.0},
        delta_th_m=1.5,
    )

    def decision(step: int, interfering: bool) -> dict[str, Any]:
        prediction = {"human_id": 3, "interfering": interfering, "probability": 1.0}
        # The command (v_r, lane) of the decision: lane -0.5 m while 3 interferes, then 0.
        command = [RUN_SPEED_MPS, -0.5 if interfering else 0.0]
        body = {"predictions": [prediction], "command": command}
        return {"step": step, "time_s": step * RUN_DT_S, "decision": body}

    return RunRecord(
        metrics=metrics,
        episode=episode,
        trace=trace,
        decisions=(decision(0, True), decision(3, False)),
        scenario_toml=RUN_SCENARIO,
    )
