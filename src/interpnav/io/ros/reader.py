"""Reading a ROS 2 bag into time-ordered streams of robot states, tracked people and goals.

What is read
------------
- The robot: ``nav_msgs/msg/Odometry`` (default topic ``/odom``), converted by
  :func:`~interpnav.io.ros.convert.robot_state_from_odometry`. Its ``header.frame_id`` is the
  fixed frame of everything returned; its ``child_frame_id`` is the robot's frame.
- The people: ``people_msgs/msg/People``, SPENCER's
  ``spencer_tracking_msgs/msg/TrackedPersons`` or ``nav2_dynamic_msgs/msg/ObstacleArray``
  (default topic ``/people``). A person's identity is ``Person.name``, ``track_id`` or the
  obstacle's ``uuid`` (hex) or ``id``; keys that are all decimal integers below 2**63 are the
  track ids, other keys are numbered 0, 1, ... in order of first appearance
  (:attr:`BagStreams.track_ids`). A velocity comes from the message where it carries one
  (``velocity_source="message"``; SPENCER's twist unless its covariance marks it unset), else
  from the track: the slope over the last three positions of that id, as interpnav's own
  tracker computes it (a plain difference for two, zero for one). A track ends when its id is
  missing from a message; ``history`` holds its last ``history_length`` positions.
- The goal: ``geometry_msgs/msg/PoseStamped`` (default topic ``/goal_pose``), optional unless
  ``require_goal``.

Storage: a rosbag2 directory (``metadata.yaml`` with sqlite3 or MCAP storage), or one
``.mcap`` or ``.db3`` file. Definitions the bag embeds are used (MCAP bags, sqlite3 bags from
Iron on); otherwise Humble's types, the shipped people layouts and ``msg_dirs``
(:mod:`interpnav.io.ros.msgdefs`).

Time
----
Every stream is ordered by its messages' header stamps, taken in the bag's order. A message
whose stamp repeats the previous one of its topic is dropped and counted
(:attr:`BagStreams.dropped_repeated`); a stamp that goes back is an error naming the topic and
the time. A repeated stamp of zero is an error: the topic is unstamped, and dropping its
repeats would leave one message.

Frames (what is supported)
--------------------------
- People (and the goal) in the odometry's fixed frame (``header.frame_id`` equal to the
  odometry's ``header.frame_id``, or empty, which is taken as the fixed frame): used as they are.
- People (and the goal) in the robot's frame (``header.frame_id`` equal to the odometry's
  ``child_frame_id``): converted to the fixed frame with the robot's pose at that stamp,
  linearly interpolated between the two odometry messages around it (heading the short way
  round). A message velocity in the robot's frame is the rate of change of the position in
  that frame, so the fixed-frame velocity adds the robot's own motion:
  ``v = v_robot + R(heading) (omega z x q + q_dot)``. Such messages outside the odometry's
  time span cannot be converted and are dropped and counted
  (:attr:`BagStreams.dropped_outside_odometry`).
- Any other frame is an error: ``/tf`` is not read.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final, Literal

import numpy as np

from interpnav.config import WorldConfig
from interpnav.io.ros._deps import require_rosbags
from interpnav.io.ros.convert import (
    PersonObservation,
    goal_from_pose_stamped,
    obstacle_array_observations,
    people_observations,
    robot_state_from_odometry,
    stamp_nanoseconds,
    tracked_persons_observations,
)
from interpnav.io.ros.msgdefs import (
    OBSTACLE_ARRAY_TYPE,
    PEOPLE_TYPE,
    TRACKED_PERSONS_TYPE,
    BagMessageError,
    embedded_typestore,
    has_embedded_definition,
    humble_typestore,
)
from interpnav.types import FloatArray, RobotState, TrackedHuman

if TYPE_CHECKING:
    from rosbags.interfaces import Connection

__all__ = [
    "DEFAULT_GOAL_TOPIC",
    "DEFAULT_ODOM_TOPIC",
    "DEFAULT_PEOPLE_TOPIC",
    "ODOMETRY_TYPE",
    "PEOPLE_LAYOUTS",
    "POSE_STAMPED_TYPE",
    "BagError",
    "BagStreams",
    "read_bag",
]

DEFAULT_PEOPLE_TOPIC: Final[str] = "/people"
DEFAULT_ODOM_TOPIC: Final[str] = "/odom"
DEFAULT_GOAL_TOPIC: Final[str] = "/goal_pose"
ODOMETRY_TYPE: Final[str] = "nav_msgs/msg/Odometry"
POSE_STAMPED_TYPE: Final[str] = "geometry_msgs/msg/PoseStamped"
#: The people layouts read, and how each becomes observations.
PEOPLE_LAYOUTS: Final[Mapping[str, Any]] = {
    PEOPLE_TYPE: people_observations,
    TRACKED_PERSONS_TYPE: tracked_persons_observations,
    OBSTACLE_ARRAY_TYPE: obstacle_array_observations,
}
_NS_PER_S: Final[float] = 1e9
_INT64_LIMIT: Final[int] = 2**63
#: Positions the track velocity is estimated over (interpnav.sim.tracker's window).
_VELOCITY_WINDOW: Final[int] = 3


class BagError(BagMessageError):
    """A bag cannot be read as interpnav needs it; the message names the bag and what."""


@dataclass(frozen=True, eq=False)
class BagStreams:
    """What a bag holds for interpnav: three streams, each ordered by header stamp.

    Parameters
    ----------
    path : Path
        The bag.
    storage : str
        ``"sqlite3"`` or ``"mcap"``.
    robot : tuple of (float, RobotState)
        Stamp (s) and the robot's state in the fixed frame, one per odometry message kept.
    people : tuple of (float, tuple of TrackedHuman)
        Stamp (s) and the people of one message, in the fixed frame, ordered as in the message.
    goals : tuple of (float, array of shape (2,))
        Stamp (s) and the goal in the fixed frame, m (empty when the bag has no goal topic).
    people_type : str
        The people layout read.
    fixed_frame, robot_frame : str
        The odometry's ``header.frame_id`` and ``child_frame_id``.
    track_ids : dict
        A person's key in the messages (``name`` or ``str(track_id)``) -> ``human_id``.
    dropped_repeated : dict
        Topic -> messages dropped because their stamp repeated the previous one.
    dropped_outside_odometry : int
        People (and goal) messages in the robot's frame dropped because no odometry brackets
        their stamp.
    """

    path: Path
    storage: str
    robot: tuple[tuple[float, RobotState], ...]
    people: tuple[tuple[float, tuple[TrackedHuman, ...]], ...]
    goals: tuple[tuple[float, FloatArray], ...]
    people_type: str
    fixed_frame: str
    robot_frame: str
    track_ids: Mapping[str, int] = field(default_factory=dict)
    dropped_repeated: Mapping[str, int] = field(default_factory=dict)
    dropped_outside_odometry: int = 0

    def events(self) -> Iterator[tuple[float, str, Any]]:
        """All three streams merged in stamp order: ``(stamp_s, kind, value)``.

        ``kind`` is ``"robot"``, ``"people"`` or ``"goal"``; at one stamp the robot comes
        first, then the people, then the goal.
        """
        streams = [
            _tagged(rank, kind, stream)
            for rank, (kind, stream) in enumerate(
                (("robot", self.robot), ("people", self.people), ("goal", self.goals))
            )
        ]
        for t, _, kind, value in heapq.merge(*streams, key=lambda e: (e[0], e[1])):
            yield t, kind, value


def _tagged(
    rank: int, kind: str, stream: Sequence[tuple[float, Any]]
) -> Iterator[tuple[float, int, str, Any]]:
    for t, value in stream:
        yield t, rank, kind, value


@dataclass
class _Stamped:
    stamp_ns: int
    message: Any


def read_bag(
    path: str | Path,
    *,
    people_topic: str = DEFAULT_PEOPLE_TOPIC,
    odom_topic: str = DEFAULT_ODOM_TOPIC,
    goal_topic: str | None = DEFAULT_GOAL_TOPIC,
    require_goal: bool = False,
    msg_dirs: Sequence[str | Path] = (),
    velocity_source: Literal["message", "track"] = "message",
    history_length: int = WorldConfig().history_length,
) -> BagStreams:
    """Read the robot, the tracked people and the goal of a ROS 2 bag.

    See the module's documentation for the layouts, the time rules and the frames supported.

    Parameters
    ----------
    path : path-like
        A rosbag2 directory (sqlite3 or MCAP storage), or a ``.mcap`` or ``.db3`` file.
    people_topic, odom_topic : str
        The topics of the people and of the robot's odometry.
    goal_topic : str or None
        The goal's topic; None reads no goal.
    require_goal : bool
        Whether a bag without ``goal_topic`` is an error (else ``goals`` is empty).
    msg_dirs : sequence of path-like
        Folders of ``<package>/msg/<Name>.msg`` files for bags that do not embed definitions.
    velocity_source : {"message", "track"}
        Where people's velocities come from: the message where it carries one, or always the
        track's finite difference.
    history_length : int
        Positions kept in each TrackedHuman's history (>= 1).

    Returns
    -------
    BagStreams

    Raises
    ------
    BagError
        One line naming the bag and the problem: not a bag; an empty bag; a missing topic
        (with the topics the bag has and their types); a topic of an unknown or unsupported
        message type; a stamp that goes back; an unsupported frame; a message that cannot be
        decoded.
    RosDependencyError
        ``rosbags`` is not installed.
    """
    if history_length < 1:
        raise BagError(f"history_length must be >= 1, got {history_length}")
    if velocity_source not in ("message", "track"):
        raise BagError(f"velocity_source must be 'message' or 'track', got {velocity_source!r}")
    bag = Path(path)
    rosbag2 = require_rosbags("rosbag2")
    if not bag.exists():
        raise BagError(f"{bag}: no such bag")
    try:
        reader = rosbag2.Reader(bag)
        reader.open()
    except FileNotFoundError:
        files = sorted(bag.glob("*.mcap")) if bag.is_dir() else []
        # A directory copied without its metadata.yaml still holds a readable MCAP file.
        hint = f"; give the MCAP file itself, e.g. {files[0]}" if files else ""
        raise BagError(f"{bag}: not a rosbag2 bag (no metadata.yaml in it{hint})") from None
    except Exception as error:  # rosbags, apsw and the MCAP parser raise several kinds
        raise BagError(f"{bag}: not a rosbag2 bag ({_first_line(error)})") from None
    try:
        return _read(
            reader,
            bag,
            people_topic=people_topic,
            odom_topic=odom_topic,
            goal_topic=goal_topic,
            require_goal=require_goal,
            msg_dirs=msg_dirs,
            velocity_source=velocity_source,
            history_length=history_length,
        )
    finally:
        reader.close()


def _first_line(error: BaseException) -> str:
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def _topic_list(connections: Sequence[Connection]) -> str:
    seen = sorted({(c.topic, c.msgtype) for c in connections})
    return ", ".join(f"{topic} ({msgtype})" for topic, msgtype in seen) or "none"


def _read(
    reader: Any,
    bag: Path,
    *,
    people_topic: str,
    odom_topic: str,
    goal_topic: str | None,
    require_goal: bool,
    msg_dirs: Sequence[str | Path],
    velocity_source: str,
    history_length: int,
) -> BagStreams:
    connections: list[Connection] = list(reader.connections)
    if reader.message_count == 0:
        raise BagError(f"{bag}: the bag is empty (no messages; topics: {_topic_list(connections)})")

    def connections_of(topic: str, expected: Sequence[str], required: bool) -> list[Connection]:
        matching = [c for c in connections if c.topic == topic]
        if not matching:
            if not required:
                return []
            raise BagError(f"{bag}: no topic {topic}; the bag has {_topic_list(connections)}")
        types = sorted({c.msgtype for c in matching})
        if len(types) > 1:
            raise BagError(f"{bag}: topic {topic} has several message types: {', '.join(types)}")
        if types[0] not in expected:
            raise BagError(
                f"{bag}: topic {topic} has message type {types[0]}, unknown to interpnav here "
                f"(expected {' or '.join(expected)})"
            )
        return matching

    people_conns = connections_of(people_topic, tuple(PEOPLE_LAYOUTS), True)
    odom_conns = connections_of(odom_topic, (ODOMETRY_TYPE,), True)
    goal_conns = (
        connections_of(goal_topic, (POSE_STAMPED_TYPE,), require_goal)
        if goal_topic is not None
        else []
    )
    # A topic recorded from several publishers has several connections of one type.
    used = [*people_conns, *odom_conns, *goal_conns]
    people_type = people_conns[0].msgtype
    embedded = embedded_typestore(used, str(bag))
    fallback = humble_typestore(msg_dirs) if not all(map(has_embedded_definition, used)) else None

    # The shipped layouts and Humble's types define every type accepted above, so a
    # connection without an embedded definition always decodes with the fallback.
    stores = {c.id: embedded if has_embedded_definition(c) else fallback for c in used}
    kept: dict[str, list[_Stamped]] = {c.topic: [] for c in used}
    dropped: dict[str, int] = {c.topic: 0 for c in used}
    counts: dict[str, int] = {c.topic: 0 for c in used}
    for connection, _log_ns, raw in reader.messages(connections=used):
        topic = connection.topic
        counts[topic] += 1
        try:
            store = stores[connection.id]
            assert store is not None
            message: Any = store.deserialize_cdr(raw, connection.msgtype)
        except Exception as error:  # rosbags' deserialiser raises several kinds
            raise BagError(
                f"{bag}: message {counts[topic]} of topic {topic} cannot be decoded as "
                f"{connection.msgtype} ({_first_line(error)})"
            ) from None
        stamp_ns = stamp_nanoseconds(message.header.stamp)
        stream = kept[topic]
        if stream and stamp_ns <= stream[-1].stamp_ns:
            if stamp_ns == stream[-1].stamp_ns:
                if stamp_ns == 0:
                    # Dropping repeats would keep one message of an unstamped topic.
                    raise BagError(
                        f"{bag}: topic {topic}: message {counts[topic]} repeats the stamp 0; "
                        "its messages are unstamped, and interpnav orders by header stamps"
                    )
                dropped[topic] += 1
                continue
            raise BagError(
                f"{bag}: topic {topic}: stamp {stamp_ns / _NS_PER_S:.9f} s of message "
                f"{counts[topic]} goes back from {stream[-1].stamp_ns / _NS_PER_S:.9f} s"
            )
        stream.append(_Stamped(stamp_ns, message))
    required = [people_topic, odom_topic, *([goal_topic] if require_goal and goal_topic else [])]
    for topic in required:
        if not kept[topic]:
            raise BagError(f"{bag}: topic {topic} has no messages")

    odometry = kept[odom_topic]
    fixed_frame = str(odometry[0].message.header.frame_id)
    robot_frame = str(odometry[0].message.child_frame_id)
    for item in odometry:
        pair = (str(item.message.header.frame_id), str(item.message.child_frame_id))
        if pair != (fixed_frame, robot_frame):
            raise BagError(
                f"{bag}: topic {odom_topic} at {item.stamp_ns / _NS_PER_S:.9f} s is from "
                f"{pair[0]!r} to {pair[1]!r}, its first message from {fixed_frame!r} to "
                f"{robot_frame!r}"
            )
    robot_ns = np.array([item.stamp_ns for item in odometry], dtype=np.int64)
    robot_states = [robot_state_from_odometry(item.message) for item in odometry]
    pose = _PoseLookup(robot_ns, robot_states)
    frames = _Frames(bag, fixed_frame, robot_frame, pose)

    people_topic_kept = kept[people_topic]
    observe = PEOPLE_LAYOUTS[people_type]
    raw_people: list[tuple[int, list[PersonObservation]]] = []
    dropped_outside = 0
    for item in people_topic_kept:
        where = f"topic {people_topic} at {item.stamp_ns / _NS_PER_S:.9f} s"
        converted = frames.people(
            item.message.header.frame_id, item.stamp_ns, observe(item.message), where
        )
        if converted is None:
            dropped_outside += 1
            continue
        raw_people.append((item.stamp_ns, converted))
    track_ids = _track_ids(raw_people)
    people = _tracks(raw_people, track_ids, velocity_source, history_length, bag, people_topic)

    goals: list[tuple[float, FloatArray]] = []
    if goal_conns:
        for item in kept[goal_conns[0].topic]:
            where = f"topic {goal_conns[0].topic} at {item.stamp_ns / _NS_PER_S:.9f} s"
            point = PersonObservation("goal", goal_from_pose_stamped(item.message), None)
            converted = frames.people(item.message.header.frame_id, item.stamp_ns, [point], where)
            if converted is None:
                dropped_outside += 1
                continue
            goals.append((item.stamp_ns / _NS_PER_S, converted[0].position))

    return BagStreams(
        path=bag,
        storage=_storage(bag),
        robot=tuple((int(t) / _NS_PER_S, s) for t, s in zip(robot_ns, robot_states, strict=True)),
        people=people,
        goals=tuple(goals),
        people_type=people_type,
        fixed_frame=fixed_frame,
        robot_frame=robot_frame,
        track_ids=track_ids,
        dropped_repeated={topic: n for topic, n in dropped.items() if n},
        dropped_outside_odometry=dropped_outside,
    )


def _storage(bag: Path) -> str:
    if bag.is_file():
        return "mcap" if bag.suffix == ".mcap" else "sqlite3"
    return "mcap" if any(bag.glob("*.mcap")) else "sqlite3"


class _PoseLookup:
    """The robot's state at any stamp inside the odometry's span, linearly interpolated."""

    def __init__(self, stamps_ns: np.ndarray, states: Sequence[RobotState]) -> None:
        self.stamps_ns = stamps_ns
        self.states = states

    def at(self, stamp_ns: int) -> RobotState | None:
        i = int(np.searchsorted(self.stamps_ns, stamp_ns, side="left"))
        if i < self.stamps_ns.shape[0] and self.stamps_ns[i] == stamp_ns:
            return self.states[i]
        if i == 0 or i == self.stamps_ns.shape[0]:
            return None
        before, after = self.states[i - 1], self.states[i]
        t0, t1 = int(self.stamps_ns[i - 1]), int(self.stamps_ns[i])
        alpha = (stamp_ns - t0) / (t1 - t0)
        turn = math.remainder(after.heading - before.heading, math.tau)
        return RobotState(
            position=before.position + alpha * (after.position - before.position),
            heading=math.remainder(before.heading + alpha * turn, math.tau),
            velocity=before.velocity + alpha * (after.velocity - before.velocity),
            omega=before.omega + alpha * (after.omega - before.omega),
        )


class _Frames:
    """People (or a goal) from their message's frame to the fixed frame."""

    def __init__(self, bag: Path, fixed: str, robot: str, pose: _PoseLookup) -> None:
        self.bag, self.fixed, self.robot, self.pose = bag, fixed, robot, pose

    def people(
        self, frame_id: str, stamp_ns: int, observations: list[PersonObservation], where: str
    ) -> list[PersonObservation] | None:
        frame = str(frame_id)
        if frame in ("", self.fixed):
            return observations
        if frame != self.robot:
            raise BagError(
                f"{self.bag}: {where} is in frame {frame!r}; supported are the odometry's "
                f"fixed frame {self.fixed!r} and the robot's frame {self.robot!r}"
            )
        robot = self.pose.at(stamp_ns)
        if robot is None:
            return None
        c, s = math.cos(robot.heading), math.sin(robot.heading)
        rotation = np.array([[c, -s], [s, c]])
        converted = []
        for o in observations:
            velocity = None
            if o.velocity is not None:
                spin = robot.omega * np.array([-o.position[1], o.position[0]])
                velocity = robot.velocity + rotation @ (spin + o.velocity)
            converted.append(
                PersonObservation(o.key, robot.position + rotation @ o.position, velocity)
            )
        return converted


