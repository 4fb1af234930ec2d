"""The arm's trajectory as a ROS 2 message: ``trajectory_msgs/msg/JointTrajectory`` in an MCAP log.

:func:`write_joint_trajectory` adds a ``/joint_trajectory`` channel (message
encoding ``cdr``, schema encoding ``ros2msg`` with the full definition text:
the message, ``std_msgs/Header``, ``builtin_interfaces/Time``,
``trajectory_msgs/JointTrajectoryPoint`` and ``builtin_interfaces/Duration``)
to a log being written, so that ROS 2 tools (``ros2 bag``, a
``joint_trajectory_controller``, Foxglove) and readers such as
``mcap-ros2-support`` and ``rosbags`` read the plan's joint trajectory as
the controller would get it. A bimanual plan has one such channel per arm,
``/HAND/joint_trajectory`` (:func:`arm_topic`: ``/hand/joint_trajectory`` and
``/hand2/joint_trajectory`` for the scene's hand ids ``hand`` and ``hand2``),
each with the robot's own joint names, as a namespaced controller per arm
takes them. Encoding needs the ``mcap-ros2-support`` package (the ``ros2`` extra).
"""

from __future__ import annotations

from typing import Any

__all__ = ["JOINT_TRAJECTORY", "JOINT_TRAJECTORY_MSGDEF", "TOPIC", "trajectory_message", "write_joint_trajectory",
           "arm_topic"]

JOINT_TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
TOPIC = "/joint_trajectory"
_SEP = "=" * 80 + "\n"

#: the ros2msg definition text, as ROS 2 records it in a bag: the message, then each type it uses
JOINT_TRAJECTORY_MSGDEF = (
    "# The header is used to specify the coordinate frame and the reference time for\n"
    "# the trajectory durations\n"
    "std_msgs/Header header\n\n"
    "# The names of the active joints in each trajectory point. These names are\n"
    "# ordered and must correspond to the values in each trajectory point.\n"
    "string[] joint_names\n\n"
    "# Array of trajectory points, which describe the positions, velocities,\n"
    "# accelerations and/or efforts of the joints at each time point.\n"
    "JointTrajectoryPoint[] points\n\n"
    + _SEP + "MSG: std_msgs/Header\n"
    "# Standard metadata for higher-level stamped data types.\n"
    "builtin_interfaces/Time stamp\n\n"
    "# Transform frame with which this data is associated.\n"
    "string frame_id\n\n"
    + _SEP + "MSG: builtin_interfaces/Time\n"
    "int32 sec\n"
    "uint32 nanosec\n\n"
    + _SEP + "MSG: trajectory_msgs/JointTrajectoryPoint\n"
    "float64[] positions\n"
    "float64[] velocities\n"
    "float64[] accelerations\n"
    "float64[] effort\n"
    "builtin_interfaces/Duration time_from_start\n\n"
    + _SEP + "MSG: builtin_interfaces/Duration\n"
    "int32 sec\n"
    "uint32 nanosec\n")


def _duration(t: float) -> dict[str, int]:
    ns = round(t * 1_000_000_000)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def trajectory_message(arm: Any, frame_id: str = "world") -> dict[str, Any]:
    """The ``JointTrajectory`` message (as a dict) of an :class:`~sec_format.execution.arm_plan.ArmTrajectory`."""
    return {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": frame_id},
            "joint_names": list(arm.joint_names),
            "points": [{"positions": [float(v) for v in p], "velocities": [float(v) for v in v_],
                        "accelerations": [float(v) for v in a], "effort": [], "time_from_start": _duration(float(t))}
                       for t, p, v_, a in zip(arm.times, arm.positions, arm.velocities, arm.accelerations)]}


def arm_topic(hand: str) -> str:
    """The ``JointTrajectory`` topic of one arm of a bimanual plan: ``/HAND/joint_trajectory``."""
    return f"/{hand}{TOPIC}"


def write_joint_trajectory(writer: Any, arm: Any, t_ns: int = 0, topic: str | None = None) -> None:
    """Add the trajectory as one ROS 2 ``JointTrajectory`` message on ``topic`` (default :data:`TOPIC`) to a
    ``LogWriter``."""
    from ..core.errors import Location, ReadError

    try:
        from mcap_ros2._dynamic import serialize_dynamic
    except ImportError:
        raise ReadError("writing the ROS 2 JointTrajectory needs mcap-ros2-support: pip install 'sec-format[ros2]'",
                        Location(), "missing-dependency") from None
    encode = serialize_dynamic(JOINT_TRAJECTORY, JOINT_TRAJECTORY_MSGDEF)[JOINT_TRAJECTORY]
    channel = writer.ros2_channel(topic or TOPIC, JOINT_TRAJECTORY, JOINT_TRAJECTORY_MSGDEF)
    writer.write_bytes(channel, t_ns, encode(trajectory_message(arm)))
