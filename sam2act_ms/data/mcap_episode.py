"""One demo episode as an MCAP file that Foxglove opens (inspection and archiving, not training).

Topics (log time = state index / control_freq, on a per-episode clock starting at 0):

* ``/camera/<cam>/image``        foxglove.CompressedImage (JPEG), at every rendered state
* ``/camera/<cam>/depth``        foxglove.RawImage 16UC1 (millimetres, 0 = no hit), at every rendered state
* ``/camera/<cam>/calibration``  foxglove.CameraCalibration (OpenCV intrinsics), at every rendered state
* ``/tf``                        foxglove.FrameTransforms: world -> each camera's optical frame (rendered
                                 states) and world -> tcp (every state)
* ``/joint_states``              foxglove.JointStates, every state
* ``/tcp_pose``                  foxglove.PoseInFrame (world), every state
* ``/action``                    JSON ``sam2act_ms.Action``: joint targets, gripper command, ignore_collision
* ``/keyframe``                  JSON ``sam2act_ms.Keyframe``: index, state, pose, gripper, ignore_collision, target

plus the metadata record ``episode`` (task, seed, variation, success, counts, instruction).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.JointState_pb2 import JointState
from foxglove_schemas_protobuf.JointStates_pb2 import JointStates
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
from mcap_protobuf.schema import register_schema

from sam2act_ms.data.episode import Episode
from sam2act_ms.geometry.rotation import matrix_to_quaternion
from sam2act_ms.utils.io import atomic_path

JPEG_QUALITY = 90

_ACTION_SCHEMA = {
    "title": "sam2act_ms.Action",
    "type": "object",
    "properties": {
        "step": {"type": "integer"},
        "joint_targets": {"type": "array", "items": {"type": "number"}},
        "gripper": {"type": "number"},
        "ignore_collision": {"type": "boolean"},
    },
}
_KEYFRAME_SCHEMA = {
    "title": "sam2act_ms.Keyframe",
    "type": "object",
    "properties": {
        "keyframe": {"type": "integer"},
        "step": {"type": "integer"},
        "tcp_pose": {"type": "array", "items": {"type": "number"}, "description": "xyz + wxyz"},
        "gripper_open": {"type": "boolean"},
        "ignore_collision": {"type": "boolean"},
        "target_pose": {"type": "array", "items": {"type": "number"}},
        "target_gripper_open": {"type": "boolean"},
    },
}


def _stamp(time_ns: int) -> Timestamp:
    return Timestamp(seconds=time_ns // 1_000_000_000, nanos=time_ns % 1_000_000_000)


def _pose(pose_wxyz: np.ndarray) -> Pose:
    x, y, z, qw, qx, qy, qz = (float(v) for v in pose_wxyz)
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def _transform(time_ns: int, child: str, matrix: np.ndarray) -> FrameTransform:
    """world -> child from a 4x4 child-to-world matrix."""
    qw, qx, qy, qz = matrix_to_quaternion(torch.as_tensor(np.asarray(matrix[:3, :3], dtype=np.float64))).tolist()
    t = matrix[:3, 3]
    return FrameTransform(
        timestamp=_stamp(time_ns), parent_frame_id="world", child_frame_id=child,
        translation=Vector3(x=float(t[0]), y=float(t[1]), z=float(t[2])),
        rotation=Quaternion(x=float(qx), y=float(qy), z=float(qz), w=float(qw)),
    )


def write_episode_mcap(episode: Episode, path: str | Path) -> Path:
    """Write ``episode`` (loaded with observations) to ``path`` atomically."""
    traj, kf = episode.trajectory, episode.keyframes
    if len(episode.frame_index) and not episode.observations:
        raise ValueError("write_episode_mcap needs an episode loaded with its observations")
    step_ns = int(round(1e9 / traj.control_freq))
    joint_names = episode.meta.get("joint_names") or [f"joint_{j}" for j in range(traj.qpos.shape[1])]
    sensor_data = episode.observations.get("sensor_data", {})
    sensor_param = episode.observations.get("sensor_param", {})
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="", library="sam2act-ms")
        schemas: dict[str, int] = {}
        channels: dict[str, int] = {}

        def channel(topic: str, message_class: Any = None, json_schema: dict | None = None) -> int:
            if topic not in channels:
                if message_class is not None:
                    name = message_class.DESCRIPTOR.full_name
                    if name not in schemas:
                        schemas[name] = register_schema(writer, message_class)
                    channels[topic] = writer.register_channel(topic, "protobuf", schemas[name])
                else:
                    sid = writer.register_schema(json_schema["title"], "jsonschema", json.dumps(json_schema).encode())
                    channels[topic] = writer.register_channel(topic, "json", sid)
            return channels[topic]

        def put(topic: str, time_ns: int, message: Any) -> None:
            if isinstance(message, dict):
                cid = channel(topic, json_schema=_ACTION_SCHEMA if topic == "/action" else _KEYFRAME_SCHEMA)
                data = json.dumps(message).encode()
            else:
                cid = channel(topic, type(message))
                data = message.SerializeToString()
            writer.add_message(cid, log_time=time_ns, data=data, publish_time=time_ns)

        rendered = {int(t): i for i, t in enumerate(episode.frame_index)}
        for t in range(traj.num_steps + 1):
            time_ns = t * step_ns
            transforms = []
            if t in rendered:
                i = rendered[t]
                for cam, data in sensor_data.items():
                    frame_id = f"camera_{cam}"
                    rgb = data["rgb"][i]
                    ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
                    if not ok:
                        raise RuntimeError(f"JPEG encoding failed for camera {cam} state {t}")
                    put(f"/camera/{cam}/image", time_ns, CompressedImage(
                        timestamp=_stamp(time_ns), frame_id=frame_id, data=jpeg.tobytes(), format="jpeg"))
                    if "depth" in data:
                        depth = np.ascontiguousarray(data["depth"][i][..., 0].astype(np.uint16))
                        put(f"/camera/{cam}/depth", time_ns, RawImage(
                            timestamp=_stamp(time_ns), frame_id=frame_id, width=depth.shape[1], height=depth.shape[0],
                            encoding="16UC1", step=2 * depth.shape[1], data=depth.tobytes()))
                    if cam in sensor_param:
                        k = sensor_param[cam]["intrinsic_cv"][i].astype(np.float64)
                        extrinsic = sensor_param[cam]["extrinsic_cv"][i].astype(np.float64)
                        height, width = rgb.shape[:2]
                        projection = np.hstack([k, np.zeros((3, 1))])
                        put(f"/camera/{cam}/calibration", time_ns, CameraCalibration(
                            timestamp=_stamp(time_ns), frame_id=frame_id, width=width, height=height,
                            distortion_model="plumb_bob", D=[0.0] * 5, K=k.reshape(-1).tolist(),
                            R=np.eye(3).reshape(-1).tolist(), P=projection.reshape(-1).tolist()))
                        world_to_cam = np.vstack([extrinsic, [0.0, 0.0, 0.0, 1.0]])
                        transforms.append(_transform(time_ns, frame_id, np.linalg.inv(world_to_cam)))
            tcp = traj.tcp_pose[t]
            transforms.append(FrameTransform(
                timestamp=_stamp(time_ns), parent_frame_id="world", child_frame_id="tcp",
                translation=_pose(tcp).position, rotation=_pose(tcp).orientation))
            put("/tf", time_ns, FrameTransforms(transforms=transforms))
            put("/joint_states", time_ns, JointStates(timestamp=_stamp(time_ns), joints=[
                JointState(name=name, position=float(q), velocity=float(v))
                for name, q, v in zip(joint_names, traj.qpos[t], traj.qvel[t])]))
            put("/tcp_pose", time_ns, PoseInFrame(timestamp=_stamp(time_ns), frame_id="world", pose=_pose(tcp)))
            if t < traj.num_steps:
                action = traj.actions[t]
                put("/action", time_ns, {
                    "step": t, "joint_targets": action[:-1].tolist(), "gripper": float(action[-1]),
                    "ignore_collision": bool(traj.ignore_collision[t])})
        for j, t in enumerate(kf.index):
            put("/keyframe", int(t) * step_ns, {
                "keyframe": j, "step": int(t), "tcp_pose": kf.tcp_pose[j].tolist(),
                "gripper_open": bool(kf.gripper_open[j]), "ignore_collision": bool(kf.ignore_collision[j]),
                "target_pose": kf.target_pose[j].tolist(), "target_gripper_open": bool(kf.target_gripper_open[j])})
        meta = {
            "task": traj.env_id, "seed": str(traj.seed), "success": str(bool(episode.success)),
            "num_steps": str(traj.num_steps), "num_keyframes": str(len(kf)),
            "control_freq": str(traj.control_freq), "reset_kwargs": json.dumps(traj.reset_kwargs),
        }
        for key in ("variation", "instruction"):
            if episode.meta.get(key) is not None:
                meta[key] = str(episode.meta[key])
        writer.add_metadata("episode", meta)
        writer.finish()
    return path


class _JsonDecoderFactory(McapDecoderFactory):
    def decoder_for(self, message_encoding: str, schema: Any):
        return json.loads if message_encoding == "json" else None


def read_episode_mcap(path: str | Path) -> dict[str, Any]:
    """``{"metadata": {name: dict}, "messages": {topic: [(log_time_ns, decoded)]}, "schemas": {topic: name}}``.

    Protobuf messages are decoded to their classes, JSON ones to dicts.
    """
    messages: dict[str, list] = {}
    schemas: dict[str, str] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[ProtobufDecoderFactory(), _JsonDecoderFactory()])
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            schemas[channel.topic] = schema.name
            messages.setdefault(channel.topic, []).append((message.log_time, decoded))
    return {"metadata": metadata, "messages": messages, "schemas": schemas}
