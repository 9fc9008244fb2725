"""ROS bags for the tests, written by rosbags' own writers (ROS 1, ROS 2 with sqlite3 or MCAP storage)."""

from pathlib import Path


def write_bag(path: Path, kind: str, topics: dict[str, list], msgtype="sensor_msgs/msg/JointState"):
    """A bag of ``kind`` (ros1, sqlite3, mcap) with (receive time ns, message) lists per topic."""
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2
    from rosbags.typesys import Stores, get_typestore

    if kind == "ros1":
        ts = get_typestore(Stores.ROS1_NOETIC)
        with Writer1(path) as writer:
            for topic, messages in topics.items():
                connection = writer.add_connection(topic, msgtype, typestore=ts)
                for ns, msg in messages:
                    writer.write(connection, ns, ts.serialize_ros1(msg, msgtype))
        return
    ts = get_typestore(Stores.ROS2_HUMBLE)
    plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
    with Writer2(path, version=9, storage_plugin=plugin) as writer:
        for topic, messages in topics.items():
            connection = writer.add_connection(topic, msgtype, typestore=ts)
            for ns, msg in messages:
                writer.write(connection, ns, ts.serialize_cdr(msg, msgtype))
