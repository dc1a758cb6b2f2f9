"""The ROS 2 side of astron's Zenoh bridge tests (issue 15, item 6): a stand-in robot that speaks
ROS 2 messages over Zenoh, written against implementations nobody on astron wrote.

The CDR encoding is rosbags' (`get_typestore(Stores.ROS2_JAZZY)`, `serialize_cdr` /
`deserialize_cdr` with the standard message classes), the transport is eclipse-zenoh. Keys follow
the zenoh-bridge-ros2dds style: ROS topic `/scan` is Zenoh key `scan`, `--namespace ns` makes it
`ns/scan`. Nothing of astron runs in the sensor path: the world is simulated here, from an astron
scenario file (DESIGN.md §4).

Subcommands:

  drive     play the robot of a scenario in closed loop against astron's bridge: a unicycle driven
            by the newest `cmd_vel` (geometry_msgs/msg/Twist, or TwistStamped with
            `--twist-stamped`), integrated at 100 Hz on the wall clock; publishes `scan`
            (sensor_msgs/msg/LaserScan, ray cast against the scenario), `odom`
            (nav_msgs/msg/Odometry), `amcl_pose` (geometry_msgs/msg/PoseWithCovarianceStamped)
            and, once cmd_vel arrives, the goal on `goal_pose` (geometry_msgs/msg/PoseStamped);
            listens to `plan` (nav_msgs/msg/Path). Exit 0 when the robot stands within the goal
            tolerance for 1 s, 1 at the timeout.
  bench     publish 1081-beam scans, odometry and (--people-hz) astron_msgs/Persons at fixed
            rates, each header stamped with time.time_ns() right before `put`, and measure the
            baseline: a second session in this script subscribes the same keys through the same
            endpoint (one-way latency) and `cmd_vel` as TwistStamped (receive time - header
            stamp; --cmd-vel-samples keeps every pair).
  selftest  check the harness without astron: analytic ray-cast ranges, CDR round trips, the
            stale-command accounting, then `drive` against a tiny pure-pursuit controller in this
            script over two Zenoh sessions (a listening peer on a free localhost port), and once
            more with a controller that falls silent mid-drive (stale motion must be counted).
  inject    publish the issue's bad inputs (a cut-off or noise LaserScan, 100 000 ranges, a Twist
            on `scan`, NaN poses, an OccupancyGrid whose data is not width x height) and two
            valid but unusual ones (a big-endian LaserScan, a small OccupancyGrid).
  peer      a plain listening Zenoh peer standing in for the bridge.

Run alone (from the repository root, with a Python that has eclipse-zenoh, rosbags and numpy):

  python runtime/tests/ros2/harness.py selftest --scenario fixtures/scenarios/controllers-open-room.json
  python runtime/tests/ros2/harness.py drive --connect tcp/127.0.0.1:7447 \
      --scenario fixtures/scenarios/controllers-open-room.json --summary /tmp/drive.json
  python runtime/tests/ros2/harness.py bench --connect tcp/127.0.0.1:7447 --duration 10 --out /tmp/bench.json

Sessions are Zenoh *clients* connecting to the endpoint, with multicast scouting off: a client's
traffic always goes through the peer it connects to (the bridge), where two peers would find each
other by gossip and talk directly, so the bench baseline would bypass the endpoint.

Progress goes to stderr, each line prefixed `harness:`; results go to the JSON file named on the
command line. Exit codes: 0 success, 1 the goal was not reached (drive, selftest) or a check
failed, 2 bad input (scenario, options), 3 no Zenoh connection within --connect-timeout.

Modelling choices (the bridge tests depend on them, so they are stated here):
- Geometry as the planner has it (planner::world): the map rectangle's border is a wall of zero
  thickness at the rectangle's edge; a `walls` segment is a rectangle `thickness` wide (default
  0.1 m) that extends thickness/2 beyond each end; objects with a `shape` and a `pose` are
  obstacles (rect `[length along x, width]` rotated by the pose's yaw, or circle); objects without
  a shape (bottles) are not. `map: {"occupancy": "x.yaml"}` (a nav2 map_server YAML and its PGM
  image; PNG is not read here) follows planner::occupancy: a cell blocks when unknown or valued
  50 or more, outside the grid blocks, the objects stand on top. The grid ray cast is exact (it
  tests every grid-line crossing); a 1081-beam scan costs about 5-10 ms on the shipped maps
  against under 1 ms on a rectangle map, so 1081 beams at 40 Hz take a third of a core there.
- The laser (frame `laser`) sits at the base centre, aligned with base_link. Beam i is at
  angle_min + i * angle_increment; `--fov 360` spreads the beams over 2*pi starting at -pi, a
  smaller field of view is centred on the robot's x axis. All beams are cast at the same instant,
  so time_increment is 0 and scan_time is the scan period. REP-117: no hit within range_max reads
  +inf, a hit closer than range_min reads -inf. No intensities.
- The base is a unicycle: linear.x and angular.z are applied, the other components ignored; the
  last command is held forever (as many ROS bases do); the astron side must send zeros. Motion
  while no cmd_vel arrived in the last 0.5 s is counted as `stale_motion_s`.
- Odometry: the odom frame's origin is the start pose (no drift); the twist is the applied one,
  in base_link; pose and twist covariance diag 1e-4 on x, y and yaw. amcl_pose is the true pose
  in `map`, covariance diag x, y = 0.0025 m^2 (5 cm), yaw = 0.0025 rad^2 (about 3 degrees), the
  others 0 (as amcl does for z, roll, pitch).
- The footprint is the scenario robot's circle (a rect footprint is replaced by its circumscribed
  circle); clearance is the distance from that circle to the nearest obstacle or the border,
  negative when they overlap (a collision).
"""

import argparse
import json
import math
import os
import signal
import socket
import sys
import threading
import time

import numpy as np
import zenoh
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
T = TYPESTORE.types

LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
POSE_COV_STAMPED = "geometry_msgs/msg/PoseWithCovarianceStamped"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
PATH = "nav_msgs/msg/Path"
PERSON = "astron_msgs/msg/Person"
PERSONS = "astron_msgs/msg/Persons"
# astron_msgs/Person: 25 BODY_25 joints (x, y, z each) and a confidence per joint.
PERSON_JOINTS = 25

INTEGRATION_HZ = 100.0
STALE_AFTER_S = 0.5
STILL_FOR_S = 1.0
STILL_SPEED = 1e-3
GOAL_RESEND_S = 5.0
POSITION_VARIANCE = 0.0025
YAW_VARIANCE = 0.0025
# The stamp of every std_msgs/Header-first message sits right after the 4-byte encapsulation
# header: int32 sec at byte 4, uint32 nanosec at byte 8 (CDR aligns from byte 4).
STAMP_OFFSET = 4

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_NO_CONNECTION = 0, 1, 2, 3

# Set by SIGTERM / SIGINT: the running loop ends early and still writes its JSON (a test that
# gives up on the harness gets the summary so far).
STOP = threading.Event()


def log(message):
    print(f"harness: {message}", file=sys.stderr, flush=True)


class BadInput(Exception):
    """A scenario or option the harness cannot use; the message names the file and field."""


# ---------------------------------------------------------------------------------------------
# The world: scenario geometry, ray cast, clearance.
# ---------------------------------------------------------------------------------------------


class World:
    """Obstacles of one scenario as numpy arrays: segments (the map border and every rect's
    edges) for the ray cast, rects and circles for the clearance."""

    def __init__(self, map_min, map_max, rects, circles, names, grid=None):
        self.grid = grid
        self.map_min = np.asarray(map_min, dtype=float)
        self.map_max = np.asarray(map_max, dtype=float)
        # rects: (cx, cy, yaw, half_length, half_width); circles: (cx, cy, radius)
        self.rects = np.asarray(rects, dtype=float).reshape(-1, 5)
        self.circles = np.asarray(circles, dtype=float).reshape(-1, 3)
        self.rect_names = names["rects"]
        self.circle_names = names["circles"]
        (x0, y0), (x1, y1) = self.map_min, self.map_max
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        starts, ends = [], []
        # With an occupancy grid, the grid's edge is the border (outside the grid blocks).
        for i in range(0 if grid is not None else 4):
            starts.append(corners[i])
            ends.append(corners[(i + 1) % 4])
        for cx, cy, yaw, hl, hw in self.rects:
            c, s = math.cos(yaw), math.sin(yaw)
            local = [(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)]
            pts = [(cx + c * lx - s * ly, cy + s * lx + c * ly) for lx, ly in local]
            for i in range(4):
                starts.append(pts[i])
                ends.append(pts[(i + 1) % 4])
        self.seg_start = np.asarray(starts, dtype=float).reshape(-1, 2)
        self.seg_dir = np.asarray(ends, dtype=float).reshape(-1, 2) - self.seg_start

    def cast(self, x, y, angles, range_max):
        """Distance along each world-frame angle from (x, y) to the first obstacle; inf where
        nothing lies within range_max."""
        dx, dy = np.cos(angles), np.sin(angles)
        best = np.full(angles.shape, np.inf)
        if len(self.seg_start):
            qx = self.seg_start[:, 0] - x
            qy = self.seg_start[:, 1] - y
            ex, ey = self.seg_dir[:, 0], self.seg_dir[:, 1]
            denom = np.outer(dx, ey) - np.outer(dy, ex)
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (qx * ey - qy * ex)[None, :] / denom
                s = (np.outer(dy, qx) - np.outer(dx, qy)) / denom
            ok = (np.abs(denom) > 1e-12) & (t >= 0.0) & (s >= 0.0) & (s <= 1.0)
            best = np.minimum(best, np.where(ok, t, np.inf).min(axis=1))
        if len(self.circles):
            ox = x - self.circles[:, 0]
            oy = y - self.circles[:, 1]
            b = np.outer(dx, ox) + np.outer(dy, oy)
            cc = ox * ox + oy * oy - self.circles[:, 2] ** 2
            disc = b * b - cc[None, :]
            root = np.sqrt(np.where(disc >= 0.0, disc, 0.0))
            near, far = -b - root, -b + root
            t = np.where(near >= 0.0, near, np.where(far >= 0.0, far, np.inf))
            t = np.where(disc >= 0.0, t, np.inf)
            best = np.minimum(best, t.min(axis=1))
        if self.grid is not None:
            best = np.minimum(best, self.grid.cast(x, y, angles, min(range_max, float(best.max()))))
        best[best > range_max] = np.inf
        return best

    def clearance(self, x, y, radius):
        """(distance from a circle of `radius` at (x, y) to the nearest obstacle, its name);
        negative when they overlap."""
        if self.grid is None:
            border = min(x - self.map_min[0], self.map_max[0] - x, y - self.map_min[1], self.map_max[1] - y)
            best, name = border, "the map border"
        else:
            best, name = self.grid.clearance(x, y, radius + 1.0), "an occupied or unknown cell of the map"
        if len(self.rects):
            cx, cy, yaw, hl, hw = self.rects.T
            c, s = np.cos(yaw), np.sin(yaw)
            lx = np.abs(c * (x - cx) + s * (y - cy))
            ly = np.abs(-s * (x - cx) + c * (y - cy))
            ox, oy = np.maximum(lx - hl, 0.0), np.maximum(ly - hw, 0.0)
            outside = np.hypot(ox, oy)
            inside = -np.minimum(hl - lx, hw - ly)
            d = np.where((lx <= hl) & (ly <= hw), inside, outside)
            i = int(np.argmin(d))
            if d[i] < best:
                best, name = float(d[i]), self.rect_names[i]
        if len(self.circles):
            d = np.hypot(x - self.circles[:, 0], y - self.circles[:, 1]) - self.circles[:, 2]
            i = int(np.argmin(d))
            if d[i] < best:
                best, name = float(d[i]), self.circle_names[i]
        return best - radius, name


