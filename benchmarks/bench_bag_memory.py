"""Memory of reading a long bag: 1e6 JointState messages (plus /cmd_vel and /odom) in MCAP and ROS 1.

Run:  python benchmarks/bench_bag_memory.py  [--messages 1000000] [--joints 12] [--kinds mcap,ros1]

Writes, per storage, a bag of ``--messages`` ``sensor_msgs/JointState`` messages at 1 kHz
(``--joints`` joints, efforts and velocities), a 50 Hz ``/cmd_vel`` that walks in the
middle third and a 100 Hz ``/odom``, into a temporary folder. Then, each in a fresh Python
process, it measures the peak resident memory (``VmHWM`` of ``/proc/self/status``) of:

- ``baseline``: importing sawbench.logs and opening nothing (the interpreter and libraries);
- ``energy``: ``compute_energy(bag)`` end to end (the window from ``/cmd_vel``);
- ``walk``: ``read_log_data`` with a pose source (odometry) as ``record --log`` does for a walk
  (the joint samples of the walk's window kept);
- ``all``: the same, keeping every joint sample of the bag (no window known);

and prints them side by side with the memory per message above the baseline, and the
load average. Target: under 300 MB for 1e6 messages.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

T0_NS = 1_700_000_000 * 1_000_000_000


def write_bag(folder: Path, kind: str, messages: int, joints: int) -> Path:
    """A bag of ``messages`` joint states at 1 kHz, /cmd_vel at 50 Hz and /odom at 100 Hz."""
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC if kind == "ros1" else Stores.ROS2_HUMBLE)
    g = ts.types
    names = [f"joint_{j:02d}" for j in range(joints)]
    duration = messages / 1000.0
    walk = (duration / 3, 2 * duration / 3)

    def header(t_ns, frame=""):
        kw = {"stamp": g["builtin_interfaces/msg/Time"](sec=t_ns // 10**9, nanosec=t_ns % 10**9), "frame_id": frame}
        if "seq" in g["std_msgs/msg/Header"].__dataclass_fields__:
            kw["seq"] = 0
        return g["std_msgs/msg/Header"](**kw)

    js_type, tw_type, od_type = "sensor_msgs/msg/JointState", "geometry_msgs/msg/Twist", "nav_msgs/msg/Odometry"
    serialize = ts.serialize_ros1 if kind == "ros1" else ts.serialize_cdr
    phases = np.linspace(0, 2, joints)
    zeros = np.zeros(joints)

    def rows():
        for k in range(messages):
            t = k / 1000.0
            t_ns = T0_NS + k * 1_000_000
            msg = g[js_type](header=header(t_ns), name=names, position=zeros,
                             velocity=3.0 * np.sin(2 * math.pi * 1.4 * t + phases + 0.8),
                             effort=40.0 * np.sin(2 * math.pi * 1.4 * t + phases))
            yield t_ns, "/joint_states", serialize(msg, js_type)
            if k % 20 == 0:
                v = 0.5 if walk[0] <= t < walk[1] else 0.0
                V = g["geometry_msgs/msg/Vector3"]
                yield t_ns, "/cmd_vel", serialize(g[tw_type](linear=V(x=v, y=0.0, z=0.0),
                                                             angular=V(x=0.0, y=0.0, z=0.0)), tw_type)
            if k % 10 == 0:
                x = 0.5 * (min(max(t, walk[0]), walk[1]) - walk[0])
                pose = g["geometry_msgs/msg/PoseWithCovariance"](
                    pose=g["geometry_msgs/msg/Pose"](position=g["geometry_msgs/msg/Point"](x=x, y=0.0, z=0.9),
                                                     orientation=g["geometry_msgs/msg/Quaternion"](
                                                         x=0.0, y=0.0, z=0.0, w=1.0)),
                    covariance=np.zeros(36))
                V = g["geometry_msgs/msg/Vector3"]
                twist = g["geometry_msgs/msg/TwistWithCovariance"](
                    twist=g[tw_type](linear=V(x=0.0, y=0.0, z=0.0), angular=V(x=0.0, y=0.0, z=0.0)),
                    covariance=np.zeros(36))
                yield t_ns, "/odom", serialize(g[od_type](header=header(t_ns, "odom"), child_frame_id="base",
                                                          pose=pose, twist=twist), od_type)

    topics = {"/joint_states": js_type, "/cmd_vel": tw_type, "/odom": od_type}
    if kind == "ros1":
        from rosbags.rosbag1 import Writer

        path = folder / "long.bag"
        with Writer(path) as w:
            conns = {t: w.add_connection(t, typ, typestore=ts) for t, typ in topics.items()}
            for t_ns, topic, raw in rows():
                w.write(conns[topic], t_ns, raw)
        return path
    from rosbags.rosbag2 import StoragePlugin, Writer

    path = folder / f"long_{kind}"
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3) as w:
        conns = {t: w.add_connection(t, typ, typestore=ts) for t, typ in topics.items()}
        for t_ns, topic, raw in rows():
            w.write(conns[topic], t_ns, raw)
    return path


PROBE = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    from sawbench.logs import compute_energy, read_log_data
    from sawbench.logs.formats import LogFormat, PoseSpec
    what, path = sys.argv[1], sys.argv[2]
    out = {}
    if what == "energy":
        r = compute_energy(path)
        out = {"work_j": r.work_j, "n_samples": r.n_samples, "window_s": r.window_s}
    elif what in ("walk", "all"):
        d = read_log_data(path, LogFormat(pose=PoseSpec(source="odometry", topic="/odom")),
                          window_s="command" if what == "walk" else None)
        out = {"joint_rows": sum(g.n_samples for g in d.motor_groups), "poses": int(d.pose.time_s.size)}
    # VmHWM: the peak resident size of this process image (ru_maxrss would also count the parent's
    # memory at the fork)
    hwm = next(line for line in open("/proc/self/status") if line.startswith("VmHWM:"))
    out["peak_mb"] = int(hwm.split()[1]) / 1024
    print(json.dumps(out))
""")


