"""`plan --foxglove`: a WebSocket client subscribes to the run's channels and decodes them."""

from __future__ import annotations

import asyncio
import json
import struct
from pathlib import Path

import numpy as np

from octonav.sinks.foxglove_view import OBSTACLES, PLAN, POSE, SCAN, FoxgloveView, parse_address
from octonav.sources import Frame


def test_address() -> None:
    assert parse_address("9000") == ("127.0.0.1", 9000)
    assert parse_address("0.0.0.0:0") == ("0.0.0.0", 0)


def test_client_subscribes_and_decodes(tmp_path: Path) -> None:
    from types import SimpleNamespace

    import websockets

    view = FoxgloveView("127.0.0.1:0")
    points = np.array([[1.0, 2.0, 0.5, 9.0], [3.0, -1.0, 0.2, 9.0]], dtype=np.float32)
    frame = Frame(stamp=12.5, source="s", topic="/p", frame_id="velodyne", points=points)
    result = SimpleNamespace(frame=frame, pose=(1.0, 0.5, 0.3), memory=None,
                             obstacles_map=np.array([[2.0, 1.0, 0.25]]))  # fmt: skip
    plan_line = {"cycle": 0, "status": "walking", "pose_source": "lidar"}

    async def client() -> dict[str, object]:
        url = f"ws://127.0.0.1:{view.port}"
        async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"]) as ws:
            channels: dict[str, dict] = {}
            while len(channels) < 4:
                msg = json.loads(await asyncio.wait_for(ws.recv(), 5.0))
                if msg["op"] == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
            subs = [{"id": i, "channelId": channels[t]["id"]}
                    for i, t in enumerate((SCAN, OBSTACLES, POSE, PLAN))]  # fmt: skip
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            await asyncio.sleep(0.3)  # the server takes the subscription
            view.publish(result, plan_line)
            got: dict[int, tuple[int, bytes]] = {}
            while len(got) < 4:
                data = await asyncio.wait_for(ws.recv(), 5.0)
                if isinstance(data, bytes) and data[0] == 1:  # message data
                    sub, log_time = struct.unpack_from("<IQ", data, 1)
                    got[sub] = (log_time, data[13:])
            return {"channels": channels, "got": got}

    try:
        out = asyncio.run(client())
    finally:
        view.close()
    channels, got = out["channels"], out["got"]
    assert channels[SCAN]["schemaName"] == "foxglove.PointCloud"  # type: ignore[index]
    assert channels[OBSTACLES]["schemaName"] == "foxglove.SceneUpdate"  # type: ignore[index]
    assert channels[POSE]["schemaName"] == "foxglove.PoseInFrame"  # type: ignore[index]
    assert all(t == 12_500_000_000 for t, _ in got.values())  # type: ignore[union-attr]
    assert json.loads(got[3][1]) == plan_line  # type: ignore[index]
    # The scan's packed x y z float32 bytes arrive inside the PointCloud message.
    assert points[:, :3].astype("<f4").tobytes() in got[0][1]  # type: ignore[index]
    assert b"velodyne" in got[0][1] and b"odom" in got[2][1]  # type: ignore[index]