class Grid:
    """A nav2 map_server occupancy grid as the planner reads it (planner::occupancy): a cell
    blocks when unknown or valued 50 or more, and everything outside the grid blocks."""

    BLOCK = 8

    def __init__(self, blocked, resolution, origin, values=None):
        self.blocked = blocked  # bool, [row from the bottom, column]
        # OccupancyGrid cell values (int8, same layout), for publishing the map.
        self.values = values if values is not None else np.where(blocked, 100, 0).astype(np.int8)
        self.origin = tuple(origin)
        self.height, self.width = blocked.shape
        self.resolution = resolution
        self.origin_x, self.origin_y, yaw = origin
        self.cos, self.sin = math.cos(yaw), math.sin(yaw)
        self.yaw = yaw
        # One blocked cell of padding all round: an index clipped into the padding is outside the
        # grid, which blocks, so lookups need no bounds mask.
        padded = np.ones((self.height + 2, self.width + 2), dtype=bool)
        padded[1:-1, 1:-1] = blocked
        self.padded = padded.ravel()
        # Coarse blocks of BLOCK x BLOCK cells, blocked when the block or one of its eight
        # neighbours holds a blocked cell: every point whose block reads free lies in free space
        # with a margin, so the fine march may skip to the first coarse sample that is not free.
        rows_coarse = -(-self.height // self.BLOCK)
        columns_coarse = -(-self.width // self.BLOCK)
        pooled = np.ones((rows_coarse * self.BLOCK, columns_coarse * self.BLOCK), dtype=bool)
        pooled[: self.height, : self.width] = blocked
        pooled = pooled.reshape(rows_coarse, self.BLOCK, columns_coarse, self.BLOCK).any(axis=(1, 3))
        grown = np.ones((rows_coarse + 4, columns_coarse + 4), dtype=bool)
        grown[2:-2, 2:-2] = pooled
        dilated = grown.copy()
        for shift_row in (-1, 0, 1):
            for shift_column in (-1, 0, 1):
                dilated[1:-1, 1:-1] |= grown[
                    1 + shift_row : grown.shape[0] - 1 + shift_row,
                    1 + shift_column : grown.shape[1] - 1 + shift_column,
                ]
        self.coarse = dilated[1:-1, 1:-1]  # one padding block all round, as `padded`
        self.coarse_shape = (rows_coarse, columns_coarse)

    def to_cells(self, x, y):
        """A map point in cell units of the grid frame (cell (0, 0) spans [0, 1) x [0, 1))."""
        dx, dy = x - self.origin_x, y - self.origin_y
        return (self.cos * dx + self.sin * dy) / self.resolution, (
            -self.sin * dx + self.cos * dy
        ) / self.resolution

    def blocked_cells(self, columns, rows):
        columns = np.clip(columns + 1, 0, self.width + 1)
        rows = np.clip(rows + 1, 0, self.height + 1)
        return self.padded[rows * (self.width + 2) + columns]

    def cast(self, x, y, angles, range_max):
        """Distance to the first blocked cell along each angle (inf beyond range_max), exact up
        to rounding: the ray is tested at every crossing of a grid line, where it enters a new
        cell. A coarse march over blocks first skips the free space."""
        px, py = self.to_cells(x, y)
        dx, dy = np.cos(angles - self.yaw), np.sin(angles - self.yaw)
        reach = range_max / self.resolution  # cells
        best = np.full(angles.shape, np.inf)
        # Coarse march, half a block per step: where the first not-free coarse sample is.
        half_block = 0.5 * self.BLOCK
        t_coarse = half_block * np.arange(int(math.ceil(reach / half_block)) + 2)
        rows_coarse, columns_coarse = self.coarse_shape
        columns = np.clip(
            np.floor((px + np.outer(dx, t_coarse)) / self.BLOCK).astype(np.int64) + 1, 0, columns_coarse + 1
        )
        rows = np.clip(
            np.floor((py + np.outer(dy, t_coarse)) / self.BLOCK).astype(np.int64) + 1, 0, rows_coarse + 1
        )
        near = self.coarse[rows, columns]
        active = np.nonzero(near.any(axis=1))[0]
        # The sample before the first not-free one still lies in a free block's neighbourhood,
        # and so does the whole ray up to it.
        start = np.maximum(near[active].argmax(axis=1) - 1, 0) * half_block
        start_cells = self.blocked_cells(
            np.floor(px + dx[active] * start).astype(np.int64),
            np.floor(py + dy[active] * start).astype(np.int64),
        )
        best[active[start_cells]] = start[start_cells] * self.resolution
        keep = ~start_cells & (start <= reach)
        active, start = active[keep], start[keep]
        window = 32.0
        steps = np.arange(int(window) + 2)
        while len(active):
            bx, by = dx[active], dy[active]
            end = np.minimum(start + window, reach)
            first_hit = np.full(len(active), np.inf)
            for along, across, p_along, p_across, to_cells in ((bx, by, px, py, "x"), (by, bx, py, px, "y")):
                positive = along > 0
                ahead = p_along + along * start
                first_line = np.where(positive, np.floor(ahead) + 1.0, np.ceil(ahead) - 1.0)
                lines = first_line[:, None] + np.where(positive, 1.0, -1.0)[:, None] * steps[None, :]
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = (lines - p_along) / along[:, None]
                t = np.where(np.isfinite(t) & (t <= end[:, None]), t, np.inf)
                entered = (lines - np.where(positive, 0.0, 1.0)[:, None]).astype(np.int64)
                other = np.floor(p_across + across[:, None] * np.where(np.isfinite(t), t, 0.0)).astype(
                    np.int64
                )
                if to_cells == "x":
                    blocked = self.blocked_cells(entered, other)
                else:
                    blocked = self.blocked_cells(other, entered)
                first_hit = np.minimum(first_hit, np.where(blocked & np.isfinite(t), t, np.inf).min(axis=1))
            found = np.isfinite(first_hit)
            best[active[found]] = first_hit[found] * self.resolution
            keep = ~found & (end < reach)
            active, start = active[keep], end[keep]
        return best

    def clearance(self, x, y, window):
        """Distance from a map point to the nearest blocked cell (or the grid's outside) within
        `window` metres; `window` when none is that close; 0 inside a blocked cell."""
        px, py = self.to_cells(x, y)
        reach = int(math.ceil(window / self.resolution)) + 1
        columns = np.arange(int(math.floor(px)) - reach, int(math.floor(px)) + reach + 1)
        rows = np.arange(int(math.floor(py)) - reach, int(math.floor(py)) + reach + 1)
        grid_columns, grid_rows = np.meshgrid(columns, rows)
        blocked = self.blocked_cells(grid_columns, grid_rows)
        if not blocked.any():
            return window
        gap_x = np.maximum(np.maximum(grid_columns - px, px - (grid_columns + 1)), 0.0)
        gap_y = np.maximum(np.maximum(grid_rows - py, py - (grid_rows + 1)), 0.0)
        distance = np.hypot(gap_x, gap_y)[blocked].min() * self.resolution
        return float(min(distance, window))


def _read_pgm(path):
    """Grey values 0-255, top row first, from a P5 (8 or 16 bit) or P2 image."""
    try:
        with open(path, "rb") as stream:
            data = stream.read()
    except OSError as error:
        raise BadInput(f"{path}: cannot read: {error.strerror}") from None
    tokens, position = [], 0
    while len(tokens) < 4:
        while position < len(data) and (
            data[position : position + 1].isspace() or data[position] == ord("#")
        ):
            if data[position] == ord("#"):
                while position < len(data) and data[position] not in b"\r\n":
                    position += 1
            else:
                position += 1
        start = position
        while (
            position < len(data)
            and not data[position : position + 1].isspace()
            and data[position] != ord("#")
        ):
            position += 1
        if start == position:
            raise BadInput(f"{path}: not a PGM image (header cut off)")
        tokens.append(data[start:position])
    magic = tokens[0]
    if magic not in (b"P5", b"P2"):
        raise BadInput(f"{path}: only PGM (P5, P2) images are supported by the harness, found {magic[:2]!r}")
    try:
        width, height, max_value = (int(token) for token in tokens[1:])
    except ValueError:
        raise BadInput(f"{path}: PGM header: width, height and maximum must be integers") from None
    if not (0 < width <= 20000 and 0 < height <= 20000 and 0 < max_value < 65536):
        raise BadInput(f"{path}: PGM header: size {width} x {height}, maximum {max_value} out of range")
    count = width * height
    if magic == b"P5":
        body = data[position + 1 :]
        dtype = np.uint8 if max_value < 256 else np.dtype(">u2")
        size = count * np.dtype(dtype).itemsize
        if len(body) < size:
            raise BadInput(f"{path}: PGM data: {len(body)} bytes for {width} x {height} pixels")
        values = np.frombuffer(body[:size], dtype=dtype).astype(np.int64)
    else:
        try:
            values = np.array([int(token) for token in data[position:].split()[:count]], dtype=np.int64)
        except ValueError:
            raise BadInput(f"{path}: PGM data: not integers") from None
        if len(values) < count:
            raise BadInput(f"{path}: PGM data: {len(values)} values for {width} x {height} pixels")
    grey = (np.minimum(values, max_value) * 255 + max_value // 2) // max_value
    return grey.reshape(height, width)


def load_grid(yaml_path):
    """A nav2 map YAML and its PGM image, as planner::occupancy::load reads them."""
    try:
        with open(yaml_path, encoding="utf-8") as stream:
            lines = stream.read().splitlines()
    except OSError as error:
        raise BadInput(f"{yaml_path}: cannot read: {error.strerror}") from None
    fields = {}
    for number, line in enumerate(lines, start=1):
        content = line.split("#", 1)[0].strip()
        if not content:
            continue
        key, _, value = content.partition(":")
        if not _:
            raise BadInput(f"{yaml_path}:{number}: expected `key: value`")
        fields[key.strip()] = (number, value.strip().strip("'\""))

    def number(key, default=None):
        if key not in fields:
            if default is None:
                raise BadInput(f"{yaml_path}: key `{key}` is missing")
            return default
        line, text = fields[key]
        try:
            value = float(text)
        except ValueError:
            raise BadInput(f"{yaml_path}:{line}: key `{key}`: {text!r} is not a number") from None
        if not math.isfinite(value):
            raise BadInput(f"{yaml_path}:{line}: key `{key}`: {text!r} is not finite")
        return value

    if "image" not in fields:
        raise BadInput(f"{yaml_path}: key `image` is missing")
    resolution = number("resolution")
    if resolution <= 0:
        raise BadInput(f"{yaml_path}:{fields['resolution'][0]}: key `resolution`: must be positive")
    if "origin" not in fields:
        raise BadInput(f"{yaml_path}: key `origin` is missing")
    origin_line, origin_text = fields["origin"]
    try:
        origin = [float(part) for part in origin_text.strip("[]").split(",")]
    except ValueError:
        origin = []
    if len(origin) != 3 or not all(math.isfinite(v) for v in origin):
        raise BadInput(f"{yaml_path}:{origin_line}: key `origin`: {origin_text!r} is not [x, y, yaw]")
    negate = number("negate", 0.0) == 1.0
    occupied_thresh, free_thresh = number("occupied_thresh"), number("free_thresh")
    if not (0.0 <= free_thresh < occupied_thresh <= 1.0):
        raise BadInput(
            f"{yaml_path}: thresholds must satisfy 0 <= free_thresh < occupied_thresh <= 1, "
            f"found free_thresh {free_thresh} and occupied_thresh {occupied_thresh}"
        )
    mode = fields.get("mode", (0, "trinary"))[1]
    if mode not in ("trinary", "scale", "raw"):
        raise BadInput(f"{yaml_path}:{fields['mode'][0]}: key `mode`: {mode!r} is not trinary, scale or raw")
    grey = _read_pgm(os.path.join(os.path.dirname(yaml_path), fields["image"][1]))
    # Cell values as planner::occupancy::load (after nav2's map_io.cpp): 100 occupied, 0 free,
    # -1 unknown, 1-99 scaled; a cell blocks when unknown or valued 50 or more.
    if mode == "raw":
        values = np.where(grey <= 100, grey, -1)
    else:
        shade = grey / 255.0
        occupancy = shade if negate else 1.0 - shade
        fraction = (occupancy - free_thresh) / (occupied_thresh - free_thresh)
        between = -1 if mode == "trinary" else np.clip(np.floor(1.0 + 98.0 * fraction + 0.5), 1, 99)
        values = np.where(occupancy > occupied_thresh, 100, np.where(occupancy < free_thresh, 0, between))
    # The image's top row is the grid's top row; the grid counts rows from the bottom.
    values = np.ascontiguousarray(values[::-1]).astype(np.int8)
    return Grid((values < 0) | (values >= 50), resolution, origin, values)


def _number_list(value, length, where):
    if not isinstance(value, list) or len(value) != length:
        raise BadInput(f"{where}: expected an array of {length} numbers, found {json.dumps(value)}")
    for item in value:
        if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
            raise BadInput(f"{where}: expected finite numbers, found {json.dumps(value)}")
    return [float(item) for item in value]


def _positive(value, where):
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not (value > 0 and math.isfinite(value))
    ):
        raise BadInput(f"{where}: expected a positive number, found {json.dumps(value)}")
    return float(value)


def _shape(shape, where):
    """('rect', half_length, half_width) or ('circle', radius)."""
    if not isinstance(shape, dict) or len(shape) != 1 or not ({"rect", "circle"} >= shape.keys()):
        raise BadInput(f'{where}: expected {{"rect": [length, width]}} or {{"circle": radius}}')
    if "rect" in shape:
        length, width = _number_list(shape["rect"], 2, f"{where}.rect")
        _positive(length, f"{where}.rect[0]")
        _positive(width, f"{where}.rect[1]")
        return ("rect", length / 2.0, width / 2.0)
    return ("circle", _positive(shape["circle"], f"{where}.circle"))


class Scenario:
    """What the harness needs from an astron scenario file (DESIGN.md §4)."""

    def __init__(self, path):
        self.path = path
        try:
            with open(path, encoding="utf-8") as stream:
                data = json.load(stream)
        except OSError as error:
            raise BadInput(f"{path}: cannot read: {error.strerror}") from None
        except json.JSONDecodeError as error:
            raise BadInput(f"{path}:{error.lineno}:{error.colno}: not JSON: {error.msg}") from None
        if not isinstance(data, dict):
            raise BadInput(f"{path}: expected a JSON object at the top")
        self.name = data.get("name", os.path.basename(path))
        map_file = data.get("map")
        if not isinstance(map_file, dict):
            raise BadInput(f"{path}: field `map`: missing or not an object")
        grid = None
        if "occupancy" in map_file:
            if not isinstance(map_file["occupancy"], str):
                raise BadInput(f"{path}: field `map.occupancy`: expected the path of a nav2 map YAML")
            grid = load_grid(os.path.join(os.path.dirname(path), map_file["occupancy"]))
            corners = [(0, 0), (grid.width, 0), (0, grid.height), (grid.width, grid.height)]
            xs = [grid.origin_x + grid.resolution * (grid.cos * c - grid.sin * r) for c, r in corners]
            ys = [grid.origin_y + grid.resolution * (grid.sin * c + grid.cos * r) for c, r in corners]
            map_min, map_max = [min(xs), min(ys)], [max(xs), max(ys)]
        else:
            map_min = _number_list(map_file.get("min"), 2, f"{path}: field `map.min`")
            map_max = _number_list(map_file.get("max"), 2, f"{path}: field `map.max`")
            if not (map_min[0] < map_max[0] and map_min[1] < map_max[1]):
                raise BadInput(f"{path}: field `map`: min must be below max on both axes")
        rects, rect_names, circles, circle_names = [], [], [], []
        walls = data.get("walls", [])
        if not isinstance(walls, list):
            raise BadInput(f"{path}: field `walls`: expected an array")
        for i, wall in enumerate(walls):
            where = f"{path}: field `walls[{i}]`"
            if not isinstance(wall, dict):
                raise BadInput(f"{where}: expected an object")
            start = _number_list(wall.get("from"), 2, f"{where}.from")
            end = _number_list(wall.get("to"), 2, f"{where}.to")
            thickness = _positive(wall.get("thickness", 0.1), f"{where}.thickness")
            # As planner::world::Wall::as_rect: half the thickness beyond each end.
            length = math.hypot(end[0] - start[0], end[1] - start[1]) + thickness
            yaw = math.atan2(end[1] - start[1], end[0] - start[0])
            centre = ((start[0] + end[0]) / 2.0, (start[1] + end[1]) / 2.0)
            rects.append((centre[0], centre[1], yaw, length / 2.0, thickness / 2.0))
            rect_names.append(f"wall {i}")
        objects = data.get("objects", [])
        if not isinstance(objects, list):
            raise BadInput(f"{path}: field `objects`: expected an array")
        self.skipped = []
        for i, item in enumerate(objects):
            where = f"{path}: field `objects[{i}]`"
            if not isinstance(item, dict):
                raise BadInput(f"{where}: expected an object")
            name = str(item.get("id", f"objects[{i}]"))
            if item.get("shape") is None:
                continue
            if item.get("pose") is None:
                # The planner places such an object relative to its support; not modelled here.
                self.skipped.append(name)
                continue
            x, y, yaw = _number_list(item["pose"], 3, f"{where}.pose")
            shape = _shape(item["shape"], f"{where}.shape")
            if shape[0] == "rect":
                rects.append((x, y, yaw, shape[1], shape[2]))
                rect_names.append(name)
            else:
                circles.append((x, y, shape[1]))
                circle_names.append(name)
        robot = data.get("robot")
        if not isinstance(robot, dict):
            raise BadInput(f"{path}: field `robot`: missing or not an object")
        self.start = _number_list(robot.get("pose"), 3, f"{path}: field `robot.pose`")
        footprint = _shape(robot.get("footprint"), f"{path}: field `robot.footprint`")
        self.footprint_radius = (
            footprint[1] if footprint[0] == "circle" else math.hypot(footprint[1], footprint[2])
        )
        task = data.get("task")
        self.goal = None
        if isinstance(task, dict) and task.get("goal") is not None:
            self.goal = _number_list(task["goal"], 2, f"{path}: field `task.goal`") + [0.0]
        self.world = World(
            map_min, map_max, rects, circles, {"rects": rect_names, "circles": circle_names}, grid
        )


# ---------------------------------------------------------------------------------------------
# Messages (rosbags classes and CDR).
# ---------------------------------------------------------------------------------------------


def stamp(ns):
    return T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(ns, frame_id):
    return T["std_msgs/msg/Header"](stamp=stamp(ns), frame_id=frame_id)


def stamp_ns(message_header):
    return message_header.stamp.sec * 1_000_000_000 + message_header.stamp.nanosec


def quaternion(yaw):
    return T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def pose(x, y, yaw):
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0), orientation=quaternion(yaw)
    )


