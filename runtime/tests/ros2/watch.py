"""Watches ROS 2 topics over Zenoh as a ROS 2 user's tool would (`ros2 topic echo` through
zenoh-bridge-ros2dds): subscribes keys in the bridge-ros2dds style and decodes every sample
with rosbags' CDR. Used by runtime/tests/ros2_bridge.rs against `astron demo --ros2`.

  watch.py --connect tcp/127.0.0.1:PORT --duration S --out RESULT.json \
      scan=sensor_msgs/msg/LaserScan odom=nav_msgs/msg/Odometry ...

RESULT.json: per key, samples received, decoded, the first decode error, and a few fields of
the last message (its frame id, and for a Path the number of poses). Exit 0 when it ran.
"""

import argparse
import json
import sys
import threading
import time

import zenoh
from rosbags.typesys import Stores, get_typestore

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--connect", required=True)
    parser.add_argument("--duration", type=float, required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("topics", nargs="+", help="KEY=ROS_TYPE")
    args = parser.parse_args()
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([args.connect]))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("connect/timeout_ms", "-1")
    deadline = time.monotonic() + 30
    while True:
        try:
            session = zenoh.open(config)
            break
        except zenoh.ZError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)
    lock = threading.Lock()
    seen = {}
    subscribers = []
    for spec in args.topics:
        key, ros_type = spec.split("=", 1)
        seen[key] = {"type": ros_type, "received": 0, "decoded": 0, "first_error": None, "last": None}

        def on_sample(sample, key=key, ros_type=ros_type):
            entry = seen[key]
            with lock:
                entry["received"] += 1
                try:
                    message = TYPESTORE.deserialize_cdr(bytes(sample.payload.to_bytes()), ros_type)
                except Exception as error:  # counted and reported, the test judges
                    entry["first_error"] = entry["first_error"] or str(error)
                    return
                entry["decoded"] += 1
                last = {}
                header = getattr(message, "header", None)
                if header is not None:
                    last["frame_id"] = header.frame_id
                if hasattr(message, "poses"):
                    last["poses"] = len(message.poses)
                if hasattr(message, "ranges"):
                    last["ranges"] = len(message.ranges)
                if hasattr(message, "linear"):
                    last["vx"] = message.linear.x
                entry["last"] = last

        subscribers.append(session.declare_subscriber(key, on_sample))
    time.sleep(args.duration)
    for subscriber in subscribers:
        subscriber.undeclare()
    session.close()
    with lock, open(args.out, "w") as out:
        json.dump(seen, out, indent=1)
    print(f"watch: {json.dumps({k: v['decoded'] for k, v in seen.items()})}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
