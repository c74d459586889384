"""Bad input to the ROS 2 reader and writer: one line each, naming what and where."""

from __future__ import annotations

import sys
from pathlib import Path

import _ros_bags as rb
import pytest

from interpnav.io.ros import BagError, BagMessageError, RosDependencyError, read_bag
from interpnav.io.ros.msgdefs import humble_typestore, msg_definitions, new_message
from interpnav.types import InterpnavError

START_NS = 50 * rb.NS


def _one_line(error: pytest.ExceptionInfo[BaseException]) -> str:
    text = str(error.value)
    assert "\n" not in text
    assert isinstance(error.value, InterpnavError)
    return text


def _robot_and_people(
    store: rb.Typestore, stamps_ns: list[int]
) -> list[tuple[str, str, int, object]]:
    messages: list[tuple[str, str, int, object]] = []
    for k, stamp in enumerate(stamps_ns):
        log = START_NS + k * 100_000_000
        messages.append(
            ("/odom", "nav_msgs/msg/Odometry", log, rb.odometry(store, stamp, 0.0, 0.0, 0.0, 0.0))
        )
        messages.append(("/people", "people_msgs/msg/People", log, rb.people(store, log, [])))
    return messages


def test_not_a_bag(tmp_path: Path) -> None:
    with pytest.raises(BagError) as error:
        read_bag(tmp_path / "missing")
    assert _one_line(error) == f"{tmp_path / 'missing'}: no such bag"

    with pytest.raises(BagError) as error:
        read_bag(tmp_path)
    assert _one_line(error) == f"{tmp_path}: not a rosbag2 bag (no metadata.yaml in it)"

    text = tmp_path / "notes.txt"
    text.write_text("hello\n")
    with pytest.raises(BagError) as error:
        read_bag(text)
    assert _one_line(error).startswith(f"{text}: not a rosbag2 bag (")

    fake = tmp_path / "fake.mcap"
    fake.write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError) as error:
        read_bag(fake)
    assert _one_line(error).startswith(f"{fake}: not a rosbag2 bag (")


def test_a_bag_directory_without_its_metadata_points_at_its_mcap_file(tmp_path: Path) -> None:
    store = rb.typestore()
    stamps = [START_NS + k * 100_000_000 for k in range(3)]
    bag = rb.write_bag(tmp_path / "bag", store, _robot_and_people(store, stamps))
    (bag / "metadata.yaml").unlink()
    (mcap,) = bag.glob("*.mcap")
    with pytest.raises(BagError) as error:
        read_bag(bag)
    assert _one_line(error) == (
        f"{bag}: not a rosbag2 bag (no metadata.yaml in it; give the MCAP file itself, e.g. {mcap})"
    )
    assert len(read_bag(mcap).robot) == 3


def test_a_bag_without_the_topic_names_the_topics_it_has(tmp_path: Path) -> None:
    store = rb.typestore()
    bag = rb.write_bag(tmp_path / "bag", store, _robot_and_people(store, [START_NS]))
    with pytest.raises(BagError) as error:
        read_bag(bag, people_topic="/humans")
    assert _one_line(error) == (
        f"{bag}: no topic /humans; the bag has /odom (nav_msgs/msg/Odometry), "
        "/people (people_msgs/msg/People)"
    )
    with pytest.raises(BagError, match=r"no topic /goal_pose; the bag has /odom"):
        read_bag(bag, require_goal=True)


def test_an_unknown_message_type(tmp_path: Path) -> None:
    store = rb.typestore()
    messages = _robot_and_people(store, [START_NS])
    string = store.types["std_msgs/msg/String"](data="a person")
    messages[1] = ("/people", "std_msgs/msg/String", START_NS, string)
    bag = rb.write_bag(tmp_path / "bag", store, messages, storage="sqlite3")
    with pytest.raises(BagError) as error:
        read_bag(bag)
    assert _one_line(error) == (
        f"{bag}: topic /people has message type std_msgs/msg/String, unknown to interpnav "
        "here (expected people_msgs/msg/People or spencer_tracking_msgs/msg/TrackedPersons "
        "or nav2_dynamic_msgs/msg/ObstacleArray)"
    )
    with pytest.raises(BagError, match=r"topic /people has message type std_msgs/msg/String"):
        read_bag(bag, odom_topic="/people")


def test_a_stamp_that_goes_back_is_an_error_naming_topic_and_time(tmp_path: Path) -> None:
    store = rb.typestore()
    stamps = [START_NS, START_NS + 200_000_000, START_NS + 100_000_000]
    bag = rb.write_bag(tmp_path / "bag", store, _robot_and_people(store, stamps))
    with pytest.raises(BagError) as error:
        read_bag(bag)
    assert _one_line(error) == (
        f"{bag}: topic /odom: stamp 50.100000000 s of message 3 goes back from 50.200000000 s"
    )


def test_unstamped_messages_are_an_error(tmp_path: Path) -> None:
    store = rb.typestore()
    bag = rb.write_bag(tmp_path / "bag", store, _robot_and_people(store, [0, 0]))
    with pytest.raises(BagError) as error:
        read_bag(bag)
    assert _one_line(error) == (
        f"{bag}: topic /odom: message 2 repeats the stamp 0; its messages are unstamped, "
        "and interpnav orders by header stamps"
    )