def vector3(x=0.0, y=0.0, z=0.0):
    return T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)


def twist(v, w):
    return T[TWIST](linear=vector3(x=v), angular=vector3(z=w))


def covariance(position, yaw):
    values = np.zeros(36, dtype=np.float64)
    values[0] = values[7] = position
    values[35] = yaw
    return values


def laser_scan_message(ns, ranges, angle_min, increment, scan_time, range_min, range_max):
    return T[LASER_SCAN](
        header=header(ns, "laser"),
        angle_min=angle_min,
        angle_max=angle_min + increment * (len(ranges) - 1),
        angle_increment=increment,
        time_increment=0.0,
        scan_time=scan_time,
        range_min=range_min,
        range_max=range_max,
        ranges=np.asarray(ranges, dtype=np.float32),
        intensities=np.zeros(0, dtype=np.float32),
    )


def odometry_message(ns, pose_odom, v, w):
    return T[ODOMETRY](
        header=header(ns, "odom"),
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=pose(*pose_odom), covariance=covariance(1e-4, 1e-4)
        ),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=twist(v, w), covariance=covariance(1e-4, 1e-4)
        ),
    )


def amcl_pose_message(ns, pose_map):
    return T[POSE_COV_STAMPED](
        header=header(ns, "map"),
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=pose(*pose_map), covariance=covariance(POSITION_VARIANCE, YAW_VARIANCE)
        ),
    )


def tf_message(ns, transforms):
    """tf2_msgs/TFMessage of (parent frame, child frame, (x, y, yaw)) transforms."""
    return T["tf2_msgs/msg/TFMessage"](
        transforms=[
            T["geometry_msgs/msg/TransformStamped"](
                header=header(ns, parent),
                child_frame_id=child,
                transform=T["geometry_msgs/msg/Transform"](
                    translation=vector3(x, y), rotation=quaternion(yaw)
                ),
            )
            for parent, child, (x, y, yaw) in transforms
        ]
    )


def goal_message(ns, goal):
    return T[POSE_STAMPED](header=header(ns, "map"), pose=pose(*goal))


def path_message(ns, points):
    poses = [T[POSE_STAMPED](header=header(ns, "map"), pose=pose(x, y, yaw)) for x, y, yaw in points]
    return T[PATH](header=header(ns, "map"), poses=poses)


def encode(message):
    return bytes(TYPESTORE.serialize_cdr(message, message.__msgtype__))


def decode(payload, msgtype):
    return TYPESTORE.deserialize_cdr(payload, msgtype)


def restamp(payload, ns):
    """Writes a new header stamp into an encoded Header-first little-endian message in place."""
    payload[STAMP_OFFSET : STAMP_OFFSET + 8] = np.array(
        [ns // 1_000_000_000, ns % 1_000_000_000], dtype="<u4"
    ).tobytes()


def path_length(path):
    points = [(p.pose.position.x, p.pose.position.y) for p in path.poses]
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(points, points[1:]))


def percentiles_ms(values_ns):
    if not values_ns:
        return {"count": 0, "p50_ms": None, "p99_ms": None, "max_ms": None}
    values = np.asarray(values_ns, dtype=np.float64) / 1e6
    return {
        "count": len(values_ns),
        "p50_ms": round(float(np.percentile(values, 50)), 4),
        "p99_ms": round(float(np.percentile(values, 99)), 4),
        "max_ms": round(float(values.max()), 4),
    }


# ---------------------------------------------------------------------------------------------
# Zenoh.
# ---------------------------------------------------------------------------------------------


def zenoh_config(mode, listen=None, connect=None):
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("scouting/multicast/enabled", "false")
    if listen:
        config.insert_json5("listen/endpoints", json.dumps([listen]))
    if connect:
        config.insert_json5("connect/endpoints", json.dumps([connect]))
    return config


def open_client(endpoint, connect_timeout):
    """A client session on `endpoint`, retried until `connect_timeout` s: the bridge may still be
    starting when the test starts the harness."""
    deadline = time.monotonic() + connect_timeout
    while True:
        try:
            return zenoh.open(zenoh_config("client", connect=endpoint))
        except zenoh.ZError as error:
            if time.monotonic() >= deadline:
                raise ConnectionError(
                    f"no Zenoh session on {endpoint} within {connect_timeout} s: {error}"
                ) from None
            time.sleep(0.2)


class Keys:
    """Zenoh keys in the zenoh-bridge-ros2dds style: topic `/scan` → `scan`, or `ns/scan`."""

    def __init__(self, namespace):
        namespace = (namespace or "").strip("/")
        self.prefix = f"{namespace}/" if namespace else ""

    def __getattr__(self, topic):
        return self.prefix + topic


# ---------------------------------------------------------------------------------------------
# The simulated robot: a plain object stepped with explicit times, so selftest can check it
# without clocks; `drive` wires it to the wall clock and Zenoh.
# ---------------------------------------------------------------------------------------------


