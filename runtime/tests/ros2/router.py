"""A Zenoh router for the reconnection test (runtime/tests/ros2_bridge.rs): eclipse-zenoh in
router mode, listening on one endpoint until SIGTERM, as `zenohd` or rmw_zenoh's `rmw_zenohd`
would on a robot.

  router.py --listen tcp/127.0.0.1:PORT
"""

import argparse
import json
import signal
import sys
import threading

import zenoh


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--listen", required=True)
    args = parser.parse_args()
    config = zenoh.Config()
    config.insert_json5("mode", '"router"')
    config.insert_json5("listen/endpoints", json.dumps([args.listen]))
    config.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(config)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    print(f"router: listening on {args.listen}", file=sys.stderr, flush=True)
    stop.wait()
    session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
