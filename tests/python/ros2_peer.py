"""An independent ROS 2 peer for skyshow's DDS tests: Eclipse Cyclone DDS
(PyPI `cyclonedds`) with ROS 2's wire names, and nothing of skyshow's.

  ros2_peer.py joints N TIMEOUT_S              read N sensor_msgs/JointState on /joint_states
  ros2_peer.py topics SECONDS                  read the telemetry topics for SECONDS
  ros2_peer.py camera DIR NAMESPACE SECONDS    publish a recorded sequence as a camera's topics
  ros2_peer.py estop AFTER_S                   publish std_msgs/Empty on /skyshow/estop
  ros2_peer.py observations N TIMEOUT_S        read N vision_msgs/Detection3DArray

Every reader waits for a matched writer before counting; every result is
one JSON object on stdout. The encoding of each message type is checked a
second time by `rosbags` (a ROS 2 CDR decoder of its own) on the raw bytes.
"""

import csv
import json
import os
import sys
import time
from dataclasses import dataclass, field

from cyclonedds.domain import DomainParticipant
from cyclonedds.topic import Topic
from cyclonedds.sub import DataReader
from cyclonedds.pub import DataWriter
from cyclonedds.core import Qos, Policy
from cyclonedds.idl import IdlStruct
import cyclonedds.idl.types as t

# ROS 2 sends XCDR1 (plain CDR), as every RMW does.
QOS_READ = Qos(Policy.Reliability.Reliable(0), Policy.History.KeepLast(100),
               Policy.DataRepresentation(use_cdrv0_representation=True))
QOS_SENSOR = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5),
                 Policy.DataRepresentation(use_cdrv0_representation=True))


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: t.int32
    nanosec: t.uint32


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: t.int32
    nanosec: t.uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header
    name: t.sequence[str]
    position: t.sequence[t.float64]
    velocity: t.sequence[t.float64]
    effort: t.sequence[t.float64]


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str


@dataclass
class Empty(IdlStruct, typename="std_msgs::msg::dds_::Empty_"):
    structure_needs_at_least_one_member: t.uint8


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: t.float64
    y: t.float64
    z: t.float64


@dataclass
class PointStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PointStamped_"):
    header: Header
    point: Point


@dataclass
class Image(IdlStruct, typename="sensor_msgs::msg::dds_::Image_"):
    header: Header
    height: t.uint32
    width: t.uint32
    encoding: str
    is_bigendian: t.uint8
    step: t.uint32
    data: t.sequence[t.uint8]


@dataclass
class FastImage(Image, typename="sensor_msgs::msg::dds_::Image_"):
    """The same type, its `data` encoded as one block: Cyclone's Python
    serializer takes a sequence of uint8 element by element (50 ms a
    colour image), `bytes` at once (1 ms), with the same bytes on the wire.
    Only the topic's own class carries the type's description."""
    data: bytes


@dataclass
class RegionOfInterest(IdlStruct, typename="sensor_msgs::msg::dds_::RegionOfInterest_"):
    x_offset: t.uint32
    y_offset: t.uint32
    height: t.uint32
    width: t.uint32
    do_rectify: bool


@dataclass
class CameraInfo(IdlStruct, typename="sensor_msgs::msg::dds_::CameraInfo_"):
    header: Header
    height: t.uint32
    width: t.uint32
    distortion_model: str
    d: t.sequence[t.float64]
    k: t.array[t.float64, 9]
    r: t.array[t.float64, 9]
    p: t.array[t.float64, 12]
    binning_x: t.uint32
    binning_y: t.uint32
    roi: RegionOfInterest


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: t.float64
    y: t.float64
    z: t.float64
    w: t.float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose
    covariance: t.array[t.float64, 36]


@dataclass
class ObjectHypothesis(IdlStruct, typename="vision_msgs::msg::dds_::ObjectHypothesis_"):
    class_id: str
    score: t.float64


@dataclass
class ObjectHypothesisWithPose(IdlStruct, typename="vision_msgs::msg::dds_::ObjectHypothesisWithPose_"):
    hypothesis: ObjectHypothesis
    pose: PoseWithCovariance


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: t.float64
    y: t.float64
    z: t.float64


@dataclass
class BoundingBox3D(IdlStruct, typename="vision_msgs::msg::dds_::BoundingBox3D_"):
    center: Pose
    size: Vector3


@dataclass
class Detection3D(IdlStruct, typename="vision_msgs::msg::dds_::Detection3D_"):
    header: Header
    results: t.sequence[ObjectHypothesisWithPose]
    bbox: BoundingBox3D
    id: str