class Robot:
    def __init__(self, scenario, goal, goal_tolerance):
        self.scenario = scenario
        self.world = scenario.world
        self.start = list(scenario.start)
        self.x, self.y, self.yaw = scenario.start
        self.goal = goal
        self.goal_tolerance = goal_tolerance
        self.v = self.w = 0.0
        self.last_command_at = None
        self.stale_motion_s = 0.0
        self.travelled_m = 0.0
        self.min_clearance = math.inf
        self.min_clearance_obstacle = None
        self.collisions = 0
        self.collision_s = 0.0
        self.first_collision = None
        self.in_collision = False
        self.still_since = None
        self.arrived_at = None
        self._observe(0.0, None)

    def command(self, v, w, now):
        self.v, self.w, self.last_command_at = v, w, now

    def moving(self):
        return abs(self.v) > STILL_SPEED or abs(self.w) > STILL_SPEED

    def distance_to_goal(self):
        return math.hypot(self.goal[0] - self.x, self.goal[1] - self.y)

    def step(self, dt, now):
        """Integrates the held command over dt s (midpoint heading), ending at time `now`."""
        if self.moving() and (self.last_command_at is None or now - self.last_command_at > STALE_AFTER_S):
            self.stale_motion_s += dt
        mid = self.yaw + 0.5 * self.w * dt
        dx, dy = self.v * dt * math.cos(mid), self.v * dt * math.sin(mid)
        self.x += dx
        self.y += dy
        self.yaw = math.atan2(math.sin(self.yaw + self.w * dt), math.cos(self.yaw + self.w * dt))
        self.travelled_m += math.hypot(dx, dy)
        self._observe(dt, now)

    def _observe(self, dt, now):
        clearance, obstacle = self.world.clearance(self.x, self.y, self.scenario.footprint_radius)
        if clearance < self.min_clearance:
            self.min_clearance, self.min_clearance_obstacle = clearance, obstacle
        if clearance < 0.0:
            if not self.in_collision:
                self.collisions += 1
                if self.first_collision is None:
                    self.first_collision = {"obstacle": obstacle, "pose": self.pose()}
            self.collision_s += dt
        self.in_collision = clearance < 0.0
        if now is None:
            return
        if self.distance_to_goal() <= self.goal_tolerance and not self.moving():
            if self.still_since is None:
                self.still_since = now
            if self.arrived_at is None and now - self.still_since >= STILL_FOR_S:
                self.arrived_at = now
        else:
            self.still_since = None

    def pose(self):
        return [round(self.x, 4), round(self.y, 4), round(self.yaw, 4)]

    def pose_odom(self):
        """The pose in the odom frame, whose origin is the start pose."""
        x0, y0, yaw0 = self.start
        c, s = math.cos(yaw0), math.sin(yaw0)
        dx, dy = self.x - x0, self.y - y0
        yaw = self.yaw - yaw0
        return (c * dx + s * dy, -s * dx + c * dy, math.atan2(math.sin(yaw), math.cos(yaw)))


class Laser:
    def __init__(self, beams, fov_deg, range_min, range_max):
        if not (1 <= beams <= 200_000):
            raise BadInput(f"--beams: expected 1 to 200000, found {beams}")
        if not (0.0 < fov_deg <= 360.0):
            raise BadInput(f"--fov: expected (0, 360] degrees, found {fov_deg}")
        fov = math.radians(fov_deg)
        if fov_deg == 360.0:
            self.increment = fov / beams
            self.angle_min = -math.pi
        else:
            self.increment = fov / max(beams - 1, 1)
            self.angle_min = -fov / 2.0
        self.angles_laser = self.angle_min + self.increment * np.arange(beams)
        self.range_min, self.range_max = range_min, range_max

    def ranges(self, world, x, y, yaw):
        ranges = world.cast(x, y, self.angles_laser + yaw, self.range_max)
        ranges[ranges < self.range_min] = -np.inf
        return ranges.astype(np.float32)


# ---------------------------------------------------------------------------------------------
# drive
# ---------------------------------------------------------------------------------------------


class Inbox:
    """What the zenoh callbacks received; every field behind one lock."""

    def __init__(self, twist_stamped):
        self.lock = threading.Lock()
        self.twist_stamped = twist_stamped
        self.cmd_vel_count = 0
        self.cmd_vel_nonzero = 0
        self.command = None  # (v, w, monotonic receive time)
        self.first_cmd_vel_at = None
        self.cmd_vel_latency_ns = []
        self.plan_count = 0
        self.nonempty_plan_count = 0
        self.last_plan = None
        self.last_nonempty_plan = None
        self.decode_failures = {}
        self.failure_examples = {}

    def failed(self, key, error, hint=""):
        with self.lock:
            self.decode_failures[key] = self.decode_failures.get(key, 0) + 1
            self.failure_examples.setdefault(key, f"{error}{hint}")

    def on_cmd_vel(self, sample):
        received_ns, now = time.time_ns(), time.monotonic()
        key, payload = str(sample.key_expr), sample.payload.to_bytes()
        expected = TWIST_STAMPED if self.twist_stamped else TWIST
        try:
            message = decode(payload, expected)
        except Exception as error:  # rosbags raises SerdeError and friends for a bad payload
            other = TWIST if self.twist_stamped else TWIST_STAMPED
            hint = ""
            try:
                decode(payload, other)
                hint = f" (it decodes as {other}: check --twist-stamped)"
            except Exception:
                pass
            self.failed(key, error, hint)
            return
        body = message.twist if self.twist_stamped else message
        v, w = float(body.linear.x), float(body.angular.z)
        if not (math.isfinite(v) and math.isfinite(w)):  # not applied: counted with the failures
            self.failed(key, f"non-finite twist ({v}, {w})")
            return
        with self.lock:
            self.cmd_vel_count += 1
            if v != 0.0 or w != 0.0:
                self.cmd_vel_nonzero += 1
            if self.first_cmd_vel_at is None:
                self.first_cmd_vel_at = now
            self.command = (v, w, now)
            if self.twist_stamped:
                self.cmd_vel_latency_ns.append(received_ns - stamp_ns(message.header))

    def on_plan(self, sample):
        key, payload = str(sample.key_expr), sample.payload.to_bytes()
        try:
            message = decode(payload, PATH)
        except Exception as error:
            self.failed(key, error)
            return
        with self.lock:
            self.plan_count += 1
            self.nonempty_plan_count += len(message.poses) > 0
            self.last_plan = message
            if message.poses:
                self.last_nonempty_plan = message


