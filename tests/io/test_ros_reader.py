"""Reading bags that another program wrote (rosbags' own writer, people_msgs as text)."""

from __future__ import annotations

import math
from pathlib import Path

import _ros_bags as rb
import numpy as np
import pytest

from interpnav.io.ros import BagError, read_bag

START_NS = 1_700_000_000 * rb.NS
STEP_NS = 100_000_000
TOPICS = {"people_topic": "/tracker/people", "odom_topic": "/base/odometry"}


def _stamp(k: int) -> int:
    return START_NS + k * STEP_NS


def _scene(store: rb.Typestore, steps: int = 10) -> list[tuple[str, str, int, object]]:
    """A robot along +x at 0.5 m/s; person 7 walking towards it, person 12 from step 3."""
    messages: list[tuple[str, str, int, object]] = []
    for k in range(steps):
        t = _stamp(k)
        messages.append(
            (
                "/base/odometry",
                "nav_msgs/msg/Odometry",
                t,
                rb.odometry(store, t, 0.05 * k, 0.0, 0.0, 0.5),
            )
        )
        persons = [("7", 4.0 - 0.1 * k, 1.0, -1.0, 0.0)]
        if k >= 3:
            persons.append(("12", 2.0, -3.0 + 0.08 * k, 0.0, 0.8))
        messages.append(
            ("/tracker/people", "people_msgs/msg/People", t, rb.people(store, t, persons))
        )
        if k == 0:
            messages.append(
                ("/nav/goal", "geometry_msgs/msg/PoseStamped", t, rb.goal(store, t, 8.0, 1.0))
            )
    return messages


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_a_foreign_bag_reads_back_its_values(tmp_path: Path, storage: str) -> None:
    store = rb.typestore()
    bag = rb.write_bag(tmp_path / "bag", store, _scene(store), storage=storage)
    streams = read_bag(bag, goal_topic="/nav/goal", require_goal=True, **TOPICS)

    assert streams.storage == storage
    assert streams.people_type == "people_msgs/msg/People"
    assert (streams.fixed_frame, streams.robot_frame) == ("odom", "base_footprint")
    assert [t for t, _ in streams.robot] == [_stamp(k) / 1e9 for k in range(10)]
    robot4 = streams.robot[4][1]
    np.testing.assert_allclose(robot4.position, [0.2, 0.0])
    np.testing.assert_allclose(robot4.velocity, [0.5, 0.0])
    assert robot4.heading == 0.0

    assert dict(streams.track_ids) == {"7": 7, "12": 12}
    t5, humans5 = streams.people[5]
    assert t5 == pytest.approx(1_700_000_000.5, abs=1e-6)
    assert [h.human_id for h in humans5] == [7, 12]
    seven, twelve = humans5
    np.testing.assert_allclose(seven.position, [3.5, 1.0])
    np.testing.assert_allclose(seven.velocity, [-1.0, 0.0])  # the message's, not the track's
    np.testing.assert_allclose(twelve.velocity, [0.0, 0.8])
    # Person 12 appeared at step 3: a history of three positions, person 7's is full (5).
    assert twelve.history.shape == (3, 2) and seven.history.shape == (5, 2)
    np.testing.assert_allclose(twelve.history[:, 1], [-3.0 + 0.08 * k for k in (3, 4, 5)])
    np.testing.assert_allclose(twelve.history_times, [_stamp(k) / 1e9 for k in (3, 4, 5)])

    assert len(streams.goals) == 1
    np.testing.assert_allclose(streams.goals[0][1], [8.0, 1.0])
    assert not streams.dropped_repeated
    # The storage file alone reads the same.
    (single,) = bag.glob("*.mcap" if storage == "mcap" else "*.db3")
    alone = read_bag(single, goal_topic="/nav/goal", **TOPICS)
    assert alone.storage == storage
    np.testing.assert_array_equal(alone.people[5][1][1].position, twelve.position)


@pytest.mark.parametrize(
    ("storage", "version", "compression"),
    [("mcap", 9, "none"), ("mcap", 8, "file"), ("sqlite3", 9, "message"), ("sqlite3", 8, "file")],
)
def test_compressed_and_newer_bags_read_as_the_plain_one(
    tmp_path: Path, storage: str, version: int, compression: str
) -> None:
    # Jazzy writes version 9; `ros2 bag record --compression-mode` zstd-compresses each
    # message or the whole file: the reader must see the same streams.
    store = rb.typestore()
    plain = read_bag(rb.write_bag(tmp_path / "plain", store, _scene(store)), **TOPICS)
    other = rb.write_bag(
        tmp_path / "other",
        store,
        _scene(store),
        storage=storage,
        version=version,
        compression=compression,
    )
    streams = read_bag(other, **TOPICS)
    assert [t for t, _ in streams.people] == [t for t, _ in plain.people]
    for (_, mine), (_, theirs) in zip(streams.people, plain.people, strict=True):
        assert [h.human_id for h in mine] == [h.human_id for h in theirs]
        for a, b in zip(mine, theirs, strict=True):
            np.testing.assert_array_equal(a.position, b.position)
            np.testing.assert_array_equal(a.velocity, b.velocity)
    np.testing.assert_array_equal(streams.robot[-1][1].position, plain.robot[-1][1].position)


