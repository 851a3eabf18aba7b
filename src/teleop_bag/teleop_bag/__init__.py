"""MCAP bags exactly as rosbag2 (Jazzy) writes them, without a ROS runtime.

Needs ``mcap``, numpy and PyYAML; the message definitions and type hashes are read from the
installed interface packages (through ``ament_index_python`` when it is there), or passed in.

Modules
-------
teleop_bag.writer
    :class:`~teleop_bag.writer.Ros2McapWriter`: serialized messages into a rosbag2-exact
    ``.mcap`` (schemas, channels with QoS and type hash, ``rosbag2`` metadata record),
    flushed chunk by chunk so that a SIGKILL loses at most the chunk in progress.
teleop_bag.cdr
    CDR templates of fixed-size standard messages: ``n`` messages encoded at once with numpy.
teleop_bag.batch
    Whole chunks of template messages (``Ros2McapWriter.write_steps``).
teleop_bag.definitions
    ``ros2msg`` message definitions and ``RIHS01`` type hashes of installed types.
teleop_bag.metadata
    The QoS YAML and the bag metadata document rosbag2 writes.
teleop_bag.recover
    What a (possibly truncated) bag holds, and a finished copy of its readable part.
teleop_bag.errors
    The exception types.

Examples
--------
>>> import pathlib, tempfile
>>> import numpy as np
>>> from teleop_bag.cdr import joint_state_template
>>> from teleop_bag.recover import bag_health
>>> from teleop_bag.writer import Ros2McapWriter
>>> path = pathlib.Path(tempfile.mkdtemp()) / "demo.mcap"
>>> tpl = joint_state_template("joint")               # sensor_msgs/msg/JointState
>>> stamps = np.arange(1, 4) * 10_000_000             # ns
>>> with Ros2McapWriter(path) as bag:
...     _ = bag.add_topic("/joint", tpl.type_name)
...     for t, row in zip(stamps, tpl.encode(stamps, position=[0.1, 0.2, 0.3])):
...         bag.write("/joint", row.tobytes(), int(t))
>>> bag_health(path).topics
{'/joint': 3}
"""