class Schedule:
    """Deadlines at a fixed rate on the monotonic clock; a late deadline is skipped, not caught
    up, and counted."""

    def __init__(self, hz, start):
        self.period = 1.0 / hz
        self.next = start
        self.missed = 0

    @classmethod
    def never(cls):
        schedule = cls(1.0, math.inf)
        return schedule

    def due(self, now):
        if now < self.next:
            return False
        self.next += self.period
        if now >= self.next:
            skipped = int((now - self.next) // self.period) + 1
            self.missed += skipped
            self.next += skipped * self.period
        return True


def check_rate(name, value, low, high):
    if not (low <= value <= high):
        raise BadInput(f"{name}: expected {low} to {high}, found {value}")


def parse_goal(text):
    try:
        parts = [float(part) for part in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) not in (2, 3) or not all(math.isfinite(p) for p in parts):
        raise BadInput(f"--goal: expected x,y or x,y,yaw in metres and radians, found {text!r}")
    return parts + [0.0] * (3 - len(parts))


def drive(args, session=None):
    """Runs the simulated robot until it arrives or the timeout; returns (exit code, summary)."""
    scenario = Scenario(args.scenario)
    for name in scenario.skipped:
        log(f"object {name} has a shape but no pose; it is not an obstacle here")
    goal = parse_goal(args.goal) if args.goal else scenario.goal
    if goal is None:
        raise BadInput(f"{args.scenario}: field `task.goal`: missing; give --goal x,y[,yaw]")
    check_rate("--scan-hz", args.scan_hz, 0.1, 100.0)
    check_rate("--odom-hz", args.odom_hz, 0.1, 100.0)
    if args.pose_hz != 0.0:  # 0: no amcl_pose, a robot localised by odometry alone
        check_rate("--pose-hz", args.pose_hz, 0.1, 100.0)
    check_rate("--timeout", args.timeout, 0.1, 86400.0)
    laser = Laser(args.beams, args.fov, 0.05, 10.0)
    robot = Robot(scenario, goal, args.goal_tolerance)
    map_payload = None
    if args.publish_map:
        if scenario.world.grid is None:
            raise BadInput(f"{args.scenario}: field `map`: --publish-map needs an occupancy map scenario")
        map_payload = encode(grid_message(time.time_ns(), scenario.world.grid))
    keys = Keys(args.namespace)
    inbox = Inbox(args.twist_stamped)

    own_session = session is None
    if own_session:
        session = open_client(args.connect, args.connect_timeout)
    try:
        subscribers = [
            session.declare_subscriber(keys.cmd_vel, inbox.on_cmd_vel),
            session.declare_subscriber(keys.plan, inbox.on_plan),
        ]
        pub_scan = session.declare_publisher(keys.scan)
        pub_odom = session.declare_publisher(keys.odom)
        pub_pose = session.declare_publisher(keys.amcl_pose)
        pub_goal = session.declare_publisher(keys.goal_pose)
        log(
            f"drive {scenario.name}: start {robot.pose()} goal {goal}, keys {keys.scan} {keys.odom} "
            f"{keys.amcl_pose} {keys.goal_pose} out, {keys.cmd_vel} {keys.plan} in"
        )
        published = {"scan": 0, "odom": 0, "amcl_pose": 0, "goal_pose": 0, "map": 0, "tf": 0, "tf_static": 0}
        pub_map = session.declare_publisher(keys.map) if map_payload is not None else None
        pub_tf = session.declare_publisher(keys.tf) if args.tf else None
        pub_tf_static = session.declare_publisher(keys.tf_static) if args.tf else None
        raycast_ns = []
        started = time.monotonic()
        integrate = Schedule(INTEGRATION_HZ, started)
        scans = Schedule(args.scan_hz, started)
        odoms = Schedule(args.odom_hz, started)
        poses = Schedule(args.pose_hz, started) if args.pose_hz > 0.0 else Schedule.never()
        last_step = started
        goal_sent_at = first_goal_at = None
        last_progress = started
        while True:
            now = time.monotonic()
            if now - started > args.timeout or robot.arrived_at is not None or STOP.is_set():
                break
            if integrate.due(now):
                with inbox.lock:
                    command = inbox.command
                    # An empty Path (no plan, or a cleared one) does not acknowledge the goal.
                    have_plan = inbox.nonempty_plan_count > 0
                    cmd_started = inbox.first_cmd_vel_at is not None
                if command is not None:
                    robot.command(command[0], command[1], command[2])
                robot.step(now - last_step, now)
                last_step = now
                if cmd_started and pub_tf_static is not None and published["tf_static"] == 0:
                    # The laser sits at the base centre, aligned with it.
                    pub_tf_static.put(
                        encode(tf_message(time.time_ns(), [("base_link", "laser", (0.0, 0.0, 0.0))]))
                    )
                    published["tf_static"] += 1
                if cmd_started and pub_map is not None and published["map"] == 0:
                    # Once, before the goal, as map_server does at start-up (its topic is
                    # transient-local; here the astron side is known to be up).
                    pub_map.put(map_payload)
                    published["map"] += 1
                    log(f"map sent on {keys.map} ({len(map_payload)} bytes)")
                if (
                    cmd_started
                    and not have_plan
                    and (goal_sent_at is None or now - goal_sent_at >= GOAL_RESEND_S)
                ):
                    pub_goal.put(encode(goal_message(time.time_ns(), goal)))
                    published["goal_pose"] += 1
                    goal_sent_at = now
                    if first_goal_at is None:
                        first_goal_at = now
                    log(f"goal_pose {goal} sent ({published['goal_pose']})")
            if scans.due(now):
                t0 = time.perf_counter_ns()
                ranges = laser.ranges(scenario.world, robot.x, robot.y, robot.yaw)
                raycast_ns.append(time.perf_counter_ns() - t0)
                message = laser_scan_message(
                    time.time_ns(),
                    ranges,
                    laser.angle_min,
                    laser.increment,
                    1.0 / args.scan_hz,
                    laser.range_min,
                    laser.range_max,
                )
                pub_scan.put(encode(message))
                published["scan"] += 1
            if odoms.due(now):
                stamp_now = time.time_ns()
                pose_odom = robot.pose_odom()
                pub_odom.put(encode(odometry_message(stamp_now, pose_odom, robot.v, robot.w)))
                published["odom"] += 1
                if pub_tf is not None:
                    pub_tf.put(encode(tf_message(stamp_now, [("odom", "base_link", pose_odom)])))
                    published["tf"] += 1
            if poses.due(now):
                stamp_now = time.time_ns()
                pub_pose.put(encode(amcl_pose_message(stamp_now, (robot.x, robot.y, robot.yaw))))
                published["amcl_pose"] += 1
                if pub_tf is not None:
                    # amcl's map -> odom: the start pose, as this odometry never drifts.
                    pub_tf.put(encode(tf_message(stamp_now, [("map", "odom", tuple(robot.start))])))
                    published["tf"] += 1
            if now - last_progress >= 2.0:
                last_progress = now
                with inbox.lock:
                    counts = (inbox.cmd_vel_count, inbox.plan_count, sum(inbox.decode_failures.values()))
                log(
                    f"t={now - started:5.1f}s pose {robot.pose()} to goal {robot.distance_to_goal():.2f} m "
                    f"v={robot.v:.2f} w={robot.w:.2f} cmd_vel {counts[0]} plan {counts[1]} decode failures {counts[2]}"
                )
            wake = min(integrate.next, scans.next, odoms.next, poses.next)
            pause = wake - time.monotonic()
            if pause > 0:
                time.sleep(pause)
        for subscriber in subscribers:
            subscriber.undeclare()
    finally:
        if own_session:
            session.close()

    with inbox.lock:
        plan = inbox.last_plan
        summary = {
            "scenario": scenario.name,
            "arrived": robot.arrived_at is not None,
            "interrupted": STOP.is_set(),
            "time_to_arrive_s": None if robot.arrived_at is None else round(robot.arrived_at - started, 3),
            "time_from_first_goal_s": (
                None
                if robot.arrived_at is None or first_goal_at is None
                else round(robot.arrived_at - first_goal_at, 3)
            ),
            "goal": goal,
            "goal_tolerance_m": args.goal_tolerance,
            "final_pose": robot.pose(),
            "distance_to_goal_m": round(robot.distance_to_goal(), 4),
            "travelled_m": round(robot.travelled_m, 4),
            "goal_pose_sent": published["goal_pose"],
            "published": published,
            "cmd_vel": {
                "type": TWIST_STAMPED if args.twist_stamped else TWIST,
                "count": inbox.cmd_vel_count,
                "nonzero": inbox.cmd_vel_nonzero,
                "first_after_s": (
                    None if inbox.first_cmd_vel_at is None else round(inbox.first_cmd_vel_at - started, 3)
                ),
                "latency": percentiles_ms(inbox.cmd_vel_latency_ns) if args.twist_stamped else None,
            },
            "plan": {
                "count": inbox.plan_count,
                "nonempty": inbox.nonempty_plan_count,
                "last_end": (
                    None
                    if plan is None or not plan.poses
                    else [round(plan.poses[-1].pose.position.x, 4), round(plan.poses[-1].pose.position.y, 4)]
                ),
                "last_end_to_goal_m": (
                    None
                    if plan is None or not plan.poses
                    else round(
                        math.hypot(
                            plan.poses[-1].pose.position.x - goal[0], plan.poses[-1].pose.position.y - goal[1]
                        ),
                        4,
                    )
                ),
                "last_nonempty_end_to_goal_m": (
                    None
                    if inbox.last_nonempty_plan is None
                    else round(
                        math.hypot(
                            inbox.last_nonempty_plan.poses[-1].pose.position.x - goal[0],
                            inbox.last_nonempty_plan.poses[-1].pose.position.y - goal[1],
                        ),
                        4,
                    )
                ),
                "last_nonempty_frame_id": (
                    None if inbox.last_nonempty_plan is None else inbox.last_nonempty_plan.header.frame_id
                ),
                "last_length_m": None if plan is None else round(path_length(plan), 4),
                "last_points": None if plan is None else len(plan.poses),
                "last_frame_id": None if plan is None else plan.header.frame_id,
            },
            "min_clearance_m": round(robot.min_clearance, 4),
            "min_clearance_obstacle": robot.min_clearance_obstacle,
            "collisions": {
                "count": robot.collisions,
                "seconds": round(robot.collision_s, 3),
                "first": robot.first_collision,
            },
            "stale_motion_s": round(robot.stale_motion_s, 3),
            "decode_failures": dict(inbox.decode_failures),
            "decode_failure_examples": dict(inbox.failure_examples),
            "raycast": {"beams": args.beams, **percentiles_ms(raycast_ns)},
            "missed_deadlines": {
                "integration": integrate.missed,
                "scan": scans.missed,
                "odom": odoms.missed,
                "amcl_pose": poses.missed,
            },
        }
    outcome = "arrived" if summary["arrived"] else ("interrupted" if STOP.is_set() else "timeout")
    print(
        f"harness: {outcome} {scenario.name}: time {summary['time_to_arrive_s']} s, final {summary['final_pose']}, "
        f"{summary['distance_to_goal_m']} m to goal, cmd_vel {inbox.cmd_vel_count}, plan {inbox.plan_count} "
        f"({summary['plan']['last_length_m']} m, {summary['plan']['last_points']} points), clearance min "
        f"{summary['min_clearance_m']} m, collisions {robot.collisions}, stale motion {summary['stale_motion_s']} s, "
        f"decode failures {sum(inbox.decode_failures.values())}",
        file=sys.stderr,
        flush=True,
    )
    write_json(args.summary, summary)
    return (EXIT_OK if summary["arrived"] else EXIT_FAILED), summary


def write_json(path, value):
    if not path:
        return
    temporary = f"{path}.tmp"
    with open(temporary, "w", encoding="utf-8") as stream:
        json.dump(value, stream, indent=2)
        stream.write("\n")
    os.replace(temporary, path)


# ---------------------------------------------------------------------------------------------
# bench
# ---------------------------------------------------------------------------------------------


class LatencyProbe:
    """Subscriber side of the baseline: receive time minus header stamp, per key."""

    def __init__(self, msgtype, keep_samples=False):
        self.lock = threading.Lock()
        self.msgtype = msgtype
        self.latency_ns = []
        # (header stamp, receive time) of every message, both wall-clock ns, when kept: a
        # sender that mixes kinds of messages on one key (astron's base back-end sends fresh
        # commands and heartbeats) can pick its own out afterwards.
        self.samples = [] if keep_samples else None
        self.received = 0
        self.failures = 0
        self.example = None

    def __call__(self, sample):
        received_ns = time.time_ns()
        try:
            message = decode(sample.payload.to_bytes(), self.msgtype)
        except Exception as error:
            with self.lock:
                self.failures += 1
                self.example = self.example or str(error)
            return
        with self.lock:
            self.received += 1
            sent_ns = stamp_ns(message.header)
            self.latency_ns.append(received_ns - sent_ns)
            if self.samples is not None:
                self.samples.append([sent_ns, received_ns])

    def report(self):
        with self.lock:
            report = {
                "type": self.msgtype,
                "received": self.received,
                "decode_failures": self.failures,
                "decode_failure_example": self.example,
                "latency": percentiles_ms(self.latency_ns),
            }
            if self.samples is not None:
                report["samples"] = list(self.samples)
            return report


def register_people_types(directory):
    """Registers astron_msgs/Person and Persons with rosbags from `person.msg` and `persons.msg`
    in `directory` (the .msg texts astron publishes in perception_bridge::ros2::msg; the bench
    test writes them there, so the harness encodes what the definitions say, not what astron's
    encoder does)."""
    types = {}
    for name, msgtype in (("person.msg", PERSON), ("persons.msg", PERSONS)):
        path = os.path.join(directory, name)
        try:
            with open(path, encoding="utf-8") as stream:
                text = stream.read()
        except OSError as error:
            raise BadInput(f"--people-msgs: {path}: {error.strerror}") from None
        try:
            types.update(get_types_from_msg(text, msgtype))
        except Exception as error:  # rosbags raises its own TypesysError for a bad .msg
            raise BadInput(f"--people-msgs: {path}: {error}") from None
    TYPESTORE.register(types)


def persons_message(ns, count):
    """`count` persons standing 1 m apart in the map frame, every joint seen (confidence 0.9):
    the head at 1.7 m, the other joints spread down to the feet."""
    persons = []
    for index in range(count):
        joints = np.zeros(3 * PERSON_JOINTS, dtype=np.float64)
        for joint in range(PERSON_JOINTS):
            joints[3 * joint : 3 * joint + 3] = (2.0 + index, 1.0 + 0.01 * joint, 1.7 * (1.0 - joint / PERSON_JOINTS))
        persons.append(
            T[PERSON](
                id=str(index + 1),
                joints=joints,
                confidence=np.full(PERSON_JOINTS, 0.9, dtype=np.float32),
            )
        )
    return T[PERSONS](header=header(ns, "map"), persons=persons)


def bench(args):
    check_rate("--scan-hz", args.scan_hz, 0.1, 1000.0)
    check_rate("--odom-hz", args.odom_hz, 0.1, 1000.0)
    check_rate("--duration", args.duration, 0.1, 86400.0)
    if args.people_hz:
        check_rate("--people-hz", args.people_hz, 0.1, 1000.0)
        check_rate("--persons", args.persons, 0, 16)
        if not args.people_msgs:
            raise BadInput("--people-hz needs --people-msgs DIR (person.msg and persons.msg)")
        register_people_types(args.people_msgs)
    laser = Laser(args.beams, args.fov, 0.05, 10.0)
    keys = Keys(args.namespace)
    if args.scenario:
        scenario = Scenario(args.scenario)
        world, (x, y, yaw) = scenario.world, scenario.start
    else:
        world, (x, y, yaw) = World((0.0, 0.0), (8.0, 5.0), [], [], {"rects": [], "circles": []}), (
            1.0,
            2.5,
            0.0,
        )
    # Encoded once; only the stamp changes from message to message, patched right before `put`.
    scan_bytes = bytearray(
        encode(
            laser_scan_message(
                0,
                laser.ranges(world, x, y, yaw),
                laser.angle_min,
                laser.increment,
                1.0 / args.scan_hz,
                0.05,
                10.0,
            )
        )
    )
    odom_bytes = bytearray(encode(odometry_message(0, (0.0, 0.0, 0.0), 0.0, 0.0)))
    people_key = keys.prefix + args.people_key.strip("/")
    people_bytes = bytearray(encode(persons_message(0, args.persons))) if args.people_hz else None
    publisher = open_client(args.connect, args.connect_timeout)
    listener = open_client(args.connect, args.connect_timeout)
    scan_probe, odom_probe, cmd_probe = (
        LatencyProbe(LASER_SCAN),
        LatencyProbe(ODOMETRY),
        LatencyProbe(TWIST_STAMPED, keep_samples=args.cmd_vel_samples),
    )
    people_probe = LatencyProbe(PERSONS) if args.people_hz else None
    try:
        subscribers = [
            listener.declare_subscriber(keys.scan, scan_probe),
            listener.declare_subscriber(keys.odom, odom_probe),
            listener.declare_subscriber(keys.cmd_vel, cmd_probe),
        ]
        if people_probe:
            subscribers.append(listener.declare_subscriber(people_key, people_probe))
        congestion = (
            zenoh.CongestionControl.BLOCK if args.congestion == "block" else zenoh.CongestionControl.DROP
        )
        streams = [
            # (name, publisher, payload, rate)
            [
                "scan",
                publisher.declare_publisher(keys.scan, congestion_control=congestion),
                scan_bytes,
                args.scan_hz,
            ],
            [
                "odom",
                publisher.declare_publisher(keys.odom, congestion_control=congestion),
                odom_bytes,
                args.odom_hz,
            ],
        ]
        if people_bytes:
            streams.append(
                [
                    "people",
                    publisher.declare_publisher(people_key, congestion_control=congestion),
                    people_bytes,
                    args.people_hz,
                ]
            )
        time.sleep(args.settle)  # let the subscriptions reach the publisher's session
        people = (
            f", {args.persons} persons on {people_key} at {args.people_hz} Hz ({len(people_bytes)} bytes)"
            if people_bytes
            else ""
        )
        log(
            f"bench: {args.beams}-beam scan at {args.scan_hz} Hz ({len(scan_bytes)} bytes), odom at {args.odom_hz} Hz{people}, {args.duration} s"
        )
        started = time.monotonic()
        schedules = [Schedule(hz, started) for _, _, _, hz in streams]
        sent = {name: 0 for name, _, _, _ in streams}
        put_ns = {name: [] for name, _, _, _ in streams}
        last_progress = started
        while True:
            now = time.monotonic()
            if now - started >= args.duration or STOP.is_set():
                break
            for (name, pub, payload, _), schedule in zip(streams, schedules):
                if schedule.due(now):
                    stamp_now = time.time_ns()
                    restamp(payload, stamp_now)
                    pub.put(bytes(payload))
                    put_ns[name].append(time.time_ns() - stamp_now)
                    sent[name] += 1
            if now - last_progress >= 5.0:
                last_progress = now
                log(
                    f"bench t={now - started:5.1f}s sent {sent} scans received {scan_probe.received} cmd_vel {cmd_probe.received}"
                )
            pause = min(s.next for s in schedules) - time.monotonic()
            if pause > 0:
                time.sleep(pause)
        elapsed = time.monotonic() - started
        time.sleep(args.settle)  # the last messages in flight
        for subscriber in subscribers:
            subscriber.undeclare()
    finally:
        publisher.close()
        listener.close()
    result = {
        "endpoint": args.connect,
        "namespace": keys.prefix.rstrip("/"),
        "duration_s": round(elapsed, 3),
        "interrupted": STOP.is_set(),
        "beams": args.beams,
        "congestion_control": args.congestion,
        "scan": {
            "rate_hz": args.scan_hz,
            "sent": sent["scan"],
            "bytes": len(scan_bytes),
            "missed_deadlines": schedules[0].missed,
            "put": percentiles_ms(put_ns["scan"]),
            "baseline": scan_probe.report(),
        },
        "odom": {
            "rate_hz": args.odom_hz,
            "sent": sent["odom"],
            "bytes": len(odom_bytes),
            "missed_deadlines": schedules[1].missed,
            "put": percentiles_ms(put_ns["odom"]),
            "baseline": odom_probe.report(),
        },
        "cmd_vel": cmd_probe.report(),
    }
    if people_probe:
        result["people"] = {
            "key": people_key,
            "rate_hz": args.people_hz,
            "persons": args.persons,
            "sent": sent["people"],
            "bytes": len(people_bytes),
            "missed_deadlines": schedules[2].missed,
            "put": percentiles_ms(put_ns["people"]),
            "baseline": people_probe.report(),
        }
    print(
        f"harness: bench {elapsed:.1f} s: scan sent {sent['scan']} received {scan_probe.received} "
        f"latency {result['scan']['baseline']['latency']}; odom sent {sent['odom']} received {odom_probe.received}; "
        f"cmd_vel received {cmd_probe.received} latency {result['cmd_vel']['latency']}"
        + (f"; people sent {sent['people']} received {people_probe.received}" if people_probe else ""),
        file=sys.stderr,
        flush=True,
    )
    write_json(args.out, result)
    lost = sent["scan"] - scan_probe.received + sent["odom"] - odom_probe.received
    failures = scan_probe.failures + odom_probe.failures + cmd_probe.failures
    if people_probe:
        lost += sent["people"] - people_probe.received
        failures += people_probe.failures
    return (EXIT_OK if lost == 0 and failures == 0 else EXIT_FAILED), result


# ---------------------------------------------------------------------------------------------
# selftest
# ---------------------------------------------------------------------------------------------


class Checks:
    def __init__(self):
        self.failed = []
        self.passed = 0

    def near(self, name, found, expected, tolerance):
        if (math.isinf(expected) and found == expected) or abs(found - expected) <= tolerance:
            self.passed += 1
        else:
            self.failed.append(f"{name}: expected {expected} ± {tolerance}, found {found}")

    def true(self, name, condition, detail=""):
        if condition:
            self.passed += 1
        else:
            self.failed.append(f"{name}: {detail}")


def check_ray_cast(checks):
    room = World((0.0, 0.0), (8.0, 5.0), [], [], {"rects": [], "circles": []})
    laser = Laser(360, 360.0, 0.05, 10.0)
    # Beam 0 looks along -x (angle_min = -pi), beam 90 along -y, 180 along +x, 270 along +y.
    ranges = laser.ranges(room, 1.0, 2.5, 0.0)
    checks.near("border behind (-x)", float(ranges[0]), 1.0, 1e-3)
    checks.near("border right (-y)", float(ranges[90]), 2.5, 1e-3)
    checks.near("border ahead (+x)", float(ranges[180]), 7.0, 1e-3)
    checks.near("border left (+y)", float(ranges[270]), 2.5, 1e-3)
    checks.near("corner at 45 deg", float(ranges[225]), math.hypot(2.5, 2.5), 1e-3)
    turned = laser.ranges(room, 1.0, 2.5, math.pi / 2.0)
    checks.near("laser turns with the base: ahead is +y", float(turned[180]), 2.5, 1e-3)
    checks.near("laser turns with the base: right is +x", float(turned[90]), 7.0, 1e-3)
    near_laser = Laser(4, 360.0, 0.05, 3.0)
    short = near_laser.ranges(room, 1.0, 2.5, 0.0)
    checks.near("no hit within range_max is +inf", float(short[2]), math.inf, 0.0)
    checks.near(
        "too close is -inf",
        float(Laser(4, 360.0, 0.05, 10.0).ranges(room, 0.01, 2.5, 0.0)[0]),
        -math.inf,
        0.0,
    )
    # A disc, a square turned 45 degrees (a diamond, vertex first) and a 0.1 m wall across x = 5.
    cluttered = World(
        (0.0, 0.0),
        (8.0, 5.0),
        [(3.0, 2.5, math.pi / 4.0, 0.5, 0.5), (5.0, 2.5, math.pi / 2.0, 2.55, 0.05)],
        [(1.0, 4.0, 0.5)],
        {"rects": ["diamond", "wall 0"], "circles": ["disc"]},
    )
    ranges = laser.ranges(cluttered, 1.0, 2.5, 0.0)
    checks.near("diamond vertex ahead", float(ranges[180]), 2.0 - math.sqrt(0.5), 1e-3)
    checks.near("disc to the left", float(ranges[270]), 1.0, 1e-3)
    behind_diamond = laser.ranges(cluttered, 4.0, 2.5, 0.0)
    checks.near("wall face ahead", float(behind_diamond[180]), 0.95, 1e-3)
    checks.near("diamond vertex behind", float(behind_diamond[0]), 1.0 - math.sqrt(0.5), 1e-3)
    clearance, name = cluttered.clearance(1.0, 2.5, 0.22)
    checks.near("clearance to the disc", clearance, 1.0 - 0.22, 1e-9)
    checks.true("nearest obstacle named", name in ("disc", "the map border"), name)
    clearance, name = cluttered.clearance(3.0, 2.5, 0.22)
    checks.true(
        "inside an obstacle is a collision", clearance < 0 and name == "diamond", f"{clearance} {name}"
    )
    # The wall file form becomes the same rectangle.
    scenario_world = scenario_from_dict(
        {
            "map": {"min": [0, 0], "max": [8, 5]},
            "walls": [{"from": [5, 0], "to": [5, 5]}],
            "objects": [{"id": "bottle1", "label": "bottle", "on": "table1"}],
            "robot": {
                "footprint": {"circle": 0.22},
                "subsystems": [],
                "pose": [4.0, 2.5, 0.0],
                "holding": None,
            },
        }
    )
    checks.near(
        "scenario wall face ahead", float(laser.ranges(scenario_world.world, 4.0, 2.5, 0.0)[180]), 0.95, 1e-3
    )
    check_grid(checks, laser)
    # Speed: the 1081-beam scan the bench and the issue's measurement use.
    many = Laser(1081, 270.0, 0.05, 10.0)
    t0 = time.perf_counter()
    for _ in range(40):
        many.ranges(cluttered, 1.0, 2.5, 0.3)
    return (time.perf_counter() - t0) / 40.0


def scenario_from_dict(data, files=None):
    """A Scenario read from `data` written to a temporary folder, with `files` (name → bytes)
    beside it."""
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        for name, content in (files or {}).items():
            with open(os.path.join(folder, name), "wb") as stream:
                stream.write(content)
        path = os.path.join(folder, "scenario.json")
        with open(path, "w", encoding="utf-8") as stream:
            json.dump(data, stream)
        return Scenario(path)


def check_grid(checks, laser):
    """An occupancy map read from a nav2 YAML and a P5 image: 40 x 20 cells of 0.1 m at origin
    (-1, -1), free (white) but for a black column at cells x = 30 and an unknown (grey 205, as in
    trinary mode with free_thresh 0.196) square of 2 x 2 cells at x 10-11, y 15-16; the image's
    top row is the grid's top row."""
    width, height = 40, 20
    pixels = np.full((height, width), 254, dtype=np.uint8)
    pixels[:, 30] = 0
    pixels[height - 1 - 16 : height - 1 - 14, 10:12] = 205
    image = f"P5\n# made by selftest\n{width} {height}\n255\n".encode() + pixels.tobytes()
    yaml = b"image: room.pgm\nresolution: 0.1\norigin: [-1.0, -1.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    scenario = scenario_from_dict(
        {
            "map": {"occupancy": "room.yaml"},
            "objects": [
                {"id": "disc", "label": "person", "pose": [-0.5, 0.5, 0.0], "shape": {"circle": 0.1}}
            ],
            "robot": {
                "footprint": {"circle": 0.22},
                "subsystems": [],
                "pose": [0.55, 0.05, 0.0],
                "holding": None,
            },
        },
        {"room.yaml": yaml, "room.pgm": image},
    )
    world = scenario.world
    checks.near("grid bounds", float(world.map_max[0] - world.map_min[0]), 4.0, 1e-9)
    # From (0.55, 0.05): cell x = 15.5, y = 10.5 in cells.
    ranges = laser.ranges(world, 0.55, 0.05, 0.0)
    checks.near("grid: black column ahead", float(ranges[180]), 2.0 - 0.55, 1e-3)
    checks.near("grid: outside the grid behind", float(ranges[0]), 0.55 + 1.0, 1e-3)
    checks.near("grid: outside the grid below", float(ranges[90]), 1.05, 1e-3)
    checks.near(
        "grid: unknown square is an obstacle", float(laser.ranges(world, 0.05, -0.5, 0.0)[270]), 1.0, 1e-3
    )
    diagonal = laser.ranges(world, 0.55, 0.05, 0.0)[225]
    checks.near("grid: 45 degrees to the top edge", float(diagonal), math.sqrt(2.0) * 0.95, 1e-3)
    checks.near(
        "grid: an object on top of the map", float(laser.ranges(world, -0.5, 0.0, 0.0)[270]), 0.4, 1e-3
    )
    published = decode(encode(grid_message(0, world.grid)), "nav_msgs/msg/OccupancyGrid")
    cells = np.asarray(published.data).reshape(height, width)
    checks.true(
        "grid message: bottom row first, map_server values",
        (published.info.width, published.info.height) == (width, height)
        and cells[10, 30] == 100
        and cells[15, 10] == -1
        and cells[0, 0] == 0
        and published.info.origin.position.x == -1.0,
        f"{published.info} {cells[10, 30]} {cells[15, 10]}",
    )
    clearance, name = world.clearance(1.5, 0.05, 0.22)
    checks.near("grid clearance to the column", clearance, 0.5 - 0.22, 1e-9)
    clearance, name = world.clearance(2.05, 0.05, 0.22)
    checks.true("grid: in a black cell is a collision", clearance < 0.0, f"{clearance} {name}")
    rotated = Grid(np.zeros((10, 10), dtype=bool), 0.1, (0.0, 0.0, math.pi / 2.0))
    checks.near(
        "rotated grid: its x axis is the map's y",
        float(rotated.cast(-0.5, 0.05, np.array([math.pi / 2.0]), 10.0)[0]),
        0.95,
        1e-3,
    )


