"""ROS 2 interoperability against another DDS implementation.

Eclipse Cyclone DDS (PyPI `cyclonedds`, the DDS under ROS 2's
rmw_cyclonedds) subscribes to what `pitchvision run --ros2` publishes while
it replays the fixture frames, and publishes the camera pose that
`--pose-source ros2:TOPIC` reads. The messages are declared here from their
.msg definitions (soccer_msgs.py), under ROS 2's DDS names, so the test
checks the Rust side's names and layouts against the definitions, and the
values against the run's own JSON lines.

Each test runs on a DDS domain of its own (ROS_DOMAIN_ID) and is bounded in
time. Cyclone DDS is confined to the loopback interface, without multicast
(RustDDS announces itself on 127.0.0.1's well-known discovery ports as well),
so the traffic under test crosses loopback only. The binary is the debug
build with feature `ros2` (`make test` builds it).
"""

import os

# Before cyclonedds is imported: its configuration, inline.
os.environ["CYCLONEDDS_URI"] = (
    "<CycloneDDS><Domain Id='any'>"
    "<General><Interfaces><NetworkInterface name='lo'/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<Peers><Peer address='127.0.0.1'/></Peers></Discovery>"
    "</Domain></CycloneDDS>"
)

import json
import math
import random
import struct
import subprocess
import time
from pathlib import Path

import pytest
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

import soccer_msgs as msgs

ROOT = Path(__file__).resolve().parents[2]
BINARY = ROOT / "target" / "debug" / "pitchvision"
MODEL = ROOT / "fixtures" / "models" / "yolov3_tiny_rgbs.onnx"
FRAMES = ROOT / "fixtures" / "frames"
# What the detector assumes without a radius in the model (KidSize).
DEFAULT_BALL_RADIUS_M = 0.11


def domain_id():
    # Away from the default domain 0 and from one another.
    return random.Random(os.getpid() ^ time.time_ns()).randrange(100, 200)


def f32(value):
    """The float32 a JSON number was printed from (serde prints the
    shortest text that reads back to the same float32)."""
    return struct.unpack("f", struct.pack("f", value))[0]


def seconds(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def reliable():
    return Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.History.KeepAll,
        Policy.Durability.Volatile,
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )


def ball_radius(model):
    import onnxruntime

    meta = onnxruntime.InferenceSession(str(model)).get_modelmeta().custom_metadata_map
    return float(meta.get("pitchvision.ball_radius_m", DEFAULT_BALL_RADIUS_M))


def env_for(domain):
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), RUST_LOG="warn")


def check_yaw(orientation, x, y):
    yaw = math.atan2(y, x)
    assert (orientation.x, orientation.y) == (0.0, 0.0)
    assert math.isclose(orientation.z, math.sin(yaw / 2), abs_tol=1e-12)
    assert math.isclose(orientation.w, math.cos(yaw / 2), abs_tol=1e-12)


def take_all(reader, count, timeout_s=20.0):
    got = []
    deadline = time.monotonic() + timeout_s
    while len(got) < count and time.monotonic() < deadline:
        got.extend(reader.take(N=count))
        time.sleep(0.02)
    return got


@pytest.fixture(autouse=True)
def binary_with_ros2():
    assert BINARY.exists(), f"{BINARY} is missing: cargo build --features pitchvision-host/ros2"