def probe(what: str, path: Path) -> tuple[dict, float]:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", PROBE, what, str(path)], capture_output=True, text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1]), time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=1_000_000)
    parser.add_argument("--joints", type=int, default=12)
    parser.add_argument("--kinds", default="mcap,ros1", help="comma-separated: mcap, sqlite3, ros1")
    args = parser.parse_args()
    print(f"{args.messages} JointState messages of {args.joints} joints at 1 kHz, /cmd_vel 50 Hz, /odom 100 Hz; "
          f"load average {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        for kind in args.kinds.split(","):
            t0 = time.perf_counter()
            path = write_bag(Path(tmp), kind, args.messages, args.joints)
            size = sum(f.stat().st_size for f in ([path] if path.is_file() else path.iterdir())) / 1e6
            print(f"\n{kind}: {size:.0f} MB written in {time.perf_counter() - t0:.0f} s (not part of the figures)")
            base, _ = probe("baseline", path)
            print(f"{'':>9} {'peak MB':>8} {'above baseline':>15} {'bytes/message':>14} {'seconds':>8}")
            print(f"{'baseline':>9} {base['peak_mb']:8.0f}")
            for what in ("energy", "walk", "all"):
                got, secs = probe(what, path)
                extra = got["peak_mb"] - base["peak_mb"]
                print(f"{what:>9} {got['peak_mb']:8.0f} {extra:15.0f} {extra * 2**20 / args.messages:14.0f} "
                      f"{secs:8.1f}   {json.dumps({k: v for k, v in got.items() if k != 'peak_mb'})}")
    print(f"\nload average {os.getloadavg()[0]:.2f}; target: peak under 300 MB for 1e6 messages")


if __name__ == "__main__":
    main()