def check_messages(checks):
    """Every message the harness publishes, and the ones it reads, round-trip through rosbags."""
    ns = 1_765_000_000_123_456_789
    laser = Laser(1081, 270.0, 0.05, 10.0)
    room = World((0.0, 0.0), (8.0, 5.0), [], [], {"rects": [], "circles": []})
    ranges = laser.ranges(room, 1.0, 2.5, 0.0)
    messages = [
        laser_scan_message(ns, ranges, laser.angle_min, laser.increment, 0.025, 0.05, 10.0),
        odometry_message(ns, (0.5, -0.25, 0.3), 0.4, -0.2),
        amcl_pose_message(ns, (1.0, 2.5, -1.2)),
        goal_message(ns, (7.0, 2.5, 0.0)),
        path_message(ns, [(1.0, 2.5, 0.0), (4.0, 2.5, 0.0), (7.0, 2.5, 0.0)]),
        twist(0.3, -0.1),
        T[TWIST_STAMPED](header=header(ns, "base_link"), twist=twist(0.3, -0.1)),
        tf_message(ns, [("odom", "base_link", (0.5, -0.25, 0.3)), ("map", "odom", (1.0, 2.5, 0.0))]),
    ]
    for message in messages:
        encoded = encode(message)
        decoded = decode(encoded, message.__msgtype__)
        checks.true(f"{message.__msgtype__} round trip", encode(decoded) == encoded, "re-encoding differs")
        checks.true(
            f"{message.__msgtype__} is XCDR1 little-endian",
            encoded[:4] == b"\x00\x01\x00\x00",
            encoded[:4].hex(),
        )
    scan = decode(encode(messages[0]), LASER_SCAN)
    checks.true("scan ranges survive", np.array_equal(scan.ranges, ranges), "ranges differ")
    checks.true("scan stamp survives", stamp_ns(scan.header) == ns, str(scan.header.stamp))
    checks.near("angle_max of 270 deg", scan.angle_max, math.radians(135.0), 1e-6)
    odom = decode(encode(messages[1]), ODOMETRY)
    checks.near("odom yaw survives", yaw_of(odom.pose.pose.orientation), 0.3, 1e-9)
    checks.true("odom frames", (odom.header.frame_id, odom.child_frame_id) == ("odom", "base_link"), "")
    patched = bytearray(encode(messages[0]))
    restamp(patched, ns + 1_000_000_001)
    checks.true(
        "restamped scan decodes with the new stamp",
        stamp_ns(decode(bytes(patched), LASER_SCAN).header) == ns + 1_000_000_001,
        "",
    )
    checks.near("path length", path_length(decode(encode(messages[4]), PATH)), 6.0, 1e-9)
    # The inbox counts what does not decode, by key, and says when the other twist type fits.
    inbox = Inbox(twist_stamped=False)

    class FakeSample:
        def __init__(self, key, payload):
            self.key_expr, self.payload = key, zenoh.ZBytes(payload)

    inbox.on_cmd_vel(FakeSample("cmd_vel", encode(messages[6])))
    inbox.on_cmd_vel(FakeSample("cmd_vel", b"\x00\x01\x00\x00garbage"))
    inbox.on_plan(FakeSample("plan", encode(messages[5])))
    inbox.on_cmd_vel(FakeSample("cmd_vel", encode(messages[5])))
    inbox.on_plan(FakeSample("plan", encode(path_message(ns, []))))
    checks.true(
        "an empty plan is counted but does not acknowledge the goal",
        (inbox.plan_count, inbox.nonempty_plan_count) == (1, 0),
        f"{inbox.plan_count} {inbox.nonempty_plan_count}",
    )
    checks.true(
        "decode failures counted by key",
        inbox.decode_failures == {"cmd_vel": 2, "plan": 1} and inbox.cmd_vel_count == 1,
        f"{inbox.decode_failures} {inbox.cmd_vel_count}",
    )
    checks.true(
        "type hint", "--twist-stamped" in inbox.failure_examples["cmd_vel"], inbox.failure_examples["cmd_vel"]
    )