def test_the_default_topics_and_a_bag_without_goal(tmp_path: Path) -> None:
    store = rb.typestore()
    messages = [
        (topic.replace("/base/odometry", "/odom").replace("/tracker/people", "/people"), *rest)
        for topic, *rest in _scene(store)
        if topic != "/nav/goal"
    ]
    streams = read_bag(rb.write_bag(tmp_path / "bag", store, messages))
    assert len(streams.robot) == 10 and len(streams.people) == 10
    assert streams.goals == ()


def test_a_humble_sqlite3_bag_without_definitions_uses_the_shipped_ones(tmp_path: Path) -> None:
    store = rb.typestore()
    bag = rb.write_bag(tmp_path / "bag", store, _scene(store), storage="sqlite3")
    rb.strip_definitions(bag)
    streams = read_bag(bag, **TOPICS)
    np.testing.assert_allclose(streams.people[9][1][0].position, [3.1, 1.0])


def test_a_layout_variant_decodes_with_its_embedded_or_given_definition(tmp_path: Path) -> None:
    store = rb.typestore(variant=True)
    messages: list[tuple[str, str, int, object]] = []
    for k in range(3):
        t = _stamp(k)
        messages.append(
            ("/odom", "nav_msgs/msg/Odometry", t, rb.odometry(store, t, 0.0, 0.0, 0.0, 0.0))
        )
        tracks = rb.tracked_persons(store, t, [(5, 1.0 + k, 2.0, 0.3, 0.4)], variant=True)
        messages.append(("/people", "spencer_tracking_msgs/msg/TrackedPersons", t, tracks))
    embedded = rb.write_bag(tmp_path / "embedded", store, messages)
    np.testing.assert_allclose(read_bag(embedded).people[2][1][0].position, [3.0, 2.0])

    bare = rb.write_bag(tmp_path / "bare", store, messages, storage="sqlite3")
    rb.strip_definitions(bare)
    msg_dir = tmp_path / "defs" / "spencer_tracking_msgs" / "msg"
    msg_dir.mkdir(parents=True)
    (msg_dir / "TrackedPerson.msg").write_text(rb.TRACKED_PERSON_VARIANT_MSG)
    streams = read_bag(bare, msg_dirs=[tmp_path / "defs"])
    np.testing.assert_allclose(streams.people[2][1][0].position, [3.0, 2.0])
    np.testing.assert_allclose(streams.people[2][1][0].velocity, [0.3, 0.4])
    # The shipped (other) layout does not fit the variant's bytes: an error, not numbers.
    with pytest.raises(BagError, match=r"message 1 of topic /people cannot be decoded"):
        read_bag(bare)


def test_spencer_velocities_come_from_the_track_when_unset(tmp_path: Path) -> None:
    store = rb.typestore()
    messages: list[tuple[str, str, int, object]] = []
    xs = [0.0, 0.1, 0.3, 0.6, 1.0]
    for k, x in enumerate(xs):
        t = _stamp(k)
        messages.append(
            ("/odom", "nav_msgs/msg/Odometry", t, rb.odometry(store, t, 0.0, 0.0, 0.0, 0.0))
        )
        tracks = rb.tracked_persons(store, t, [(42, x, 1.0, 9.0, 9.0)], velocity_unset=True)
        messages.append(("/people", "spencer_tracking_msgs/msg/TrackedPersons", t, tracks))
    streams = read_bag(rb.write_bag(tmp_path / "bag", store, messages))
    assert streams.people_type == "spencer_tracking_msgs/msg/TrackedPersons"
    velocities = [humans[0].velocity for _, humans in streams.people]
    np.testing.assert_allclose(velocities[0], [0.0, 0.0])
    np.testing.assert_allclose(velocities[1], [1.0, 0.0])  # two positions: plain difference
    np.testing.assert_allclose(velocities[4], [(1.0 - 0.3) / 0.2, 0.0])  # last three


