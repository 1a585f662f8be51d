"""`--foxglove`: a WebSocket client subscribes to every channel and decodes what arrives.

The messages are decoded as a Foxglove client would: protobuf, with the schema the server
advertised for the channel (a FileDescriptorSet), through google.protobuf.
"""

from __future__ import annotations

import asyncio
import base64
import json
import math
import struct
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from octonav.sinks.foxglove_view import (
    DIRECTION,
    GRID,
    GROUND,
    GROUND_PLANE,
    JOINTS,
    OBSTACLES,
    PATH,
    PLAN,
    POSE,
    SCAN,
    TF,
    TRACKS,
    FoxgloveView,
    parse_address,
)
from octonav.sources import Frame

TOPICS = (TF, SCAN, GROUND, GROUND_PLANE, GRID, OBSTACLES, TRACKS, DIRECTION, PATH, POSE,
          JOINTS, PLAN)  # fmt: skip
SCHEMAS = {TF: "foxglove.FrameTransforms", SCAN: "foxglove.PointCloud",
           GROUND: "foxglove.PointCloud", GROUND_PLANE: "foxglove.SceneUpdate",
           GRID: "foxglove.Grid", OBSTACLES: "foxglove.SceneUpdate",
           TRACKS: "foxglove.SceneUpdate", DIRECTION: "foxglove.SceneUpdate",
           PATH: "foxglove.PosesInFrame", POSE: "foxglove.PoseInFrame",
           JOINTS: "foxglove.JointStates"}  # fmt: skip
STAMP = 12.5


def test_address() -> None:
    assert parse_address("9000") == ("127.0.0.1", 9000)
    assert parse_address("0.0.0.0:0") == ("0.0.0.0", 0)
    with pytest.raises(ValueError, match="expected \\[HOST:\\]PORT"):
        parse_address("localhost:http")


@pytest.fixture(scope="module")
def processed() -> tuple[Any, np.ndarray]:
    """One simulated VLP-16 scan of the pillar yard through the real pipeline: a plan cycle."""
    from octonav.config import load_robot, load_sensor
    from octonav.runs.processing import Pipeline
    from octonav.sim.scenario import load_scenario
    from octonav.sim.sensors import Lidar, pose_matrix
    from octonav.sim.world import build_world

    config = load_sensor("vlp16")
    pose = pose_matrix(0.2, -0.1, 0.0, 0.3)
    world = build_world(load_scenario("pillar-yard"))
    scan = Lidar().scan(world, pose @ config.extrinsic, 0.0, rng=np.random.default_rng(0))
    frame = Frame(stamp=STAMP, source="sim", topic="/velodyne_points", frame_id="velodyne",
                  points=scan.points(), pose=pose)  # fmt: skip
    result = Pipeline(load_robot(), config, (3.5, 0.0), memory=True).process(frame)
    assert result.plan is not None and result.motion is not None and result.memory is not None
    return result, config.extrinsic


