#!/usr/bin/python3
"""Writes CSV recordings as one ROS 1 bag (docs/ros.md, "Making a bag"): each --stream is one CSV
file published on one topic, a message per row, its header stamp (and the bag's receive time) the
row's time plus --time-offset seconds, its fields filled from the named columns.

  /usr/bin/python3 scripts/csv_to_bag.py --out ASPHALT/00.bag --time-offset 1 \\
    --stream ../shared/data/borealtc_husky/ASPHALT/pro_00.csv /wheels sensor_msgs/JointState \\
             effort.left=curL effort.right=curR velocity.left=velL velocity.right=velR \\
    --stream ../shared/data/borealtc_husky/ASPHALT/imu_00.csv /imu sensor_msgs/Imu \\
             angular_velocity.x=wx angular_velocity.y=wy angular_velocity.z=wz \\
             linear_acceleration.x=ax linear_acceleration.y=ay linear_acceleration.z=az

A field is a message field path (the ones `underfoot` reads: docs/ros.md, "Fields"); for
sensor_msgs/JointState `position.NAME`, `velocity.NAME`, `effort.NAME` add joint NAME to the
message's names, in the order first given; for a MultiArray `data[I]`. `time=COLUMN` names the time
column (default `time`), `time_unit=ms|us|ns` its unit. Rows are written in time order across the
streams, as a recorder on the robot would have written them. Needs python3-rosbag and the message
packages (scripts/install_deps.sh).

A ROS time has nanosecond resolution, so each time is rounded to the nearest nanosecond.
--csv-twin DIR also writes each stream's CSV as it went into the bag: its file name, a `time`
column in integer nanoseconds (read it with time_unit = "ns"), the same value columns. Underfoot
reads a bag and its twin into the same doubles (docs/ros.md), which is what the bag test compares.
"""
import argparse
import csv
import math
import os
import sys

import genpy
import rosbag

TYPES = {
    "sensor_msgs/Imu": ("sensor_msgs.msg", "Imu"),
    "sensor_msgs/JointState": ("sensor_msgs.msg", "JointState"),
    "std_msgs/Float32": ("std_msgs.msg", "Float32"),
    "std_msgs/Float64": ("std_msgs.msg", "Float64"),
    "std_msgs/Float32MultiArray": ("std_msgs.msg", "Float32MultiArray"),
    "std_msgs/Float64MultiArray": ("std_msgs.msg", "Float64MultiArray"),
    "geometry_msgs/Twist": ("geometry_msgs.msg", "Twist"),
    "geometry_msgs/TwistStamped": ("geometry_msgs.msg", "TwistStamped"),
    "geometry_msgs/WrenchStamped": ("geometry_msgs.msg", "WrenchStamped"),
}
UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}


def fail(msg):
    sys.exit(f"csv_to_bag: {msg}")


def message_class(type_name):
    if type_name not in TYPES:
        fail(f"type {type_name} is not written (written are: {', '.join(TYPES)})")
    module, name = TYPES[type_name]
    return getattr(__import__(module, fromlist=[name]), name)


