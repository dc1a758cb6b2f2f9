"""Reads an `astron export --foxglove` file with independent readers: the `mcap` package for
the file and Foxglove's own published protobuf schemas (`foxglove-schemas-protobuf`) for every
`foxglove.*` message. Prints one JSON summary on stdout; exits non-zero on the first message
that does not decode.

usage: read_export.py EXPORT.mcap
"""

import json
import sys

from google.protobuf import unknown_fields
from mcap.reader import make_reader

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
    "foxglove.Grid": Grid.Grid,
    "foxglove.Log": Log.Log,
}


def stamp_ns(timestamp):
    return timestamp.seconds * 1_000_000_000 + timestamp.nanos


def main(path):
    channels = {}
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        for schema, channel, message in reader.iter_messages():
            entry = channels.setdefault(
                channel.topic,
                {
                    "schema": schema.name if schema else None,
                    "schema_encoding": schema.encoding if schema else None,
                    "message_encoding": channel.message_encoding,
                    "count": 0,
                    "log_time_min": None,
                    "log_time_max": None,
                },
            )
            entry["count"] += 1
            t = message.log_time
            entry["log_time_min"] = t if entry["log_time_min"] is None else min(entry["log_time_min"], t)
            entry["log_time_max"] = t if entry["log_time_max"] is None else max(entry["log_time_max"], t)
            if channel.message_encoding == "json":
                json.loads(message.data)
                continue
            if channel.message_encoding != "protobuf" or schema.encoding != "protobuf":
                raise SystemExit(f"{channel.topic}: encoding {channel.message_encoding}/{schema.encoding}")
            cls = CLASSES.get(schema.name)
            if cls is None:
                raise SystemExit(f"{channel.topic}: schema {schema.name} is not one this reader knows")
            decoded = cls()
            decoded.ParseFromString(message.data)
            # Nothing the published schema does not know: every byte is a known field.
            if len(unknown_fields.UnknownFieldSet(decoded)) != 0:
                raise SystemExit(f"{channel.topic}: fields unknown to {schema.name}")
            summarise(entry, schema.name, decoded)
    print(json.dumps({"channels": channels}, sort_keys=True))


def summarise(entry, name, m):
    if name == "foxglove.LaserScan":
        entry.setdefault("frame_ids", [])
        if m.frame_id not in entry["frame_ids"]:
            entry["frame_ids"].append(m.frame_id)
        entry["ranges_max_len"] = max(entry.get("ranges_max_len", 0), len(m.ranges))
        entry.setdefault("first_stamp_ns", stamp_ns(m.timestamp))
    elif name == "foxglove.FrameTransforms":
        pairs = entry.setdefault("pairs", [])
        for t in m.transforms:
            pair = f"{t.parent_frame_id}->{t.child_frame_id}"
            if pair not in pairs:
                pairs.append(pair)
    elif name == "foxglove.PoseInFrame":
        entry["last"] = [m.pose.position.x, m.pose.position.y]
        entry["frame_id"] = m.frame_id
    elif name == "foxglove.SceneUpdate":
        ids = entry.setdefault("entity_ids", [])
        texts = entry.setdefault("texts", [])
        for e in m.entities:
            if e.id not in ids:
                ids.append(e.id)
            for t in e.texts:
                if t.text not in texts:
                    texts.append(t.text)
        # The last update: what the scene shows at the end.
        entry["last_entities"] = {
            e.id: {
                "cubes": len(e.cubes),
                "cylinders": len(e.cylinders),
                "spheres": len(e.spheres),
                "lines": len(e.lines),
                "alpha": [p.color.a for p in list(e.cubes) + list(e.cylinders)],
                "texts": [t.text for t in e.texts],
            }
            for e in m.entities
        }
    elif name == "foxglove.Grid":
        entry["size"] = [m.column_count, len(m.data) // max(1, m.row_stride)]
        entry["fields"] = [f.name for f in m.fields]
    elif name == "foxglove.Log":
        entry.setdefault("messages", []).append(m.message)


if __name__ == "__main__":
    main(sys.argv[1])