@dataclass
class Detection3DArray(IdlStruct, typename="vision_msgs::msg::dds_::Detection3DArray_"):
    header: Header
    detections: t.sequence[Detection3D]


def participant():
    return DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))


def wait_matched(entity, timeout_s):
    """Waits until a reader or writer has a match (discovery done)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            if isinstance(entity, DataReader):
                n = entity.get_subscription_matched_status().current_count
            else:
                n = entity.get_publication_matched_status().current_count
        except Exception:
            n = 0
        if n > 0:
            return True
        time.sleep(0.02)
    return False


def take(reader, cls, n, timeout_s):
    """Up to `n` samples of `cls` from `reader` within `timeout_s`, each with
    its arrival time (ns, this clock); polled every millisecond."""
    got, end = [], time.monotonic() + timeout_s
    while len(got) < n and time.monotonic() < end:
        for s in reader.take(N=100):
            if isinstance(s, cls):
                got.append((s, time.time_ns()))
        time.sleep(0.001)
    return got


def second_opinion(sample, msgtype):
    """Decodes the sample's CDR bytes with rosbags' own ROS 2 decoder."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_HUMBLE)
    raw = sample.serialize(use_version_2=False)
    if isinstance(raw, memoryview):
        raw = bytes(raw)
    return store.deserialize_cdr(raw, msgtype)