def test_cyclone_dds_receives_every_frame_as_in_the_json_lines(tmp_path):
    domain = domain_id()
    participant = DomainParticipant(domain)
    readers = {
        name: DataReader(participant, Topic(participant, "rt/" + name, kind), qos=reliable())
        for name, kind in msgs.TOPICS.items()
    }
    lines_path = tmp_path / "lines.jsonl"
    run = subprocess.run(
        [
            str(BINARY), "run",
            "--source", f"dir:{FRAMES}",
            "--model", str(MODEL),
            "--emit", str(lines_path),
            "--overlay-every", "0",
            "--ros2",
            "--ros2-wait-subscribers", "30",
        ],
        env=env_for(domain), capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stderr[-4000:]
    assert "no subscriber" not in run.stderr, run.stderr[-4000:]
    lines = [json.loads(line) for line in lines_path.read_text().splitlines()]
    frames = sorted(p for p in FRAMES.glob("*.png") if not p.name.endswith(".labels.png"))
    assert len(lines) == len(frames) > 0
    got = {name: take_all(reader, len(lines)) for name, reader in readers.items()}
    for name, samples in got.items():
        assert len(samples) == len(lines), f"{name}: {len(samples)} of {len(lines)} messages"

    radius = f32(ball_radius(MODEL))
    for k, line in enumerate(lines):
        t = line["timestamp_s"]
        for name, samples in got.items():
            header = samples[k].header
            assert abs(seconds(header.stamp) - t) < 1e-9, (name, k)
            expected_frame = "camera_optical_frame" if name.endswith("_in_image") else "base_footprint"
            assert header.frame_id == expected_frame

        # Obstacles: one per object, at its nearest point, facing the robot.
        obstacles = got["obstacles_relative"][k].obstacles
        objects = line["obstacles"]["objects"]
        assert len(obstacles) == len(objects), line["frame"]
        for obstacle, obj in zip(obstacles, objects):
            x, y = map(f32, obj["nearest_m"])
            centre = obstacle.bb.center
            assert (centre.position.x, centre.position.y, centre.position.z) == (x, y, 0.0)
            check_yaw(centre.orientation, x, y)
            assert obstacle.bb.size.y == f32(obj["width_m"])
            assert (obstacle.bb.size.x, obstacle.bb.size.z) == (0.0, 0.0)
            assert obstacle.confidence.confidence == -1.0

        # Detections, by class, in the order of the line.
        detections = line["detections"]
        by_class = {c: [d for d in detections if d["class"] == c] for c in ("ball", "goalpost", "robot")}
        images = {
            "ball": got["balls_in_image"][k].balls,
            "goalpost": got["goal_posts_in_image"][k].posts,
            "robot": got["robots_in_image"][k].robots,
        }
        grounds = {
            "ball": got["balls_relative"][k].balls,
            "goalpost": got["goal_posts_relative"][k].posts,
            "robot": got["robots_relative"][k].robots,
        }
        for cls, expected in by_class.items():
            assert len(images[cls]) == len(expected), (line["frame"], cls)
            on_ground = [d for d in expected if d["ground_m"] is not None]
            assert len(grounds[cls]) == len(on_ground), (line["frame"], cls)
            for message, d in zip(images[cls], expected):
                x0, y0, x1, y1 = map(f32, d["bbox"])
                centre = ((x0 + x1) / 2 - 0.5, (y0 + y1) / 2 - 0.5)
                assert message.confidence.confidence == f32(d["score"])
                if cls == "ball":
                    assert (message.center.x, message.center.y) == centre
                else:
                    position = message.bb.center.position
                    assert (position.x, position.y) == centre
                    assert (message.bb.size_x, message.bb.size_y) == (x1 - x0, y1 - y0)
                    assert message.bb.center.theta == 0.0
            for message, d in zip(grounds[cls], on_ground):
                x, y = map(f32, d["ground_m"])
                assert message.confidence.confidence == f32(d["score"])
                if cls == "ball":
                    assert (message.center.x, message.center.y, message.center.z) == (x, y, radius)
                else:
                    position = message.bb.center.position
                    assert (position.x, position.y, position.z) == (x, y, 0.0)
                    check_yaw(message.bb.center.orientation, x, y)
    # Something of every kind was compared.
    assert sum(len(s.obstacles) for s in got["obstacles_relative"]) > 0
    for name in ("balls_relative", "robots_in_image", "goal_posts_in_image"):
        assert any(len(getattr(s, field)) for s in got[name] for field in ("balls", "posts", "robots") if hasattr(s, field))


def camera_transform(stamp_s, pitch_deg, height_m=0.55, parent="base_footprint", child="camera_optical_frame"):
    """The camera `height_m` up and pitched down `pitch_deg`: its optical
    frame (x right, y down, z forward) in the ground frame (x forward, y
    left, z up), written out by hand: R = Ry(pitch) · R_opt."""
    p = math.radians(pitch_deg)
    c, s = math.cos(p), math.sin(p)
    # Columns: the optical x, y, z axes in the ground frame.
    ox = (0.0, -1.0, 0.0)
    oy = (-s, 0.0, -c)
    oz = (c, 0.0, -s)
    r = [[ox[i], oy[i], oz[i]] for i in range(3)]
    w = math.sqrt(max(0.0, 1 + r[0][0] + r[1][1] + r[2][2])) / 2
    qx = (r[2][1] - r[1][2]) / (4 * w)
    qy = (r[0][2] - r[2][0]) / (4 * w)
    qz = (r[1][0] - r[0][1]) / (4 * w)
    sec = math.floor(stamp_s)
    message = msgs.TransformStamped(
        header=msgs.Header(stamp=msgs.Time(sec=sec, nanosec=round((stamp_s - sec) * 1e9)), frame_id=parent),
        child_frame_id=child,
        transform=msgs.Transform(
            translation=msgs.Vector3(x=0.0, y=0.0, z=height_m),
            rotation=msgs.Quaternion(x=qx, y=qy, z=qz, w=w),
        ),
    )
    matrix = [r[0] + [0.0], r[1] + [0.0], r[2] + [height_m], [0.0, 0.0, 0.0, 1.0]]
    return message, matrix


def three_frames(tmp_path, names):
    """The fixture frames `names` without sidecars: replay times 0, 1/30, 2/30 s."""
    frames = tmp_path / "frames"
    frames.mkdir()
    for k, name in enumerate(names):
        (frames / f"{k}.png").write_bytes((FRAMES / f"{name}.png").read_bytes())
    return frames


def replay_with_poses(frames, out, domain, writer, extra_args, messages):
    """Replays `frames` with poses from ROS 2: once pitchvision's
    subscription matches `writer`, writes `messages` in order. The run's
    stderr, summary and JSON lines."""
    process = subprocess.Popen(
        [
            str(BINARY), "run",
            "--source", f"dir:{frames}",
            "--camera", str(ROOT / "fixtures" / "cameras" / "wide_640x480.yaml"),
            "--max-pose-wait-ms", "30000",
            "--out", str(out),
            "--overlay-every", "0",
            *extra_args,
        ],
        env=env_for(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        deadline = time.monotonic() + 30
        while writer.get_publication_matched_status().current_count == 0:
            assert time.monotonic() < deadline, "pitchvision's pose subscription was never matched"
            assert process.poll() is None, process.communicate()[1][-4000:]
            time.sleep(0.05)
        for message in messages:
            writer.write(message)
        _, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, stderr[-4000:]
    summary = json.loads((out / "summary.json").read_text())
    lines = [json.loads(line) for line in (out / "frames.jsonl").read_text().splitlines()]
    return stderr, summary, lines


def assert_poses(lines, matrices):
    """Each line's pose is its matrix, to 1e-6."""
    assert len(lines) == len(matrices)
    for line, matrix in zip(lines, matrices):
        for got_row, want_row in zip(line["pose"], matrix):
            for got, want in zip(got_row, want_row):
                assert abs(got - want) < 1e-6, (line["pose"], matrix)


def test_poses_from_cyclone_dds_are_matched_and_bad_ones_counted(tmp_path):
    frames = three_frames(tmp_path, ["robots_near_640x480", "ball_near_640x480", "lines_only_640x480"])
    domain = domain_id()
    participant = DomainParticipant(domain)
    writer = DataWriter(participant, Topic(participant, "rt/camera_pose", msgs.TransformStamped), qos=reliable())
    first, first_matrix = camera_transform(0.0, 30.0)
    second, second_matrix = camera_transform(0.0383, 32.0)
    nan, _ = camera_transform(0.01, 30.0)
    nan.transform.translation.x = float("nan")
    wrong, _ = camera_transform(0.02, 30.0, child="head")
    long, _ = camera_transform(0.05, 30.0)
    long.transform.rotation.w *= 1.1
    stale, _ = camera_transform(-2.0, 30.0)
    last, _ = camera_transform(0.2, 30.0)
    # Every refusal comes before the pose that decides the last frame (0.2 s:
    # at or after its time, beyond the skew), so all are counted when the
    # run ends; one writer's samples arrive in order.
    stderr, summary, lines = replay_with_poses(
        frames, tmp_path / "out", domain, writer,
        ["--pose-source", "ros2:/camera_pose", "--max-pose-skew-ms", "20"],
        [first, nan, wrong, second, long, stale, last],
    )
    assert (summary["frames"], summary["processed"], summary["skipped_no_pose"]) == (3, 2, 1), summary
    assert summary["refused_poses"] == 4, stderr[-4000:]
    for reason in ["not finite", "\"head\"", "unit quaternion", "stale pose"]:
        assert reason in stderr, (reason, stderr[-4000:])
    assert [line["frame"] for line in lines] == ["0", "1"]
    assert_poses(lines, [first_matrix, second_matrix])


def test_tf_poses_and_empty_obstacle_arrays_without_a_model(tmp_path):
    # A frame with no obstacle first: its array goes out empty.
    frames = three_frames(tmp_path, ["lines_only_640x480", "robots_near_640x480", "ball_near_640x480"])
    domain = domain_id()
    participant = DomainParticipant(domain)
    reader = DataReader(
        participant, Topic(participant, "rt/obstacles_relative", msgs.ObstacleArray3D), qos=reliable()
    )
    writer = DataWriter(participant, Topic(participant, "rt/tf", msgs.TFMessage), qos=reliable())
    odom, _ = camera_transform(0.0, 0.0, parent="odom", child="base_footprint")
    first, first_matrix = camera_transform(0.0, 30.0)
    second, second_matrix = camera_transform(0.0333, 34.0, parent="/base_footprint")
    last, _ = camera_transform(0.2, 30.0)
    _, summary, lines = replay_with_poses(
        frames, tmp_path / "out", domain, writer,
        ["--pose-source", "ros2-tf", "--ros2", "--ros2-wait-subscribers", "30"],
        [msgs.TFMessage(transforms=t) for t in [[odom, first], [second, odom], [last]]],
    )
    # Other pairs on /tf are ignored, not refused.
    assert (summary["processed"], summary["skipped_no_pose"], summary["refused_poses"]) == (2, 1, 0), summary
    assert_poses(lines, [first_matrix, second_matrix])
    arrays = take_all(reader, len(lines))
    assert len(arrays) == len(lines) == 2
    for array, line in zip(arrays, lines):
        assert abs(seconds(array.header.stamp) - line["timestamp_s"]) < 1e-9
        assert len(array.obstacles) == len(line["obstacles"]["objects"])
    assert len(lines[0]["obstacles"]["objects"]) == 0 and len(lines[1]["obstacles"]["objects"]) > 0
