"""A Foxglove WebSocket client written from the protocol's spec (foxglove.sdk.v1, the
ws-protocol's JSON control messages and binary message data), with the `websockets` package:
connects to a live astron view, subscribes to the channels named on the command line, decodes
every message it receives (protobuf with Foxglove's own published schemas, JSON with `json`),
and prints one JSON summary. Exits non-zero on the first message that does not decode.

usage: live_client.py URL SECONDS TOPIC...
"""

import asyncio
import json
import struct
import sys

import websockets
from google.protobuf import unknown_fields

import foxglove_schemas_protobuf.FrameTransforms_pb2 as FrameTransforms
import foxglove_schemas_protobuf.Grid_pb2 as Grid
import foxglove_schemas_protobuf.LaserScan_pb2 as LaserScan
import foxglove_schemas_protobuf.Log_pb2 as Log
import foxglove_schemas_protobuf.PoseInFrame_pb2 as PoseInFrame
import foxglove_schemas_protobuf.SceneUpdate_pb2 as SceneUpdate

CLASSES = {
    "foxglove.LaserScan": LaserScan.LaserScan,
    "foxglove.FrameTransforms": FrameTransforms.FrameTransforms,
    "foxglove.PoseInFrame": PoseInFrame.PoseInFrame,
    "foxglove.SceneUpdate": SceneUpdate.SceneUpdate,
    "foxglove.Log": Log.Log,
    "foxglove.Grid": Grid.Grid,
}

MESSAGE_DATA = 0x01


async def watch(url, seconds, topics):
    summary = {"server": None, "advertised": [], "topics": {}}
    async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        subscriptions = {}
        loop = asyncio.get_running_loop()
        until = loop.time() + seconds
        while loop.time() < until:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=max(0.01, until - loop.time()))
            except asyncio.TimeoutError:
                break
            except websockets.ConnectionClosed:
                # The robot stopped (a demo that finished): what came is the summary.
                summary["closed"] = True
                break
            if isinstance(frame, str):
                message = json.loads(frame)
                if message["op"] == "serverInfo":
                    summary["server"] = message["name"]
                elif message["op"] == "advertise":
                    wanted = []
                    for channel in message["channels"]:
                        summary["advertised"].append(channel["topic"])
                        if channel["topic"] in topics:
                            sub_id = len(subscriptions) + 1
                            subscriptions[sub_id] = channel
                            wanted.append({"id": sub_id, "channelId": channel["id"]})
                    if wanted:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": wanted}))
                continue
            if frame[0] != MESSAGE_DATA:
                continue
            sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
            data = frame[13:]
            channel = subscriptions[sub_id]
            entry = summary["topics"].setdefault(
                channel["topic"],
                {"schema": channel["schemaName"], "encoding": channel["encoding"], "count": 0, "log_time_min": log_time},
            )
            entry["count"] += 1
            entry["log_time_max"] = log_time
            if channel["encoding"] == "json":
                decoded = json.loads(data)
                if channel["topic"] == "runtime/status":
                    entry["ticks"] = decoded["ticks"]
                continue
            cls = CLASSES[channel["schemaName"]]
            decoded = cls()
            decoded.ParseFromString(bytes(data))
            if len(unknown_fields.UnknownFieldSet(decoded)) != 0:
                raise SystemExit(f"{channel['topic']}: fields unknown to {channel['schemaName']}")
            if channel["schemaName"] == "foxglove.LaserScan":
                entry["ranges"] = len(decoded.ranges)
                entry["frame_id"] = decoded.frame_id
            elif channel["schemaName"] == "foxglove.SceneUpdate":
                ids = entry.setdefault("entity_ids", [])
                for e in decoded.entities:
                    if e.id not in ids:
                        ids.append(e.id)
            elif channel["schemaName"] == "foxglove.FrameTransforms":
                pairs = entry.setdefault("pairs", [])
                for t in decoded.transforms:
                    pair = f"{t.parent_frame_id}->{t.child_frame_id}"
                    if pair not in pairs:
                        pairs.append(pair)
            elif channel["schemaName"] == "foxglove.Grid":
                entry["columns"] = decoded.column_count
                entry["rows"] = len(decoded.data) // max(1, decoded.row_stride)
                entry["fields"] = [f.name for f in decoded.fields]
                values = struct.unpack_from(f"<{len(decoded.data) // 4}f", decoded.data)
                finite = [v for v in values if v == v]
                entry["finite_cells"] = len(finite)
                entry["value_range"] = [min(finite), max(finite)] if finite else None
            elif channel["schemaName"] == "foxglove.Log":
                entry.setdefault("messages", []).append(decoded.message)
    print(json.dumps(summary, sort_keys=True))


if __name__ == "__main__":
    asyncio.run(watch(sys.argv[1], float(sys.argv[2]), set(sys.argv[3:])))