def test_a_repeated_stamp_is_not_an_error(tmp_path: Path) -> None:
    store = rb.typestore()
    bag = rb.write_bag(tmp_path / "bag", store, _robot_and_people(store, [START_NS] * 3))
    assert dict(read_bag(bag).dropped_repeated) == {"/odom": 2}


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_an_empty_bag(tmp_path: Path, storage: str) -> None:
    store = rb.typestore()
    topics = [("/people", "people_msgs/msg/People"), ("/odom", "nav_msgs/msg/Odometry")]
    bag = rb.write_bag(tmp_path / "bag", store, [], storage=storage, topics=topics)
    with pytest.raises(BagError) as error:
        read_bag(bag)
    assert _one_line(error) == (
        f"{bag}: the bag is empty (no messages; topics: /odom (nav_msgs/msg/Odometry), "
        "/people (people_msgs/msg/People))"
    )


def test_a_topic_without_messages(tmp_path: Path) -> None:
    store = rb.typestore()
    messages = [m for m in _robot_and_people(store, [START_NS]) if m[0] == "/odom"]
    bag = rb.write_bag(
        tmp_path / "bag", store, messages, topics=[("/people", "people_msgs/msg/People")]
    )
    with pytest.raises(BagError) as error:
        read_bag(bag)
    assert _one_line(error) == f"{bag}: topic /people has no messages"

    with_goal = rb.write_bag(
        tmp_path / "goal",
        store,
        _robot_and_people(store, [START_NS]),
        topics=[("/goal_pose", "geometry_msgs/msg/PoseStamped")],
    )
    assert read_bag(with_goal).goals == ()
    with pytest.raises(BagError) as error:
        read_bag(with_goal, require_goal=True)
    assert _one_line(error) == f"{with_goal}: topic /goal_pose has no messages"


def test_an_unsupported_frame(tmp_path: Path) -> None:
    store = rb.typestore()
    messages = _robot_and_people(store, [START_NS])
    messages[1] = (
        "/people",
        "people_msgs/msg/People",
        START_NS,
        rb.people(store, START_NS, [], frame_id="camera"),
    )
    bag = rb.write_bag(tmp_path / "bag", store, messages)
    with pytest.raises(BagError) as error:
        read_bag(bag)
    assert _one_line(error) == (
        f"{bag}: topic /people at 50.000000000 s is in frame 'camera'; supported are the "
        "odometry's fixed frame 'odom' and the robot's frame 'base_footprint'"
    )


def test_a_person_named_twice_in_one_message(tmp_path: Path) -> None:
    store = rb.typestore()
    messages = _robot_and_people(store, [START_NS])
    twice = rb.people(store, START_NS, [("4", 0.0, 0.0, 0.0, 0.0), ("4", 1.0, 0.0, 0.0, 0.0)])
    messages[1] = ("/people", "people_msgs/msg/People", START_NS, twice)
    with pytest.raises(BagError) as error:
        read_bag(rb.write_bag(tmp_path / "bag", store, messages))
    assert _one_line(error).endswith("topic /people at 50.000000000 s names person '4' twice")


def test_bad_message_directories(tmp_path: Path) -> None:
    with pytest.raises(BagMessageError) as error:
        msg_definitions(tmp_path / "nowhere")
    assert _one_line(error) == f"{tmp_path / 'nowhere'}: no such message directory"

    with pytest.raises(BagMessageError) as error:
        msg_definitions(tmp_path)
    assert _one_line(error) == f"{tmp_path}: no <package>/msg/<Name>.msg file in it"

    loose = tmp_path / "loose"
    loose.mkdir()
    (loose / "Thing.msg").write_text("float64 x\n")
    with pytest.raises(BagMessageError) as error:
        msg_definitions(loose)
    assert _one_line(error) == (
        f"{loose / 'Thing.msg'}: a .msg file must sit in <package>/msg/ to name its type"
    )

    broken = tmp_path / "broken" / "my_msgs" / "msg"
    broken.mkdir(parents=True)
    (broken / "Crowd.msg").write_text("float64[ x\n")
    with pytest.raises(BagMessageError) as error:
        humble_typestore([tmp_path / "broken"])
    assert _one_line(error) == f"{broken / 'Crowd.msg'}: not a valid .msg definition"

    (broken / "Crowd.msg").write_text("float64 x\nPersn[] people\n")
    with pytest.raises(BagMessageError) as error:
        humble_typestore([tmp_path / "broken"])
    assert _one_line(error) == (
        f"{broken / 'Crowd.msg'}: field 'people' has the undefined type my_msgs/msg/Persn"
    )

    clash = tmp_path / "clash" / "std_msgs" / "msg"
    clash.mkdir(parents=True)
    (clash / "String.msg").write_text("int32 data\n")
    with pytest.raises(BagMessageError) as error:
        humble_typestore([tmp_path / "clash"])
    assert _one_line(error).startswith(f"{clash / 'String.msg'}: ")


def test_new_message_rejects_unknown_types_and_fields() -> None:
    store = humble_typestore()
    with pytest.raises(BagMessageError, match=r"^message type my_msgs/msg/Nope is not defined$"):
        new_message(store, "my_msgs/msg/Nope")
    with pytest.raises(BagMessageError, match=r"^std_msgs/msg/String has no field 'text'$"):
        new_message(store, "std_msgs/msg/String", text="x")


def test_without_rosbags_the_error_names_the_extra(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # None in sys.modules makes the import fail as if the package were not installed.
    monkeypatch.setitem(sys.modules, "rosbags.rosbag2", None)
    with pytest.raises(RosDependencyError) as error:
        read_bag(tmp_path)
    assert _one_line(error) == (
        "ROS 2 bags need the optional package rosbags: pip install 'interpnav[ros]'"
    )


def test_the_core_and_the_ros_package_import_without_rosbags() -> None:
    # rosbags is imported only when a ROS 2 function runs: importing is free of it.
    import subprocess

    code = (
        "import sys, interpnav, interpnav.cli, interpnav.io, interpnav.io.ros; "
        "assert not [m for m in sys.modules if m.split('.')[0] == 'rosbags'], 'rosbags imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
