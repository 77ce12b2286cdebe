"""ROS 2 bags (rosbag2, MCAP or sqlite3 storage) in and out, with the ``rosbags`` library.

A bag holds ``sensor_msgs/msg/JointState`` (name, position, velocity, effort) and
``geometry_msgs/msg/WrenchStamped`` messages on the topics ``log.joint_states`` and
``log.wrench``. Times are the messages' header stamps (the sample times), not the bag's
receive times, which add the transport's latency. The two topics are stamped and dropped
independently: each joint-state sample takes the wrench whose stamp is nearest, if it is
within ``log.max_skew``; a sample without one gets a NaN wrench, which the observer skips
and flags. Joints are matched by name; joints the model does not have (fingers, locked
joints) are ignored.
"""

from __future__ import annotations

import logging
import os
import secrets
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import LogError
from ..model.robot import Robot
from ..model.sensor import TASK_FRAME, WRENCH
from .schema import LogConfig, LogData, from_table, joint_names, to_table

__all__ = ["read_bag", "write_bag"]

log = logging.getLogger("fdi")

_JOINT_STATE = "sensor_msgs/msg/JointState"
_WRENCH = "geometry_msgs/msg/WrenchStamped"


def _rosbags() -> None:
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise LogError(
            "ROS 2 bags need the rosbags library: pip install 'fdi-cobot[logs]'"
        ) from None