def _track_ids(raw_people: Sequence[tuple[int, list[PersonObservation]]]) -> dict[str, int]:
    keys: dict[str, None] = {}
    for _, observations in raw_people:
        for o in observations:
            keys.setdefault(o.key, None)
    # Ids must fit the int64 columns of run directories and datasets.
    if all(key.isdecimal() and int(key) < _INT64_LIMIT for key in keys):
        return {key: int(key) for key in keys}
    return {key: i for i, key in enumerate(keys)}


def _tracks(
    raw_people: Sequence[tuple[int, list[PersonObservation]]],
    track_ids: Mapping[str, int],
    velocity_source: str,
    history_length: int,
    bag: Path,
    topic: str,
) -> tuple[tuple[float, tuple[TrackedHuman, ...]], ...]:
    histories: dict[str, list[tuple[int, FloatArray]]] = {}
    out: list[tuple[float, tuple[TrackedHuman, ...]]] = []
    for stamp_ns, observations in raw_people:
        t = stamp_ns / _NS_PER_S
        keys = [o.key for o in observations]
        if len(set(keys)) != len(keys):
            repeated = next(k for k in keys if keys.count(k) > 1)
            raise BagError(f"{bag}: topic {topic} at {t:.9f} s names person {repeated!r} twice")
        # A track ends when its id is missing from a message.
        histories = {k: h for k, h in histories.items() if k in set(keys)}
        humans = []
        for o in observations:
            history = histories.setdefault(o.key, [])
            history.append((stamp_ns, o.position))
            del history[: max(0, len(history) - max(history_length, _VELOCITY_WINDOW))]
            velocity = o.velocity
            if velocity is None or velocity_source == "track":
                velocity = _track_velocity(history)
            kept = history[-history_length:]
            humans.append(
                TrackedHuman(
                    human_id=track_ids[o.key],
                    position=o.position,
                    velocity=velocity,
                    history=np.array([p for _, p in kept]),
                    history_times=np.array([ns / _NS_PER_S for ns, _ in kept]),
                )
            )
        out.append((t, tuple(humans)))
    return tuple(out)


def _track_velocity(history: Sequence[tuple[int, FloatArray]]) -> FloatArray:
    """Slope over the last three positions, as interpnav.sim.tracker estimates it, m/s.

    The span is taken in integer nanoseconds: seconds since 1970 as floats keep only about
    a quarter of a microsecond, which would cost a 10 Hz difference six digits.
    """
    if len(history) < 2:
        return np.zeros(2)
    ns_new, p_new = history[-1]
    ns_old, p_old = history[-min(len(history), _VELOCITY_WINDOW)]
    return np.asarray((p_new - p_old) / ((ns_new - ns_old) / _NS_PER_S), dtype=np.float64)
