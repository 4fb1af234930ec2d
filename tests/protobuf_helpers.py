"""Protobuf schemas for test logs, built as FileDescriptorSets the way protoc would (no generated code).

The message layouts are those of Foxglove's published schemas (foxglove.FrameTransform, FrameTransforms,
PoseInFrame, Vector3, Quaternion, Pose) and of ``schemas/sec.ContactFrame.proto``.
"""

from __future__ import annotations

from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory, timestamp_pb2

_T = descriptor_pb2.FieldDescriptorProto


def _file(name: str, package: str, deps: list[str], messages: dict[str, list[tuple[str, int, int, str | None, bool]]]
          ) -> descriptor_pb2.FileDescriptorProto:
    f = descriptor_pb2.FileDescriptorProto(name=name, package=package, syntax="proto3", dependency=deps)
    for mname, fields in messages.items():
        m = f.message_type.add(name=mname)
        for fname, number, ftype, type_name, repeated in fields:
            fd = m.field.add(name=fname, number=number, type=ftype,
                             label=_T.LABEL_REPEATED if repeated else _T.LABEL_OPTIONAL)
            if type_name:
                fd.type_name = type_name
    return f


D, S, M = _T.TYPE_DOUBLE, _T.TYPE_STRING, _T.TYPE_MESSAGE
TS = ".google.protobuf.Timestamp"


def _timestamp_file() -> descriptor_pb2.FileDescriptorProto:
    fd = descriptor_pb2.FileDescriptorProto()
    timestamp_pb2.DESCRIPTOR.CopyToProto(fd)
    return fd


def foxglove_files() -> list[descriptor_pb2.FileDescriptorProto]:
    vec = _file("foxglove/Vector3.proto", "foxglove", [], {"Vector3": [("x", 1, D, None, False),
                                                                      ("y", 2, D, None, False),
                                                                      ("z", 3, D, None, False)]})
    quat = _file("foxglove/Quaternion.proto", "foxglove", [], {"Quaternion": [
        ("x", 1, D, None, False), ("y", 2, D, None, False), ("z", 3, D, None, False), ("w", 4, D, None, False)]})
    pose = _file("foxglove/Pose.proto", "foxglove", ["foxglove/Quaternion.proto", "foxglove/Vector3.proto"],
                 {"Pose": [("position", 1, M, ".foxglove.Vector3", False),
                           ("orientation", 2, M, ".foxglove.Quaternion", False)]})
    tf = _file("foxglove/FrameTransform.proto", "foxglove",
               ["foxglove/Quaternion.proto", "foxglove/Vector3.proto", "google/protobuf/timestamp.proto"],
               {"FrameTransform": [("timestamp", 1, M, TS, False), ("parent_frame_id", 2, S, None, False),
                                   ("child_frame_id", 3, S, None, False),
                                   ("translation", 4, M, ".foxglove.Vector3", False),
                                   ("rotation", 5, M, ".foxglove.Quaternion", False)]})
    tfs = _file("foxglove/FrameTransforms.proto", "foxglove", ["foxglove/FrameTransform.proto"],
                {"FrameTransforms": [("transforms", 1, M, ".foxglove.FrameTransform", True)]})
    pif = _file("foxglove/PoseInFrame.proto", "foxglove", ["foxglove/Pose.proto", "google/protobuf/timestamp.proto"],
                {"PoseInFrame": [("timestamp", 1, M, TS, False), ("frame_id", 2, S, None, False),
                                 ("pose", 3, M, ".foxglove.Pose", False)]})
    return [vec, quat, pose, tf, tfs, pif]


def contact_file() -> descriptor_pb2.FileDescriptorProto:
    return _file("sec/ContactFrame.proto", "sec", ["google/protobuf/timestamp.proto"], {
        "Pair": [("a", 1, S, None, False), ("b", 2, S, None, False)],
        "ContactFrame": [("timestamp", 1, M, TS, False), ("present", 2, S, None, True),
                         ("touching", 3, M, ".sec.Pair", True)]})


def schema_bytes(files: list[descriptor_pb2.FileDescriptorProto]) -> bytes:
    """A serialized FileDescriptorSet with the well-known timestamp file, as an MCAP schema record holds it."""
    fds = descriptor_pb2.FileDescriptorSet()
    fds.file.append(_timestamp_file())
    fds.file.extend(files)
    return fds.SerializeToString()


def message_class(files: list[descriptor_pb2.FileDescriptorProto], name: str) -> Any:
    pool = descriptor_pool.DescriptorPool()
    pool.Add(_timestamp_file())
    for f in files:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def fill(msg: Any, value: Any) -> Any:
    """Set a protobuf message from the plain JSON form of our channels ({sec, nsec} timestamps, [a, b] pairs)."""
    for key, v in value.items():
        field = msg.DESCRIPTOR.fields_by_name[key]
        if field.message_type is not None and field.message_type.full_name == "google.protobuf.Timestamp":
            getattr(msg, key).seconds, getattr(msg, key).nanos = v["sec"], v["nsec"]
        elif field.message_type is not None and _repeated(field):
            for item in v:
                sub = getattr(msg, key).add()
                fill(sub, {"a": item[0], "b": item[1]} if isinstance(item, list) else item)
        elif field.message_type is not None:
            fill(getattr(msg, key), v)
        elif _repeated(field):
            getattr(msg, key).extend(v)
        else:
            setattr(msg, key, v)
    return msg


def _repeated(field: Any) -> bool:
    rep = getattr(field, "is_repeated", None)
    return bool(rep) if rep is not None else field.label == field.LABEL_REPEATED