def _stamp(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def read_bag(path: Path, robot: Robot, wrench_columns: tuple[str, ...], cfg: LogConfig) -> LogData:
    """A bag (its folder, or its .mcap or .db3 file) as a log on the arm's coordinates."""
    _rosbags()
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    joints = joint_names(robot)
    js_t: list[int] = []
    js: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    wr_t: list[int] = []
    wr: list[list[float]] = []
    frames: set[str] = set()
    try:
        # rosbag2's own reader, whatever the folder is named (rosbags' AnyReader takes a
        # folder named *.bag for a ROS 1 bag file)
        typestore = get_typestore(Stores.ROS2_HUMBLE)
        with Reader(path) as reader:
            topics = {c.topic: c for c in reader.connections}
            for topic, kind in ((cfg.joint_states, _JOINT_STATE), (cfg.wrench, _WRENCH)):
                if topic not in topics:
                    raise LogError(
                        f"{path}: no topic {topic!r}; the bag has {', '.join(sorted(topics))}"
                    )
                if topics[topic].msgtype != kind:
                    raise LogError(
                        f"{path}: topic {topic!r} is {topics[topic].msgtype}, expected {kind}"
                    )
            index: dict[str, int] | None = None
            conns = [topics[cfg.joint_states], topics[cfg.wrench]]
            for conn, _, raw in reader.messages(connections=conns):
                msg: Any = typestore.deserialize_cdr(raw, conn.msgtype)
                if conn.topic == cfg.joint_states:
                    names = list(msg.name)
                    if index is None or len(names) != len(index):
                        missing = [j for j in joints if j not in names]
                        if missing:
                            raise LogError(
                                f"{path}: {cfg.joint_states} has no joint {', '.join(missing)} "
                                f"(its joints: {', '.join(names)})"
                            )
                        index = {n: i for i, n in enumerate(names)}
                    sel = [index[j] for j in joints]
                    row = []
                    for field in (msg.position, msg.velocity, msg.effort):
                        a = np.asarray(field, dtype=float)
                        row.append(a[sel] if len(a) == len(names) else np.full(len(sel), np.nan))
                    js_t.append(_stamp(msg.header))
                    js.append((row[0], row[1], row[2]))
                else:
                    f, m = msg.wrench.force, msg.wrench.torque
                    wr_t.append(_stamp(msg.header))
                    wr.append([f.x, f.y, f.z, m.x, m.y, m.z])
                    frames.add(str(msg.header.frame_id))
    except LogError:
        raise
    except Exception as exc:  # rosbags' own errors: a truncated or foreign file
        raise LogError(f"{path}: cannot read the bag: {type(exc).__name__}: {exc}") from None
    if not js_t or not wr_t:
        raise LogError(f"{path}: {len(js_t)} joint states and {len(wr_t)} wrenches, need both")
    order = np.argsort(np.asarray(js_t), kind="stable")
    t_ns = np.asarray(js_t, dtype=np.int64)[order]
    pos, vel, eff = (np.stack([js[i][k] for i in order]) for k in range(3))
    w_order = np.argsort(np.asarray(wr_t), kind="stable")
    w_ns = np.asarray(wr_t, dtype=np.int64)[w_order]
    w_all = np.asarray(wr, dtype=float)[w_order]
    # the nearest wrench of each joint-state stamp, if within max_skew
    right = np.clip(np.searchsorted(w_ns, t_ns), 0, len(w_ns) - 1)
    left = np.clip(right - 1, 0, len(w_ns) - 1)
    pick = np.where(np.abs(w_ns[left] - t_ns) <= np.abs(w_ns[right] - t_ns), left, right)
    skew = np.abs(w_ns[pick] - t_ns) / 1e9
    wrench = w_all[pick]
    wrench[skew > cfg.max_skew] = np.nan
    unmatched = int(np.sum(skew > cfg.max_skew))
    if unmatched:
        log.info(
            "%s: %d joint-state samples without a wrench within %g s", path, unmatched, cfg.max_skew
        )
    if frames:
        log.debug("%s: wrench frame_id %s", path, ", ".join(sorted(frames)))
    table: dict[str, np.ndarray] = {"t": t_ns / 1e9}  # int / float: the nearest double
    for prefix, a in (("q", pos), ("v", vel), ("tau", eff)):
        table.update({f"{prefix}_{j}": a[:, i] for i, j in enumerate(joints)})
    table.update({c: wrench[:, WRENCH.index(c)] for c in wrench_columns})
    data = from_table(table, robot, wrench_columns, cfg, str(path))
    return data._replace(frames=tuple(sorted(frames)))


def write_bag(
    path: str | Path,
    robot: Robot,
    data: LogData,
    *,
    cfg: LogConfig | None = None,
    storage: str = "mcap",
    frame_id: str = TASK_FRAME,
) -> Path:
    """Write a log as a rosbag2 bag (version 9, ``storage`` 'mcap' or 'sqlite3') at the
    folder ``path``, which must not exist: joint states and wrenches stamped with t."""
    _rosbags()
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    cfg = cfg or LogConfig()
    p = Path(path)
    if p.exists():
        raise LogError(f"{p}: exists; a bag is written into a new folder")
    ts = get_typestore(Stores.ROS2_HUMBLE)
    plugin = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}[storage]
    messages = _messages(ts, robot, data, frame_id)
    # written in a private folder beside, then renamed: a reader never sees half a bag
    # (the bag's files are named after its folder, so it keeps its name in there)
    private = p.parent / f".{p.name}.{secrets.token_hex(6)}"
    tmp = private / p.name
    private.mkdir(parents=True)
    try:
        with Writer(tmp, version=9, storage_plugin=plugin) as writer:
            c_js = writer.add_connection(cfg.joint_states, _JOINT_STATE, typestore=ts)
            c_wr = writer.add_connection(cfg.wrench, _WRENCH, typestore=ts)
            for ns, js, wrench in messages:
                writer.write(c_js, ns, ts.serialize_cdr(js, _JOINT_STATE))
                writer.write(c_wr, ns, ts.serialize_cdr(wrench, _WRENCH))
        os.replace(tmp, p)
    finally:
        shutil.rmtree(private, ignore_errors=True)
    return p


def _messages(
    ts: Any, robot: Robot, data: LogData, frame_id: str
) -> Iterator[tuple[int, Any, Any]]:
    """(stamp [ns], JointState, WrenchStamped) per sample, stamped with t."""
    T = ts.types
    table = to_table(robot, data)
    joints = joint_names(robot)
    blocks = {p: np.stack([table[f"{p}_{j}"] for j in joints], axis=1) for p in ("q", "v", "tau")}
    vec = T["geometry_msgs/msg/Vector3"]
    for k, t in enumerate(data.t.tolist()):
        ns = round(t * 1e9)
        header = T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
            frame_id=frame_id,
        )
        js = T[_JOINT_STATE](
            header=header,
            name=joints,
            position=blocks["q"][k].copy(),
            velocity=blocks["v"][k].copy(),
            effort=blocks["tau"][k].copy(),
        )
        w = dict.fromkeys(WRENCH, 0.0)
        w.update({c: float(table[c][k]) for c in data.columns})
        wrench = T[_WRENCH](
            header=header,
            wrench=T["geometry_msgs/msg/Wrench"](
                force=vec(x=w["fx"], y=w["fy"], z=w["fz"]),
                torque=vec(x=w["tx"], y=w["ty"], z=w["tz"]),
            ),
        )
        yield ns, js, wrench