class Stream:
    def __init__(self, spec):
        if len(spec) < 4:
            fail(f"--stream {' '.join(spec)}: needs CSV TOPIC TYPE and at least one FIELD=COLUMN")
        self.csv, self.topic, self.type = spec[0], spec[1], spec[2]
        self.cls = message_class(self.type)
        self.time_column, self.scale = "time", 1.0
        self.fields = []  # (path, column)
        for item in spec[3:]:
            if "=" not in item:
                fail(f"--stream {self.csv}: '{item}' is not FIELD=COLUMN")
            key, column = item.split("=", 1)
            if key == "time":
                self.time_column = column
            elif key == "time_unit":
                if column not in UNITS:
                    fail(f"--stream {self.csv}: time_unit {column} (s, ms, us or ns)")
                self.scale = UNITS[column]
            else:
                self.fields.append((key, column))
        self.joints = []
        if self.type == "sensor_msgs/JointState":
            for path, _ in self.fields:
                part, _, joint = path.partition(".")
                if part not in ("position", "velocity", "effort") or not joint:
                    fail(f"--stream {self.csv}: JointState field {path} (position.NAME, velocity.NAME, effort.NAME)")
                if joint not in self.joints:
                    self.joints.append(joint)

    def rows(self):
        with open(self.csv, newline="") as f:
            reader = csv.DictReader(f)
            for column in [self.time_column] + [c for _, c in self.fields]:
                if column not in (reader.fieldnames or []):
                    fail(f"{self.csv}: no column {column} (it has {', '.join(reader.fieldnames or [])})")
            for line, row in enumerate(reader, start=2):
                try:
                    t = float(row[self.time_column]) * self.scale
                    values = [float(row[c]) for _, c in self.fields]
                except ValueError as e:
                    fail(f"{self.csv}:{line}: {e}")
                yield line, t, values

    def message(self, stamp, values):
        m = self.cls()
        if hasattr(m, "header"):
            m.header.stamp = stamp
        if self.type == "sensor_msgs/JointState":
            m.name = list(self.joints)
            parts = {"position": [math.nan] * len(self.joints), "velocity": [math.nan] * len(self.joints),
                     "effort": [math.nan] * len(self.joints)}
            used = set()
            for (path, _), v in zip(self.fields, values):
                part, _, joint = path.partition(".")
                parts[part][self.joints.index(joint)] = v
                used.add(part)
            for part in ("position", "velocity", "effort"):
                setattr(m, part, parts[part] if part in used else [])
            return m
        for (path, _), v in zip(self.fields, values):
            if path.startswith("data[") and path.endswith("]"):
                i = int(path[5:-1])
                while len(m.data) <= i:
                    m.data.append(math.nan)
                m.data[i] = v
                continue
            target = m
            parts = path.split(".")
            for p in parts[:-1]:
                if not hasattr(target, p):
                    fail(f"--stream {self.csv}: {self.type} has no field {path}")
                target = getattr(target, p)
            if not hasattr(target, parts[-1]):
                fail(f"--stream {self.csv}: {self.type} has no field {path}")
            setattr(target, parts[-1], v)
        return m


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="the bag to write")
    ap.add_argument("--stream", nargs="+", action="append", required=True, metavar="ARG",
                    help="CSV TOPIC TYPE FIELD=COLUMN ... [time=COLUMN] [time_unit=s|ms|us|ns]")
    ap.add_argument("--time-offset", type=float, default=0.0,
                    help="seconds added to every time (ROS time cannot be negative, and a zero stamp means unset)")
    ap.add_argument("--csv-twin", metavar="DIR",
                    help="also write each stream as CSV with the bag's nanosecond times (float64 fields are exact)")
    args = ap.parse_args()
    streams = [Stream(s) for s in args.stream]
    events = []
    for k, s in enumerate(streams):
        for line, t, values in s.rows():
            t += args.time_offset
            if not t > 0:
                fail(f"{s.csv}:{line}: time {t} is not after 0 (give --time-offset)")
            events.append((t, k, line, values))
    events.sort(key=lambda e: (e[0], e[1], e[2]))
    twins = []
    if args.csv_twin:
        os.makedirs(args.csv_twin, exist_ok=True)
        for s in streams:
            f = open(os.path.join(args.csv_twin, os.path.basename(s.csv)), "w", newline="")
            f.write(",".join(["time"] + [c for _, c in s.fields]) + "\n")
            twins.append(f)
    with rosbag.Bag(args.out, "w") as bag:
        for t, k, _, values in events:
            ns = round(t * 1e9)  # the nearest nanosecond (genpy's from_sec truncates)
            stamp = genpy.Time(secs=ns // 1000000000, nsecs=ns % 1000000000)
            bag.write(streams[k].topic, streams[k].message(stamp, values), t=stamp)
            if twins:
                twins[k].write(",".join([str(ns)] + [repr(v) for v in values]) + "\n")
    for f in twins:
        f.close()
    print(f"csv_to_bag: {args.out}: {len(events)} messages on {len(streams)} topics")


if __name__ == "__main__":
    main()
