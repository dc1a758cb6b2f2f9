"""Checks astron's bridge in rmw_zenoh style from the outside (runtime/tests/ros2_bridge.rs).

Keys, liveliness tokens and the attachment are built here from rmw_zenoh's conventions with
independent parts: rosbags computes the type hashes (REP-2011), eclipse-zenoh's `zenoh.ext`
decodes the attachment. Usage:

  rmw_zenoh_probe.py --connect tcp/127.0.0.1:PORT --out RESULT.json

It waits for the bridge's node token, lists every liveliness token, publishes one LaserScan on
the scan topic's rmw_zenoh key (with an attachment) and one on a key of another type, then
listens to /astron/status (std_msgs/String) for a few seconds and records each sample's key and
decoded attachment. Exit 0 when it could talk to the bridge at all; the test judges the rest.
"""

import argparse
import json
import sys
import time

import zenoh
from rosbags.typesys import Stores, get_typestore
from zenoh.ext import Int64, z_deserialize, z_serialize

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def dds_name(ros_type):
    package, kind, name = ros_type.split("/")
    return f"{package}::{kind}::dds_::{name}_"


def topic_key(domain, topic, ros_type):
    return f"{domain}/{topic.strip('/')}/{dds_name(ros_type)}/{TYPESTORE.hash_rihs01(ros_type)}"


def laser_scan(stamp_ns, frame_id="laser"):
    Time = TYPESTORE.types["builtin_interfaces/msg/Time"]
    Header = TYPESTORE.types["std_msgs/msg/Header"]
    LaserScan = TYPESTORE.types["sensor_msgs/msg/LaserScan"]
    import numpy as np

    ranges = np.full(360, 3.0, dtype=np.float32)
    return LaserScan(
        header=Header(stamp=Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=frame_id),
        angle_min=-3.14159265,
        angle_max=-3.14159265 + 359 * (2 * 3.14159265 / 360),
        angle_increment=2 * 3.14159265 / 360,
        time_increment=0.0,
        scan_time=0.05,
        range_min=0.05,
        range_max=10.0,
        ranges=ranges,
        intensities=np.zeros(0, dtype=np.float32),
    )


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--connect", required=True)
    parser.add_argument("--domain", type=int, default=0)
    parser.add_argument("--out", required=True)
    parser.add_argument("--listen-s", type=float, default=3.0)
    args = parser.parse_args()

    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([args.connect]))
    config.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(config)
    tokens = []
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline:
        tokens = [str(reply.ok.key_expr) for reply in session.liveliness().get("@ros2_lv/**") if reply.ok]
        if any("/NN/" in token for token in tokens):
            break
        time.sleep(0.2)

    samples = []

    def on_status(sample):
        attachment = None
        if sample.attachment is not None:
            try:
                sequence, source_ns, gid = z_deserialize(tuple[Int64, Int64, bytes], sample.attachment)
                attachment = {"sequence": int(sequence), "source_ns": int(source_ns), "gid": bytes(gid).hex()}
            except Exception as error:  # the test reports what failed
                attachment = {"error": str(error)}
        samples.append({"key": str(sample.key_expr), "attachment": attachment})

    status_key = topic_key(args.domain, "/astron/status", "std_msgs/msg/String")
    subscriber = session.declare_subscriber(status_key, on_status)

    scan_key = topic_key(args.domain, "/scan", "sensor_msgs/msg/LaserScan")
    wrong_key = topic_key(args.domain, "/scan", "geometry_msgs/msg/Twist")
    gid = bytes(range(16))
    for key, sequence in ((scan_key, 1), (wrong_key, 2)):
        payload = bytes(TYPESTORE.serialize_cdr(laser_scan(time.time_ns()), "sensor_msgs/msg/LaserScan"))
        attachment = z_serialize((Int64(sequence), Int64(time.time_ns()), gid))
        session.put(key, payload, attachment=attachment)
    time.sleep(args.listen_s)
    subscriber.undeclare()
    session.close()
    result = {
        "tokens": sorted(tokens),
        "status_key": status_key,
        "scan_key": scan_key,
        "wrong_key": wrong_key,
        "status_samples": samples,
    }
    with open(args.out, "w") as out:
        json.dump(result, out, indent=1)
    print(f"probe: {len(tokens)} token(s), {len(samples)} status sample(s)", file=sys.stderr)
    return 0 if tokens else 1


if __name__ == "__main__":
    sys.exit(main())
