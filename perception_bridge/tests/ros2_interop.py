"""The ROS 2 side of perception_bridge/tests/ros2_interop.rs, with rosbags' CDR serializers.

Usage: ros2_interop.py DIR

DIR holds person.msg and persons.msg (astron_msgs, as the Rust side defines them) and rust/,
one CDR payload per case that the Rust side encoded. This script

(a) serialises each case's message with rosbags (little-endian into DIR/rosbags/, the LaserScan
    also big-endian into DIR/rosbags_be/) for the Rust side to decode;
(b) deserialises each of DIR/rust/ with rosbags and compares it, field by field, with the same
    message built here;
(c) computes rosbags' RIHS01 hash of every type.

It prints one JSON object: {"hashes": {type: hash}, "decoded": {case: {"equal", "difference",
"same_bytes", "message"}}}. Non-finite floats appear in "message" as the strings "inf",
"-inf", "nan" (JSON has no such numbers).

The values below are the same as in ros2_interop.rs's `cases()`: change both together. They
are exactly representable in float32, so both sides round nothing.
"""

import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

INF = math.inf

TYPES = [
    'builtin_interfaces/msg/Time',
    'std_msgs/msg/Header',
    'std_msgs/msg/String',
    'geometry_msgs/msg/Vector3',
    'geometry_msgs/msg/Point',
    'geometry_msgs/msg/Quaternion',
    'geometry_msgs/msg/Pose',
    'geometry_msgs/msg/PoseWithCovariance',
    'geometry_msgs/msg/Twist',
    'geometry_msgs/msg/TwistWithCovariance',
    'geometry_msgs/msg/PoseStamped',
    'geometry_msgs/msg/PoseWithCovarianceStamped',
    'geometry_msgs/msg/TwistStamped',
    'geometry_msgs/msg/Transform',
    'geometry_msgs/msg/TransformStamped',
    'sensor_msgs/msg/LaserScan',
    'nav_msgs/msg/Odometry',
    'nav_msgs/msg/MapMetaData',
    'nav_msgs/msg/OccupancyGrid',
    'nav_msgs/msg/Path',
    'tf2_msgs/msg/TFMessage',
    'astron_msgs/msg/Person',
    'astron_msgs/msg/Persons',
]


def typestore(directory):
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    types.update(get_types_from_msg((directory / 'person.msg').read_text(), 'astron_msgs/msg/Person'))
    types.update(get_types_from_msg((directory / 'persons.msg').read_text(), 'astron_msgs/msg/Persons'))
    store.register(types)
    return store