def check_injections(checks):
    """Each injected kind is what it says: the bad ones fail rosbags' decoder or carry what the
    bridge must refuse, the valid ones decode."""
    laser = Laser(360, 360.0, 0.05, 10.0)
    expected_type = {
        "scan": LASER_SCAN,
        "amcl_pose": POSE_COV_STAMPED,
        "odom": ODOMETRY,
        "goal_pose": POSE_STAMPED,
        "map": "nav_msgs/msg/OccupancyGrid",
    }
    for kind in INJECTION_KINDS:
        topic, payload = injections(kind, 1_765_000_000_000_000_000, laser)
        try:
            message = decode(payload, expected_type[topic])
        except Exception:
            message = None
        if kind in ("malformed-scan", "garbage-scan", "type-mismatch"):
            checks.true(f"inject {kind} does not decode", message is None, "it decoded")
        elif kind == "huge-scan":
            checks.true(
                "inject huge-scan has 100 000 ranges",
                message is not None and len(message.ranges) == 100_000,
                "",
            )
        elif kind == "big-endian-scan":
            checks.true(
                "inject big-endian-scan decodes",
                message is not None and payload[:2] == b"\x00\x00",
                payload[:4].hex(),
            )
        elif kind.startswith("nan-"):
            checks.true(f"inject {kind} carries NaN", message is not None and "nan" in repr(message), "")
        elif kind == "bad-grid":
            checks.true(
                "inject bad-grid: 99 cells for 10 x 10", message is not None and len(message.data) == 99, ""
            )
        else:
            checks.true(f"inject {kind} decodes", message is not None, "")


def check_robot(checks, scenario):
    """The held command, the stale accounting and arrival, stepped with explicit times."""
    x0, y0, yaw0 = scenario.start
    robot = Robot(scenario, [x0 + 0.5 * math.cos(yaw0), y0 + 0.5 * math.sin(yaw0), 0.0], 0.3)
    robot.command(0.5, 0.0, 0.0)
    now = 0.0
    for _ in range(100):
        now += 0.01
        robot.step(0.01, now)
    checks.near("held command drives 0.5 m in 1 s", robot.travelled_m, 0.5, 1e-9)
    checks.near("stale after 0.5 s without cmd_vel", robot.stale_motion_s, 0.5, 0.011)
    robot.command(0.0, 0.0, now)
    for _ in range(101):
        now += 0.01
        robot.step(0.01, now)
    checks.true(
        "arrives after standing still 1 s",
        robot.arrived_at is not None,
        f"{robot.pose()} {robot.still_since}",
    )
    turning = Robot(scenario, scenario.goal, 0.3)
    turning.command(0.0, math.pi / 2.0, 0.0)
    for i in range(100):
        turning.step(0.01, 0.01 * (i + 1))
    checks.near("quarter turn in 1 s", turning.pose_odom()[2], math.pi / 2.0, 1e-9)
    x_odom, y_odom, _ = Robot(scenario, scenario.goal, 0.3).pose_odom()
    checks.near("odom starts at the origin", math.hypot(x_odom, y_odom), 0.0, 1e-12)


