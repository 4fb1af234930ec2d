"""ROS 2 tf logs (CDR ``tf2_msgs/msg/TFMessage``) through the optional mcap-ros2-support package."""

from __future__ import annotations

from pathlib import Path

import pytest

from mcap_helpers import make_log_module
from sec_format.converters.mcap_extract import extract
from sec_format.core.errors import ReadError

pytest.importorskip("mcap_ros2")
ml = make_log_module()


@pytest.fixture(scope="module")
def ros2_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("ros2") / "tf.mcap"
    ml.write_ros2_log(path, frames=600, seed=2)
    return path


def test_tf_messages_give_put_on_top(ros2_log: Path) -> None:
    sec = extract(ros2_log)
    assert sec.same_chain(ml.expected_sec())
    assert sec.meta["source"]["frames"] == 600


def test_broken_cdr_message_is_named(tmp_path: Path) -> None:
    """A TFMessage whose array length runs past the message: a ReadError naming channel and message."""
    from mcap.writer import Writer

    path = tmp_path / "bad.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("tf2_msgs/msg/TFMessage", "ros2msg", ml.TF_MSGDEF.encode())
        cid = w.register_channel("/tf", "cdr", sid)
        w.add_metadata("sec.geometry", {"hand": '{"sphere": 0.04}'})
        w.add_message(cid, 1, b"\x00\x01\x00\x00\xff\xff\xff\x7f", 1)  # CDR header, 2^31-1 transforms
        w.finish()
    with pytest.raises(ReadError, match=r"'/tf' \(tf2_msgs/msg/TFMessage\), message 0.*not a CDR tf2_msgs"):
        extract(path)


def test_ros2idl_schemas_are_refused_clearly(tmp_path: Path) -> None:
    from mcap.writer import Writer

    path = tmp_path / "idl.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("tf2_msgs/msg/TFMessage", "ros2idl", b"module tf2_msgs {};")
        w.register_channel("/tf", "cdr", sid)
        w.finish()
    with pytest.raises(ReadError, match="unknown schema encoding 'ros2idl'"):
        extract(path)