def cases(store):
    """case name -> (type name, message)."""
    t = store.types
    Time = t['builtin_interfaces/msg/Time']
    Header = t['std_msgs/msg/Header']
    Vector3 = t['geometry_msgs/msg/Vector3']
    Point = t['geometry_msgs/msg/Point']
    Quaternion = t['geometry_msgs/msg/Quaternion']
    Pose = t['geometry_msgs/msg/Pose']
    PoseStamped = t['geometry_msgs/msg/PoseStamped']

    def header(sec, nanosec, frame_id):
        return Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame_id)

    def f64(values):
        return np.array(values, dtype=np.float64)

    def f32(values):
        return np.array(values, dtype=np.float32)

    turned = Quaternion(x=0.0, y=0.0, z=0.6, w=0.8)
    identity = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
    scan = t['sensor_msgs/msg/LaserScan']
    person = t['astron_msgs/msg/Person']
    transform_stamped = t['geometry_msgs/msg/TransformStamped']
    transform = t['geometry_msgs/msg/Transform']
    return {
        'LaserScan': ('sensor_msgs/msg/LaserScan', scan(
            header=header(1_700_000_000, 123_456_789, 'laser'),
            angle_min=-1.5, angle_max=1.5, angle_increment=0.75,
            time_increment=2.0 ** -13, scan_time=0.03125,
            range_min=0.0625, range_max=30.0,
            ranges=f32([1.0, INF, 2.5, -INF, 0.5]),
            intensities=f32([100.0, 0.0, 7.5, 1.0, 2.0]),
        )),
        'LaserScan_empty': ('sensor_msgs/msg/LaserScan', scan(
            header=header(0, 0, ''),
            angle_min=0.0, angle_max=0.0, angle_increment=0.0,
            time_increment=0.0, scan_time=0.0, range_min=0.0, range_max=0.0,
            ranges=f32([]), intensities=f32([]),
        )),
        'Odometry': ('nav_msgs/msg/Odometry', t['nav_msgs/msg/Odometry'](
            header=header(12, 500, 'odom'),
            child_frame_id='base_link',
            pose=t['geometry_msgs/msg/PoseWithCovariance'](
                pose=Pose(position=Point(x=1.5, y=-2.25, z=0.125), orientation=turned),
                covariance=f64([i * 0.5 for i in range(36)]),
            ),
            twist=t['geometry_msgs/msg/TwistWithCovariance'](
                twist=t['geometry_msgs/msg/Twist'](
                    linear=Vector3(x=0.375, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=-0.25),
                ),
                covariance=f64([100.0 + i for i in range(36)]),
            ),
        )),
        'PoseStamped': ('geometry_msgs/msg/PoseStamped', PoseStamped(
            header=header(3, 4, 'map'),
            pose=Pose(position=Point(x=4.5, y=5.5, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=-0.6, w=0.8)),
        )),
        'PoseWithCovarianceStamped': ('geometry_msgs/msg/PoseWithCovarianceStamped',
            t['geometry_msgs/msg/PoseWithCovarianceStamped'](
                header=header(5, 6, 'map'),
                pose=t['geometry_msgs/msg/PoseWithCovariance'](
                    pose=Pose(position=Point(x=-1.0, y=2.0, z=0.0), orientation=identity),
                    covariance=f64([i * 0.25 for i in range(36)]),
                ),
            )),
        'Twist': ('geometry_msgs/msg/Twist', t['geometry_msgs/msg/Twist'](
            linear=Vector3(x=0.5, y=0.125, z=0.0), angular=Vector3(x=0.0, y=0.0, z=1.25),
        )),
        'TwistStamped': ('geometry_msgs/msg/TwistStamped', t['geometry_msgs/msg/TwistStamped'](
            header=header(7, 8, 'base_link'),
            twist=t['geometry_msgs/msg/Twist'](
                linear=Vector3(x=0.25, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=-0.5),
            ),
        )),
        'Path': ('nav_msgs/msg/Path', t['nav_msgs/msg/Path'](
            header=header(9, 10, 'map'),
            poses=[
                PoseStamped(header=header(9, 10, 'map'),
                            pose=Pose(position=Point(x=0.0, y=0.0, z=0.0), orientation=identity)),
                PoseStamped(header=header(9, 11, 'm'),
                            pose=Pose(position=Point(x=1.0, y=0.5, z=0.0), orientation=turned)),
                PoseStamped(header=header(9, 12, 'map_3'),
                            pose=Pose(position=Point(x=2.0, y=1.5, z=0.0), orientation=turned)),
            ],
        )),
        'Path_empty': ('nav_msgs/msg/Path', t['nav_msgs/msg/Path'](header=header(1, 2, 'ma'), poses=[])),
        'OccupancyGrid': ('nav_msgs/msg/OccupancyGrid', t['nav_msgs/msg/OccupancyGrid'](
            header=header(11, 12, 'map'),
            info=t['nav_msgs/msg/MapMetaData'](
                map_load_time=Time(sec=13, nanosec=14), resolution=0.0625, width=3, height=2,
                origin=Pose(position=Point(x=-10.5, y=-4.25, z=0.0), orientation=turned),
            ),
            data=np.array([-1, 0, 100, 50, 0, -1], dtype=np.int8),
        )),
        'TFMessage': ('tf2_msgs/msg/TFMessage', t['tf2_msgs/msg/TFMessage'](transforms=[
            transform_stamped(header=header(15, 16, 'odom'), child_frame_id='base_link',
                              transform=transform(translation=Vector3(x=1.0, y=2.0, z=0.0), rotation=identity)),
            transform_stamped(header=header(15, 17, 'base_link'), child_frame_id='laser',
                              transform=transform(translation=Vector3(x=0.25, y=0.0, z=0.5), rotation=turned)),
        ])),
        'String': ('std_msgs/msg/String', t['std_msgs/msg/String'](data='héllo wörld')),
        'Persons': ('astron_msgs/msg/Persons', t['astron_msgs/msg/Persons'](
            header=header(19, 20, 'map'),
            persons=[
                person(id='7', joints=f64([j * 0.5 for j in range(75)]),
                       confidence=f32([c * 0.03125 for c in range(25)])),
                person(id='a1b2c', joints=f64([-float(j) for j in range(75)]), confidence=f32([1.0] * 25)),
            ],
        )),
    }