def _decoder(channel: dict[str, Any]) -> Any:
    """The protobuf message class of a channel, built from the schema it advertised."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    assert channel["encoding"] == "protobuf" and channel["schemaEncoding"] == "protobuf"
    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


def _serve(view: FoxgloveView, frames: list[tuple[Any, Any]]) -> dict[str, list[Any]]:
    """Subscribe to every topic, publish `frames`, and decode one message per topic and frame."""
    import websockets
    from websockets.typing import Subprotocol

    async def client() -> dict[str, list[Any]]:
        url = f"ws://127.0.0.1:{view.port}"
        async with websockets.connect(url, subprotocols=[Subprotocol("foxglove.sdk.v1")]) as ws:
            channels: dict[str, dict[str, Any]] = {}
            while len(channels) < len(TOPICS):
                msg = json.loads(await asyncio.wait_for(ws.recv(), 5.0))
                if msg["op"] == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
            assert set(channels) == set(TOPICS)
            for topic, schema in SCHEMAS.items():
                assert channels[topic]["schemaName"] == schema, topic
            subscriptions = {i: t for i, t in enumerate(TOPICS)}
            await ws.send(
                json.dumps(
                    {
                        "op": "subscribe",
                        "subscriptions": [
                            {"id": i, "channelId": channels[t]["id"]}
                            for i, t in subscriptions.items()
                        ],
                    }
                )
            )
            await asyncio.sleep(0.3)  # the server takes the subscriptions
            decoders = {t: _decoder(channels[t]) for t in SCHEMAS}
            got: dict[str, list[Any]] = {t: [] for t in TOPICS}
            expected = {t: 0 for t in TOPICS}
            for result, line in frames:
                view.publish(result, line)
                for topic in TOPICS:  # channels a frame has nothing for stay silent
                    expected[topic] += topic not in (PLAN, DIRECTION, PATH) or line is not None
            while any(len(got[t]) < expected[t] for t in TOPICS):
                data = await asyncio.wait_for(ws.recv(), 5.0)
                if isinstance(data, bytes) and data[0] == 1:  # message data
                    sub, log_time = struct.unpack_from("<IQ", data, 1)
                    topic, payload = subscriptions[sub], data[13:]
                    decoded = (json.loads(payload) if topic == PLAN
                               else decoders[topic].FromString(payload))  # fmt: skip
                    got[topic].append((log_time, decoded))
            return got

    try:
        return asyncio.run(client())
    finally:
        view.close()


def test_client_subscribes_and_decodes_every_channel(processed: tuple[Any, np.ndarray]) -> None:
    """Grid cells, ground points, circles, tracks, direction, path and the 18 joints arrive."""
    from octonav.runs.processing import Pipeline

    result, mount = processed
    line = Pipeline.plan_record(result)
    later = replace(result, frame=replace(result.frame, stamp=STAMP + 0.5), plan=None,
                    motion=None)  # fmt: skip
    got = _serve(FoxgloveView("127.0.0.1:0", mount=mount), [(result, line), (later, None)])
    first = {topic: messages[0][1] for topic, messages in got.items()}
    assert got[SCAN][0][0] == 12_500_000_000 and got[SCAN][1][0] == 13_000_000_000
    x, y, yaw = result.pose
    detection, plan, motion = result.detection, result.plan, result.motion

    tf = {(t.parent_frame_id, t.child_frame_id): t for t in first[TF].transforms}
    assert set(tf) == {("odom", "base_link"), ("base_link", "velodyne")}
    assert (tf["odom", "base_link"].translation.x, tf["odom", "base_link"].translation.y) == (
        pytest.approx(x), pytest.approx(y))  # fmt: skip
    assert 2 * math.atan2(tf["odom", "base_link"].rotation.z,
                          tf["odom", "base_link"].rotation.w) == pytest.approx(yaw)  # fmt: skip
    mounted = tf["base_link", "velodyne"].translation
    assert [mounted.x, mounted.y, mounted.z] == pytest.approx(list(mount[:3, 3]))

    points = result.frame.points
    assert first[SCAN].frame_id == "velodyne" and len(first[SCAN].data) == 12 * len(points)
    xyz = np.frombuffer(first[SCAN].data, dtype="<f4").reshape(-1, 3)
    np.testing.assert_array_equal(xyz, points[:, :3])
    ground = np.frombuffer(first[GROUND].data, dtype="<f4").reshape(-1, 3)
    assert 1000 < len(ground) == int((detection.labels == 1).sum()) < len(points)
    np.testing.assert_array_equal(ground, points[detection.labels == 1, :3])
    (cube,) = first[GROUND_PLANE].entities[0].cubes
    assert cube.pose.position.z == pytest.approx(detection.ground.height_m)

    grid = first[GRID]
    nx, ny = detection.grid.shape
    assert grid.frame_id == "base_link" and grid.column_count == nx
    assert len(grid.data) == grid.row_stride * ny and grid.row_stride == nx * grid.cell_stride
    assert [f.name for f in grid.fields] == ["height", "obstacle"]
    cells = np.frombuffer(grid.data, dtype=[("height", "<f4"), ("obstacle", "u1")]).reshape(ny, nx)
    np.testing.assert_array_equal(cells["height"].T, detection.grid.max.astype(np.float32))
    assert int(cells["obstacle"].sum()) == int(detection.grid.obstacle.sum()) > 0
    assert grid.cell_size.x == pytest.approx(detection.grid.resolution)

    cylinders = first[OBSTACLES].entities[0].cylinders
    assert len(cylinders) == len(result.obstacles_map) > 5
    drawn = [[c.pose.position.x, c.pose.position.y, c.size.x / 2] for c in cylinders]
    np.testing.assert_allclose(drawn, result.obstacles_map[:, :3], atol=1e-9)
    assert len(first[TRACKS].entities[0].cylinders) == len(result.memory)

    (arrow,) = first[DIRECTION].entities[0].arrows
    assert 2 * math.atan2(arrow.pose.orientation.z, arrow.pose.orientation.w) == pytest.approx(
        plan.decision.heading)  # fmt: skip
    assert arrow.shaft_length + arrow.head_length == pytest.approx(plan.distance_m)
    path = first[PATH].poses
    assert len(path) == len(plan.steps) + 1 and len(got[PATH]) == 1  # plan cycles only
    assert [path[-1].position.x, path[-1].position.y] == pytest.approx(list(plan.steps[-1]))
    assert first[POSE].pose.position.x == pytest.approx(x)

    # The 18 lengths where the gait is at each frame's time: its start, then 0.5 s into it.
    for (_, joints), into in zip(got[JOINTS], (0.0, 0.5), strict=True):
        assert [j.name for j in joints.joints] == list(motion.joint_names)
        assert len(joints.joints) == 18
        k = int(np.searchsorted(motion.times, into))
        assert [j.position for j in joints.joints] == pytest.approx(list(motion.joints[k]))
    moved = [a.position != b.position for a, b in zip(*(j.joints for _, j in got[JOINTS]),
                                                      strict=True)]  # fmt: skip
    assert any(moved)
    assert got[PLAN][0][1] == json.loads(json.dumps(line))