class PurePursuit:
    """A stand-in for astron: zero twists at 20 Hz until a goal arrives on goal_pose, then a
    straight-line plan on `plan` and pure pursuit along it from amcl_pose."""

    def __init__(self, session, keys, lookahead=0.5, speed=0.5, silent_after=None):
        self.lock = threading.Lock()
        # Stops publishing this many seconds after the goal arrives, as a dead astron side would.
        self.silent_after = silent_after
        self.goal_at = None
        self.session = session
        self.keys = keys
        self.lookahead, self.speed = lookahead, speed
        self.pose = self.goal = self.line = None
        self.stop = threading.Event()
        self.subscribers = [
            session.declare_subscriber(keys.amcl_pose, self.on_pose),
            session.declare_subscriber(keys.goal_pose, self.on_goal),
        ]
        self.pub_cmd = session.declare_publisher(keys.cmd_vel)
        self.pub_plan = session.declare_publisher(keys.plan)
        self.thread = threading.Thread(target=self.run, daemon=True)

    def on_pose(self, sample):
        message = decode(sample.payload.to_bytes(), POSE_COV_STAMPED)
        p = message.pose.pose
        with self.lock:
            self.pose = (p.position.x, p.position.y, yaw_of(p.orientation))

    def on_goal(self, sample):
        message = decode(sample.payload.to_bytes(), POSE_STAMPED)
        with self.lock:
            self.goal = (message.pose.position.x, message.pose.position.y)
            self.goal_at = self.goal_at or time.monotonic()
            if self.pose is not None:
                self.line = (self.pose[:2], self.goal)

    def command(self):
        with self.lock:
            pose, goal, line = self.pose, self.goal, self.line
        if pose is None or goal is None or line is None:
            return 0.0, 0.0, line
        x, y, yaw = pose
        remaining = math.hypot(goal[0] - x, goal[1] - y)
        if remaining < 0.1:
            return 0.0, 0.0, line
        (ax, ay), (bx, by) = line
        length = math.hypot(bx - ax, by - ay) or 1.0
        ux, uy = (bx - ax) / length, (by - ay) / length
        along = (x - ax) * ux + (y - ay) * uy
        target_along = min(along + self.lookahead, length)
        tx, ty = ax + ux * target_along, ay + uy * target_along
        dx, dy = tx - x, ty - y
        local_x = math.cos(yaw) * dx + math.sin(yaw) * dy
        local_y = -math.sin(yaw) * dx + math.cos(yaw) * dy
        distance = math.hypot(local_x, local_y)
        if local_x < 0.0 or abs(math.atan2(local_y, local_x)) > math.pi / 3.0:
            return 0.0, math.copysign(0.8, local_y), line
        v = min(self.speed, remaining)
        return v, 2.0 * local_y / (distance * distance) * v, line

    def run(self):
        sent_plan = None
        while not self.stop.wait(0.05):
            with self.lock:
                goal_at = self.goal_at
            if (
                self.silent_after is not None
                and goal_at is not None
                and time.monotonic() - goal_at > self.silent_after
            ):
                continue
            v, w, line = self.command()
            self.pub_cmd.put(encode(twist(v, w)))
            if line is not None and line != sent_plan:
                (ax, ay), (bx, by) = line
                points = [(ax + (bx - ax) * i / 10.0, ay + (by - ay) * i / 10.0, 0.0) for i in range(11)]
                self.pub_plan.put(encode(path_message(time.time_ns(), points)))
                sent_plan = line

    def close(self):
        self.stop.set()
        self.thread.join()
        for subscriber in self.subscribers:
            subscriber.undeclare()


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def closed_loop(args, timeout, silent_after):
    """`drive` on the selftest scenario against PurePursuit over a fresh localhost endpoint."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    hub = zenoh.open(zenoh_config("peer", listen=endpoint))
    controller = PurePursuit(hub, Keys(args.namespace), silent_after=silent_after)
    controller.thread.start()
    try:
        drive_args = argparse.Namespace(
            connect=endpoint,
            connect_timeout=5.0,
            scenario=args.scenario,
            namespace=args.namespace,
            goal=None,
            goal_tolerance=0.3,
            timeout=timeout,
            beams=args.beams,
            fov=360.0,
            scan_hz=40.0,
            odom_hz=20.0,
            pose_hz=5.0,
            twist_stamped=False,
            publish_map=False,
            tf=False,
            summary=None,
        )
        return drive(drive_args)
    finally:
        controller.close()
        hub.close()


def selftest(args):
    checks = Checks()
    scenario = Scenario(args.scenario)
    if scenario.goal is None:
        raise BadInput(f"{args.scenario}: field `task.goal`: selftest needs a goal")
    raycast_s = check_ray_cast(checks)
    check_messages(checks)
    check_injections(checks)
    check_robot(checks, scenario)
    log(
        f"offline checks: {checks.passed} passed, {len(checks.failed)} failed; 1081-beam ray cast {raycast_s * 1e3:.2f} ms"
    )
    for failure in checks.failed:
        log(f"FAILED {failure}")

    code, summary = closed_loop(args, args.timeout, silent_after=None)
    checks.true("closed loop arrives", summary["arrived"], f"final {summary['final_pose']}")
    checks.true("plan received", summary["plan"]["nonempty"] >= 1, str(summary["plan"]))
    plan_end = summary["plan"]["last_end_to_goal_m"]
    checks.near("the plan ends at the goal", math.inf if plan_end is None else plan_end, 0.0, 1e-4)
    checks.true("no collision", summary["collisions"]["count"] == 0, str(summary["collisions"]))
    checks.true("no decode failure", not summary["decode_failures"], str(summary["decode_failures"]))
    checks.true("no stale motion", summary["stale_motion_s"] == 0.0, str(summary["stale_motion_s"]))
    # A controller that falls silent mid-drive while commanding motion: the held command keeps
    # the robot going, and the summary must say so.
    log("selftest: a controller that falls silent 1 s after the goal (the robot holds its last command)")
    silent_code, silent = closed_loop(args, 3.0, silent_after=1.0)
    checks.true(
        "a silent controller is seen as stale motion",
        silent_code == EXIT_FAILED and silent["stale_motion_s"] > 1.0,
        f"exit {silent_code}, stale motion {silent['stale_motion_s']} s",
    )
    result = {
        "checks_passed": checks.passed,
        "checks_failed": checks.failed,
        "raycast_1081_beams_ms": round(raycast_s * 1e3, 4),
        "drive": summary,
    }
    write_json(args.summary, result)
    log(f"selftest: {checks.passed} checks passed, {len(checks.failed)} failed")
    for failure in checks.failed:
        log(f"FAILED {failure}")
    return EXIT_OK if code == EXIT_OK and not checks.failed else EXIT_FAILED


def grid_message(ns, grid):
    """The scenario's occupancy map as nav_msgs/OccupancyGrid: row-major from cell (0, 0) at the
    origin, the values map_server would publish."""
    message = occupancy_grid_message(ns, grid.width, grid.height, grid.resolution, grid.values.ravel())
    message.info.origin = pose(*grid.origin)
    return message


def occupancy_grid_message(ns, width, height, resolution, data):
    return T["nav_msgs/msg/OccupancyGrid"](
        header=header(ns, "map"),
        info=T["nav_msgs/msg/MapMetaData"](
            map_load_time=stamp(ns),
            resolution=resolution,
            width=width,
            height=height,
            origin=pose(0.0, 0.0, 0.0),
        ),
        data=np.asarray(data, dtype=np.int8),
    )


def injections(kind, ns, laser):
    """(topic, payload) of one bad (or unusual but valid) message of `kind`, as the issue's
    "Bad input" list has them; the payload is built by rosbags wherever it is valid CDR."""
    room = World((0.0, 0.0), (8.0, 5.0), [], [], {"rects": [], "circles": []})
    ranges = laser.ranges(room, 1.0, 2.5, 0.0)
    scan = laser_scan_message(
        ns, ranges, laser.angle_min, laser.increment, 0.025, laser.range_min, laser.range_max
    )
    if kind == "malformed-scan":  # a LaserScan cut off in its ranges
        payload = encode(scan)
        return "scan", payload[: len(payload) // 2]
    if kind == "garbage-scan":  # a valid encapsulation header, then noise
        return "scan", b"\x00\x01\x00\x00" + np.random.default_rng(ns % 2**32).bytes(200)
    if kind == "huge-scan":  # 100 000 ranges, well-formed
        many = Laser(100_000, 360.0, laser.range_min, laser.range_max)
        return "scan", encode(
            laser_scan_message(
                ns,
                many.ranges(room, 1.0, 2.5, 0.0),
                many.angle_min,
                many.increment,
                0.025,
                many.range_min,
                many.range_max,
            )
        )
    if kind == "big-endian-scan":  # valid: CDR_BE, which ROS 2 readers accept
        return "scan", bytes(TYPESTORE.serialize_cdr(scan, LASER_SCAN, little_endian=False))
    if kind == "type-mismatch":  # a Twist where a LaserScan is expected
        return "scan", encode(twist(0.1, 0.0))
    if kind == "nan-pose":
        return "amcl_pose", encode(amcl_pose_message(ns, (float("nan"), 2.5, 0.0)))
    if kind == "nan-odom":
        return "odom", encode(odometry_message(ns, (0.0, float("nan"), 0.0), float("nan"), 0.0))
    if kind == "nan-goal":
        return "goal_pose", encode(goal_message(ns, (float("nan"), 2.5, 0.0)))
    if kind == "bad-grid":  # 10 x 10 cells declared, 99 sent
        return "map", encode(occupancy_grid_message(ns, 10, 10, 0.05, np.zeros(99)))
    if kind == "grid":  # a valid 10 x 10 free map at the origin, for contrast
        return "map", encode(occupancy_grid_message(ns, 10, 10, 0.05, np.zeros(100)))
    raise BadInput(f"--kind: unknown kind {kind!r}")


INJECTION_KINDS = [
    "malformed-scan",
    "garbage-scan",
    "huge-scan",
    "big-endian-scan",
    "type-mismatch",
    "nan-pose",
    "nan-odom",
    "nan-goal",
    "bad-grid",
    "grid",
]


def inject(args):
    """Publishes `--count` messages of each `--kind` at `--hz`, stamped with the wall clock."""
    check_rate("--hz", args.hz, 0.1, 1000.0)
    check_rate("--count", args.count, 1, 1_000_000)
    keys = Keys(args.namespace)
    laser = Laser(args.beams, 360.0, 0.05, 10.0)
    session = open_client(args.connect, args.connect_timeout)
    sent = {}
    try:
        publishers = {}
        time.sleep(args.settle)
        for kind in args.kind:
            for _ in range(args.count):
                if STOP.is_set():
                    break
                topic, payload = injections(kind, time.time_ns(), laser)
                if topic not in publishers:
                    publishers[topic] = session.declare_publisher(getattr(keys, topic))
                publishers[topic].put(payload)
                sent[f"{kind} on {getattr(keys, topic)}"] = (
                    sent.get(f"{kind} on {getattr(keys, topic)}", 0) + 1
                )
                time.sleep(1.0 / args.hz)
        time.sleep(args.settle)
    finally:
        session.close()
    log(f"inject: sent {sent}")
    write_json(args.out, {"endpoint": args.connect, "sent": sent})
    return EXIT_OK


def peer(args):
    """A plain Zenoh peer listening on the endpoint, standing in for the bridge so `bench` and
    `drive` can be tried without astron: it routes between its clients and, with --cmd-vel-hz,
    publishes zero TwistStamped on cmd_vel stamped right before `put`."""
    keys = Keys(args.namespace)
    try:
        session = zenoh.open(zenoh_config("peer", listen=args.listen))
    except zenoh.ZError as error:
        raise BadInput(f"--listen {args.listen}: {error}") from None
    log(
        f"peer listening on {args.listen}"
        + (f", {keys.cmd_vel} TwistStamped at {args.cmd_vel_hz} Hz" if args.cmd_vel_hz else "")
    )
    sent = 0
    try:
        publisher = session.declare_publisher(keys.cmd_vel)
        payload = bytearray(encode(T[TWIST_STAMPED](header=header(0, "base_link"), twist=twist(0.0, 0.0))))
        started = time.monotonic()
        schedule = Schedule(args.cmd_vel_hz, started) if args.cmd_vel_hz else None
        while (args.duration is None or time.monotonic() - started < args.duration) and not STOP.is_set():
            if schedule is None:
                time.sleep(0.1)
                continue
            if schedule.due(time.monotonic()):
                restamp(payload, time.time_ns())
                publisher.put(bytes(payload))
                sent += 1
            pause = schedule.next - time.monotonic()
            if pause > 0:
                time.sleep(pause)
    except KeyboardInterrupt:
        pass
    finally:
        session.close()
    log(f"peer done, cmd_vel sent {sent}")
    return EXIT_OK


# ---------------------------------------------------------------------------------------------
# Command line.
# ---------------------------------------------------------------------------------------------


def parser():
    top = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    commands = top.add_subparsers(dest="command", required=True)

    def connection(sub):
        sub.add_argument(
            "--connect", required=True, help="Zenoh endpoint of the bridge, e.g. tcp/127.0.0.1:7447"
        )
        sub.add_argument(
            "--connect-timeout", type=float, default=10.0, help="seconds to keep retrying the connection"
        )
        sub.add_argument("--namespace", default="", help="key prefix: `ns` makes /scan the key ns/scan")

    def laser(sub, beams):
        sub.add_argument("--beams", type=int, default=beams, help="laser beams")
        sub.add_argument("--fov", type=float, default=360.0, help="laser field of view, degrees")

    d = commands.add_parser("drive", help="play the scenario's robot against the bridge")
    connection(d)
    d.add_argument("--scenario", required=True, help="astron scenario JSON")
    d.add_argument("--goal", help="x,y[,yaw] in the map frame (default: the scenario's task.goal, yaw 0)")
    d.add_argument("--goal-tolerance", type=float, default=0.3, help="arrival radius, metres")
    d.add_argument("--timeout", type=float, default=60.0, help="seconds before giving up (exit 1)")
    laser(d, 360)
    d.add_argument("--scan-hz", type=float, default=20.0, help="laser rate (astron's sim-world default)")
    d.add_argument("--odom-hz", type=float, default=20.0)
    d.add_argument("--pose-hz", type=float, default=5.0, help="amcl_pose rate; 0: no amcl_pose")
    d.add_argument("--twist-stamped", action="store_true", help="cmd_vel carries TwistStamped, not Twist")
    d.add_argument(
        "--tf",
        action="store_true",
        help="also publish `tf` (odom -> base_link with odom, map -> odom with amcl_pose) and `tf_static` "
        "(base_link -> laser, once cmd_vel arrives)",
    )
    d.add_argument(
        "--publish-map",
        action="store_true",
        help="publish the scenario's occupancy map on `map` (OccupancyGrid) once cmd_vel arrives",
    )
    d.add_argument("--summary", help="write the result as JSON here")

    b = commands.add_parser(
        "bench", help="publish scans and odometry at fixed rates and measure the baseline"
    )
    connection(b)
    b.add_argument("--duration", type=float, required=True, help="seconds of publishing")
    laser(b, 1081)
    b.add_argument("--scan-hz", type=float, default=40.0)
    b.add_argument("--odom-hz", type=float, default=20.0)
    b.add_argument(
        "--scenario", help="ray cast the scans in this scenario (default: an empty 8 m x 5 m room)"
    )
    b.add_argument(
        "--congestion",
        choices=["drop", "block"],
        default="drop",
        help="Zenoh congestion control of the publishers",
    )
    b.add_argument(
        "--people-hz", type=float, default=0.0, help="astron_msgs/Persons rate; 0 (default): no people"
    )
    b.add_argument(
        "--people-msgs", help="folder with person.msg and persons.msg, the astron_msgs definitions"
    )
    b.add_argument("--people-key", default="astron/persons", help="ROS topic of the persons")
    b.add_argument("--persons", type=int, default=2, help="persons in each message")
    b.add_argument(
        "--cmd-vel-samples",
        action="store_true",
        help="keep every cmd_vel's [stamp, receive] wall-clock ns in the JSON (cmd_vel.samples)",
    )
    b.add_argument("--settle", type=float, default=1.0, help="seconds to wait before and after publishing")
    b.add_argument("--out", help="write the result as JSON here")

    s = commands.add_parser("selftest", help="check the harness against an in-script controller, no astron")
    s.add_argument("--scenario", required=True, help="astron scenario JSON with a task.goal")
    s.add_argument("--namespace", default="")
    s.add_argument("--timeout", type=float, default=60.0)
    laser(s, 360)
    s.add_argument("--summary", help="write the result as JSON here")
    i = commands.add_parser(
        "inject", help="publish the issue's bad inputs (malformed CDR, NaN, huge scans, ...)"
    )
    connection(i)
    i.add_argument(
        "--kind", action="append", required=True, choices=INJECTION_KINDS, help="repeat for several kinds"
    )
    i.add_argument("--count", type=int, default=10, help="messages of each kind")
    i.add_argument("--hz", type=float, default=10.0)
    i.add_argument("--beams", type=int, default=360, help="beams of the scans that carry a scan")
    i.add_argument("--settle", type=float, default=0.5, help="seconds to wait before and after publishing")
    i.add_argument("--out", help="write what was sent as JSON here")

    p = commands.add_parser(
        "peer", help="a plain listening Zenoh peer standing in for the bridge (no astron)"
    )
    p.add_argument("--listen", required=True, help="endpoint to listen on, e.g. tcp/127.0.0.1:7447")
    p.add_argument("--namespace", default="")
    p.add_argument(
        "--cmd-vel-hz",
        type=float,
        default=0.0,
        help="publish stamped zero TwistStamped on cmd_vel at this rate",
    )
    p.add_argument("--duration", type=float, help="seconds to run (default: until interrupted)")
    return top


def main(argv=None):
    args = parser().parse_args(argv)
    zenoh.init_log_from_env_or("error")
    for number in (signal.SIGTERM, signal.SIGINT):
        signal.signal(number, lambda *_: STOP.set())
    try:
        if args.command == "drive":
            return drive(args)[0]
        if args.command == "bench":
            return bench(args)[0]
        if args.command == "peer":
            return peer(args)
        if args.command == "inject":
            return inject(args)
        return selftest(args)
    except BadInput as error:
        log(f"error: {error}")
        return EXIT_BAD_INPUT
    except ConnectionError as error:
        log(f"error: {error}")
        return EXIT_NO_CONNECTION


if __name__ == "__main__":
    sys.exit(main())