def test_track_velocities_on_request_and_tracks_end_when_missing(tmp_path: Path) -> None:
    store = rb.typestore()
    messages: list[tuple[str, str, int, object]] = []
    for k in range(5):
        t = _stamp(k)
        messages.append(
            ("/odom", "nav_msgs/msg/Odometry", t, rb.odometry(store, t, 0.0, 0.0, 0.0, 0.0))
        )
        persons = [] if k == 2 else [("3", 0.2 * k, 0.0, 5.0, 5.0)]
        messages.append(("/people", "people_msgs/msg/People", t, rb.people(store, t, persons)))
    streams = read_bag(rb.write_bag(tmp_path / "bag", store, messages), velocity_source="track")
    assert streams.people[2][1] == ()
    after_gap = streams.people[3][1][0]
    assert after_gap.history.shape == (1, 2)  # a new track after the gap
    np.testing.assert_allclose(after_gap.velocity, [0.0, 0.0])
    np.testing.assert_allclose(streams.people[4][1][0].velocity, [2.0, 0.0])


def test_names_that_are_not_numbers_are_numbered_by_first_appearance(tmp_path: Path) -> None:
    store = rb.typestore()
    messages: list[tuple[str, str, int, object]] = []
    for k, names in enumerate([["bob"], ["alice", "bob"], ["carol"]]):
        t = _stamp(k)
        messages.append(
            ("/odom", "nav_msgs/msg/Odometry", t, rb.odometry(store, t, 0.0, 0.0, 0.0, 0.0))
        )
        persons = [(name, float(i), 0.0, 0.0, 0.0) for i, name in enumerate(names)]
        messages.append(("/people", "people_msgs/msg/People", t, rb.people(store, t, persons)))
    streams = read_bag(rb.write_bag(tmp_path / "bag", store, messages))
    assert dict(streams.track_ids) == {"bob": 0, "alice": 1, "carol": 2}
    assert [h.human_id for h in streams.people[1][1]] == [1, 0]


def test_people_in_the_robot_frame_are_converted_with_the_odometry(tmp_path: Path) -> None:
    store = rb.typestore()
    speed, turn = 0.4, 0.5
    messages: list[tuple[str, str, int, object]] = []
    # The robot at (1, 2) facing +y at stamp 0 and 2, turning; people stamped between them.
    for k in (0, 2):
        t = _stamp(k)
        odom = rb.odometry(store, t, 1.0, 2.0 + 0.1 * k, math.pi / 2, speed, turn)
        messages.append(("/odom", "nav_msgs/msg/Odometry", t, odom))
    t1 = _stamp(1)
    person = [("1", 2.0, 0.0, 0.0, 0.3)]  # 2 m ahead, moving left at 0.3 m/s in the robot frame
    robot_frame = rb.people(store, t1, person, frame_id="base_footprint")
    before = rb.people(store, _stamp(0) - 1, person, frame_id="base_footprint")
    messages.insert(0, ("/people", "people_msgs/msg/People", _stamp(0) - 1, before))
    messages.append(("/people", "people_msgs/msg/People", t1, robot_frame))
    streams = read_bag(rb.write_bag(tmp_path / "bag", store, sorted(messages, key=lambda m: m[2])))

    assert streams.dropped_outside_odometry == 1  # before the first odometry
    ((t, humans),) = streams.people
    human = humans[0]
    # Interpolated robot: (1, 2.1) facing +y; 2 m ahead is (1, 4.1).
    np.testing.assert_allclose(human.position, [1.0, 4.1], atol=1e-12)
    # v = v_robot + R (omega z x q + q_dot): (0, 0.4) + R90 ((0, 1.0) + (0, 0.3)).
    np.testing.assert_allclose(human.velocity, [-1.3, 0.4], atol=1e-12)


def test_repeated_stamps_are_dropped_and_counted(tmp_path: Path) -> None:
    store = rb.typestore()
    messages: list[tuple[str, str, int, object]] = []
    for k, stamp_k in enumerate([0, 1, 1, 2, 2, 2, 3]):
        t = _stamp(stamp_k)
        messages.append(
            (
                "/odom",
                "nav_msgs/msg/Odometry",
                _stamp(k),
                rb.odometry(store, t, float(k), 0.0, 0.0, 0.0),
            )
        )
        messages.append(
            ("/people", "people_msgs/msg/People", _stamp(k), rb.people(store, _stamp(k), []))
        )
    streams = read_bag(rb.write_bag(tmp_path / "bag", store, messages))
    assert dict(streams.dropped_repeated) == {"/odom": 3}
    # The first message of each stamp is kept.
    assert [float(s.position[0]) for _, s in streams.robot] == [0.0, 1.0, 3.0, 6.0]


