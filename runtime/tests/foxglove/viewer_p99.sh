#!/usr/bin/env bash
# The loop's latency with and without a connected Foxglove viewer, back to back, interleaved.
# usage: viewer_p99.sh ASTRON ROUNDS
set -u
ASTRON=$1; ROUNDS=${2:-3}
ROOT=$(cd "$(dirname "$0")/../../.." && pwd)
PY=$ROOT/.venv/bin/python
CLIENT=$ROOT/runtime/tests/foxglove/live_client.py
for r in $(seq 1 $ROUNDS); do
  for mode in none viewer; do
    out=/tmp/vp99-$r-$mode; rm -rf $out
    load=$(cut -d' ' -f1 /proc/loadavg)
    if [ $mode = none ]; then
      $ASTRON demo --scan-hz 40 --persons-hz 5 --no-record --out $out >/tmp/vp99.log 2>&1
    else
      port=$((8800 + r))
      $ASTRON demo --scan-hz 40 --persons-hz 5 --no-record --foxglove 127.0.0.1:$port --out $out >/tmp/vp99.log 2>&1 &
      pid=$!
      for i in $(seq 1 100); do grep -q "live view on ws://" /tmp/vp99.log && break; sleep 0.1; done
      $PY $CLIENT ws://127.0.0.1:$port 60 /scan /tf /pose /scene /log /field runtime/status perception/scan perception/persons perception/objects localization/pose base/cmd_vel > /tmp/vp99-client-$r.json
      wait $pid
      grep "Foxglove live view:" /tmp/vp99.log
    fi
    python3 - "$out/execution.json" "$mode" "$r" "$load" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); s = d["loop_stats"]
f = lambda k: "/".join(f"{v:.0f}" for v in s[k][1:])
print(f"round {sys.argv[3]} {sys.argv[2]:6} load {sys.argv[4]} done {d['done']} ticks {s['ticks']} overruns {s['overruns']} "
      f"wake p99/max {f('wake_latency_us')} exec p99/max {f('execution_us')} frame age p50/p99 "
      f"{s['frame_age_us'][0]:.0f}/{s['frame_age_us'][1]:.0f} us")
PY
  done
done