def difference(a, b, path='message'):
    """The path of the first field where a and b differ, or None."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        if a.dtype != b.dtype:
            return f'{path}: dtype {a.dtype} != {b.dtype}'
        if a.shape != b.shape:
            return f'{path}: shape {a.shape} != {b.shape}'
        equal = np.array_equal(a, b, equal_nan=a.dtype.kind == 'f')
        return None if equal else f'{path}: {a.tolist()} != {b.tolist()}'
    if dataclasses.is_dataclass(a):
        if type(a) is not type(b):
            return f'{path}: {type(a).__name__} != {type(b).__name__}'
        for field in dataclasses.fields(a):
            found = difference(getattr(a, field.name), getattr(b, field.name), f'{path}.{field.name}')
            if found:
                return found
        return None
    if isinstance(a, list):
        if not isinstance(b, list) or len(a) != len(b):
            return f'{path}: length {len(a)} != {len(b) if isinstance(b, list) else b!r}'
        for index, (x, y) in enumerate(zip(a, b)):
            found = difference(x, y, f'{path}[{index}]')
            if found:
                return found
        return None
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return None
    return None if a == b and type(a) is type(b) else f'{path}: {a!r} != {b!r}'


def jsonable(value):
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if dataclasses.is_dataclass(value):
        return {field.name: jsonable(getattr(value, field.name)) for field in dataclasses.fields(value)}
    if isinstance(value, list):
        return [jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return 'nan' if math.isnan(value) else ('inf' if value > 0 else '-inf')
    return value


def main():
    directory = Path(sys.argv[1])
    store = typestore(directory)
    known = cases(store)
    for name in ('rosbags', 'rosbags_be'):
        (directory / name).mkdir(exist_ok=True)
    for name, (typename, message) in known.items():
        (directory / 'rosbags' / f'{name}.cdr').write_bytes(
            bytes(store.serialize_cdr(message, typename, little_endian=True)))
    typename, message = known['LaserScan']
    (directory / 'rosbags_be' / 'LaserScan.cdr').write_bytes(
        bytes(store.serialize_cdr(message, typename, little_endian=False)))

    decoded = {}
    for path in sorted((directory / 'rust').glob('*.cdr')):
        name = path.stem
        typename, expected = known[name]
        raw = path.read_bytes()
        try:
            message = store.deserialize_cdr(raw, typename)
        except Exception as error:  # noqa: BLE001 - reported to the Rust side, which fails
            decoded[name] = {'equal': False, 'difference': f'rosbags could not decode: {error}',
                             'same_bytes': False, 'message': None}
            continue
        found = difference(message, expected)
        decoded[name] = {
            'equal': found is None,
            'difference': found,
            'same_bytes': bytes(store.serialize_cdr(message, typename, little_endian=True)) == raw,
            'message': jsonable(message),
        }
    hashes = {typename: store.hash_rihs01(typename) for typename in TYPES}
    json.dump({'hashes': hashes, 'decoded': decoded}, sys.stdout)


if __name__ == '__main__':
    main()