def test_events_merge_the_streams_in_stamp_order(tmp_path: Path) -> None:
    store = rb.typestore()
    streams = read_bag(
        rb.write_bag(tmp_path / "bag", store, _scene(store, steps=3)),
        goal_topic="/nav/goal",
        **TOPICS,
    )
    kinds = [(t, kind) for t, kind, _ in streams.events()]
    assert kinds == sorted(kinds, key=lambda e: (e[0], ["robot", "people", "goal"].index(e[1])))
    assert [kind for _, kind in kinds[:3]] == ["robot", "people", "goal"]
    assert len(kinds) == 7


def test_a_topic_of_two_publishers_is_read_whole(tmp_path: Path) -> None:
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = rb.typestore()
    never = QosTime(sec=0, nsec=0)
    qos = [
        Qos(
            QosHistory.KEEP_LAST,
            depth,
            QosReliability.RELIABLE,
            QosDurability.VOLATILE,
            never,
            never,
            QosLiveliness.AUTOMATIC,
            never,
            False,
        )
        for depth in (1, 10)
    ]
    bag = tmp_path / "bag"
    with Writer(bag, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        odoms = [
            writer.add_connection(
                "/odom", "nav_msgs/msg/Odometry", typestore=store, offered_qos_profiles=[q]
            )
            for q in qos
        ]
        people = writer.add_connection("/people", "people_msgs/msg/People", typestore=store)
        for k in range(4):
            t = _stamp(k)
            odom = rb.odometry(store, t, float(k), 0.0, 0.0, 0.0)
            writer.write(odoms[k % 2], t, store.serialize_cdr(odom, "nav_msgs/msg/Odometry"))
            writer.write(people, t, store.serialize_cdr(rb.people(store, t, []), people.msgtype))
    streams = read_bag(bag)
    assert [float(s.position[0]) for _, s in streams.robot] == [0.0, 1.0, 2.0, 3.0]


@pytest.mark.parametrize("fork", [False, True])
def test_nav2_dynamic_obstacles_as_people(tmp_path: Path, fork: bool) -> None:
    store = rb.typestore(obstacle_fork=fork)
    messages: list[tuple[str, str, int, object]] = []
    for k in range(3):
        t = _stamp(k)
        odom = rb.odometry(store, t, 0.0, 0.0, 0.0, 0.0)
        messages.append(("/odom", "nav_msgs/msg/Odometry", t, odom))
        obstacles = rb.obstacle_array(store, t, [(9, 1.0 + 0.1 * k, 2.0, 1.0, 0.0)], fork=fork)
        messages.append(("/obstacles", "nav2_dynamic_msgs/msg/ObstacleArray", t, obstacles))
    # A fork's layout decodes with the definition its bag embeds.
    streams = read_bag(rb.write_bag(tmp_path / "bag", store, messages), people_topic="/obstacles")
    assert streams.people_type == "nav2_dynamic_msgs/msg/ObstacleArray"
    key = "9" if fork else "ab" + "00" * 14 + "09"
    assert dict(streams.track_ids) == {key: 9 if fork else 0}
    (human,) = streams.people[2][1]
    np.testing.assert_allclose(human.position, [1.2, 2.0])
    np.testing.assert_allclose(human.velocity, [1.0, 0.0])


def test_nav2_dynamic_obstacles_without_definitions_use_the_shipped_layout(
    tmp_path: Path,
) -> None:
    store = rb.typestore()
    t = _stamp(0)
    messages = [
        ("/odom", "nav_msgs/msg/Odometry", t, rb.odometry(store, t, 0.0, 0.0, 0.0, 0.0)),
        (
            "/people",
            "nav2_dynamic_msgs/msg/ObstacleArray",
            t,
            rb.obstacle_array(store, t, [(3, -1.0, 0.5, 0.0, 0.2)]),
        ),
    ]
    bag = rb.write_bag(tmp_path / "bag", store, messages, storage="sqlite3")
    rb.strip_definitions(bag)
    (human,) = read_bag(bag).people[0][1]
    np.testing.assert_allclose(human.position, [-1.0, 0.5])
    np.testing.assert_allclose(human.velocity, [0.0, 0.2])


def test_ids_too_large_for_int64_are_numbered(tmp_path: Path) -> None:
    store = rb.typestore()
    messages: list[tuple[str, str, int, object]] = []
    t = _stamp(0)
    messages.append(
        ("/odom", "nav_msgs/msg/Odometry", t, rb.odometry(store, t, 0.0, 0.0, 0.0, 0.0))
    )
    tracks = rb.tracked_persons(
        store, t, [(2**63 + 5, 1.0, 0.0, 0.0, 0.0), (5, 2.0, 0.0, 0.0, 0.0)]
    )
    messages.append(("/people", "spencer_tracking_msgs/msg/TrackedPersons", t, tracks))
    streams = read_bag(rb.write_bag(tmp_path / "bag", store, messages))
    assert dict(streams.track_ids) == {str(2**63 + 5): 0, "5": 1}