def joints(n, timeout_s):
    dp = participant()
    reader = DataReader(dp, Topic(dp, "rt/joint_states", JointState), qos=QOS_READ)
    matched = wait_matched(reader, timeout_s)
    taken = take(reader, JointState, n, timeout_s)
    got, arrived = [s for s, _ in taken], [a for _, a in taken]
    out = {"matched": matched, "count": len(got)}
    if got:
        stamps = [s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in got]
        # From the tick's stamp to this reader (polled every millisecond).
        lat = sorted((a - t) / 1e6 for t, a in zip(stamps, arrived))
        out["latency_ms_p50"] = lat[len(lat) // 2]
        out["latency_ms_p99"] = lat[min(len(lat) - 1, int(len(lat) * 0.99))]
        last = got[-1]
        out["names"] = list(last.name)
        out["positions"] = [list(s.position) for s in got]
        out["stamps_ns"] = stamps
        check = second_opinion(last, "sensor_msgs/msg/JointState")
        out["rosbags_names"] = list(check.name)
        out["rosbags_positions"] = [float(x) for x in check.position]
    print(json.dumps(out))


def topics(seconds):
    dp = participant()
    readers = {
        "ball": DataReader(dp, Topic(dp, "rt/skyshow/ball", PointStamped), qos=QOS_READ),
        "catch": DataReader(dp, Topic(dp, "rt/skyshow/catch", PointStamped), qos=QOS_READ),
        "hand_target": DataReader(dp, Topic(dp, "rt/skyshow/hand_target", PointStamped), qos=QOS_READ),
        "state": DataReader(dp, Topic(dp, "rt/skyshow/state", String), qos=QOS_READ),
        "transitions": DataReader(dp, Topic(dp, "rt/skyshow/transitions", String), qos=QOS_READ),
    }
    for r in readers.values():
        wait_matched(r, 20)
    got = {k: [] for k in readers}
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for k, r in readers.items():
            for s in r.take(N=100):
                if isinstance(s, (PointStamped, String)):
                    got[k].append(s)
        time.sleep(0.01)
    out = {k: len(v) for k, v in got.items()}
    out["transition_lines"] = [s.data for s in got["transitions"]][:50]
    out["states"] = [s.data for s in got["state"]][:50]
    if got["ball"]:
        b = got["ball"][-1]
        out["ball_frame"] = b.header.frame_id
        out["ball_xyz"] = [b.point.x, b.point.y, b.point.z]
        check = second_opinion(b, "geometry_msgs/msg/PointStamped")
        out["rosbags_ball_xyz"] = [check.point.x, check.point.y, check.point.z]
    if got["transitions"]:
        out["rosbags_transition"] = second_opinion(got["transitions"][0], "std_msgs/msg/String").data
    print(json.dumps(out))


def camera(folder, namespace, seconds):
    """Publishes a recorded sequence (frames.csv, color PNGs, depth PNGs in
    mm, camera.yaml) as realsense-ros's three topics, in real time, with
    header stamps on this clock."""
    import cv2
    import numpy as np
    import yaml
    cam = yaml.safe_load(open(os.path.join(folder, "camera.yaml")))
    rows = list(csv.DictReader(open(os.path.join(folder, "frames.csv"))))
    dp = participant()
    ns = namespace.rstrip("/")
    wc = DataWriter(dp, Topic(dp, f"rt{ns}/color/image_raw", Image), qos=QOS_SENSOR)
    wd = DataWriter(dp, Topic(dp, f"rt{ns}/aligned_depth_to_color/image_raw", Image), qos=QOS_SENSOR)
    wi = DataWriter(dp, Topic(dp, f"rt{ns}/color/camera_info", CameraInfo), qos=QOS_SENSOR)
    intr = cam.get("intrinsics", cam)
    fx, fy, cx, cy = (float(intr[k]) for k in ("fx", "fy", "cx", "cy"))
    w, h = int(intr.get("width", cam.get("width", 640))), int(intr.get("height", cam.get("height", 480)))
    info = CameraInfo(Header(Time(0, 0), "camera_color_optical_frame"), h, w, "plumb_bob",
                      [0.0] * 5, [fx, 0, cx, 0, fy, cy, 0, 0, 1], [1, 0, 0, 0, 1, 0, 0, 0, 1],
                      [fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0], 0, 0, RegionOfInterest(0, 0, 0, 0, False))
    # Decoded up front (at most 400 frames), so the topics keep the
    # recording's 30 Hz.
    rows = rows[:400]
    frames = []
    for row in rows:
        color = cv2.imread(os.path.join(folder, row["color"]), cv2.IMREAD_COLOR)
        depth = cv2.imread(os.path.join(folder, row["depth"]), cv2.IMREAD_UNCHANGED)
        frames.append((color.tobytes(), depth.astype(np.uint16).tobytes()))
    # camera_info first, until skyshow has it and its image readers match.
    end = time.monotonic() + 20
    while time.monotonic() < end and not (wait_matched(wc, 0.05) and wait_matched(wd, 0.05)):
        wi.write(info)
        time.sleep(0.05)
    sent, start = 0, time.monotonic()
    t0 = float(rows[0]["t_s"]) if rows else 0.0
    k = 0
    while time.monotonic() - start < seconds and rows:
        row = rows[k % len(rows)]
        lap = k // len(rows)
        k += 1
        due = start + (float(row["t_s"]) - t0) + lap * (float(rows[-1]["t_s"]) - t0 + 1 / 30)
        wait = due - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        color, depth = frames[(k - 1) % len(rows)]
        now = time.time_ns()
        stamp = Time(now // 10**9, now % 10**9)
        hdr = Header(stamp, "camera_color_optical_frame")
        info.header = hdr
        wi.write(info)
        wc.write(FastImage(hdr, h, w, "bgr8", 0, w * 3, color))
        wd.write(FastImage(hdr, h, w, "16UC1", 0, w * 2, depth))
        sent += 1
    print(json.dumps({"frames_sent": sent}))


def estop(after_s):
    dp = participant()
    w = DataWriter(dp, Topic(dp, "rt/skyshow/estop", Empty), qos=QOS_READ)
    matched = wait_matched(w, 30)
    time.sleep(after_s)
    w.write(Empty(0))
    time.sleep(0.5)
    print(json.dumps({"matched": matched, "sent": True}))


def observations(n, timeout_s):
    dp = participant()
    reader = DataReader(dp, Topic(dp, "rt/skyshow/observations", Detection3DArray), qos=QOS_READ)
    matched = wait_matched(reader, timeout_s)
    got = [s for s, _ in take(reader, Detection3DArray, n, timeout_s)]
    out = {"matched": matched, "count": len(got),
           "with_balls": sum(1 for s in got if any(d.id != "head" for d in s.detections))}
    if got:
        check = second_opinion(got[-1], "vision_msgs/msg/Detection3DArray")
        out["rosbags_detections"] = len(check.detections)
        out["detections"] = len(got[-1].detections)
    print(json.dumps(out))


if __name__ == "__main__":
    cmd, args = sys.argv[1], sys.argv[2:]
    if cmd == "joints":
        joints(int(args[0]), float(args[1]))
    elif cmd == "topics":
        topics(float(args[0]))
    elif cmd == "camera":
        camera(args[0], args[1], float(args[2]))
    elif cmd == "estop":
        estop(float(args[0]))
    elif cmd == "observations":
        observations(int(args[0]), float(args[1]))
    else:
        sys.exit(f"unknown command {cmd}")
