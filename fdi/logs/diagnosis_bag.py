"""A diagnosis as ROS 2 messages, for the field's viewers: ``fdi-diagnose`` writes its
series as a rosbag2 bag in MCAP (``diagnosis_bag/``), stamped with the log's own stamps,
so that Foxglove (or ``ros2 bag play``) shows the residual, the threshold, the estimate,
the alarm and the diagnosis beside the user's bag on one time axis.

Topics (docs/integrators.md, "In a viewer"):

- ``/fdi/residual``, ``/fdi/threshold`` (std_msgs/Float64): the PI observer's residual and
  detection threshold [rad, rad/s];
- ``/fdi/estimate`` (geometry_msgs/WrenchStamped): the fault estimate w on its task axes
  (force [N], moment [N m]) in world axes, the others zero; frame_id ``world``;
- ``/fdi/alarm`` (std_msgs/Bool): the alarm latched;
- ``/fdi/diagnosis`` (std_msgs/String): none, sensor_fault, contact or ambiguous;
- ``/fdi/momentum_ratio`` (std_msgs/Float64): the momentum residual over its bound.
"""

from __future__ import annotations

import os
import secrets
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import LogError
from ..model.robot import Robot
from ..observers.momentum_params import DIAGNOSES
from .rosbag import _rosbags

__all__ = ["TOPICS", "write_diagnosis_bag"]

_F64, _BOOL, _STR = "std_msgs/msg/Float64", "std_msgs/msg/Bool", "std_msgs/msg/String"
_WRENCH = "geometry_msgs/msg/WrenchStamped"
TOPICS = {
    "/fdi/residual": _F64,
    "/fdi/threshold": _F64,
    "/fdi/estimate": _WRENCH,
    "/fdi/alarm": _BOOL,
    "/fdi/diagnosis": _STR,
    "/fdi/momentum_ratio": _F64,
}


def write_diagnosis_bag(
    path: str | Path, robot: Robot, series: dict[str, np.ndarray], stamps: np.ndarray
) -> Path:
    """Write ``series`` (``fdi.logs.diagnosis.DIAGNOSIS_SERIES``) as a bag in MCAP at the
    new folder ``path``, one message per topic per sample, at stamps (N,) [s] (the log's
    own, whatever clock the diagnosis ran on); atomically, as ``write_bag``."""
    _rosbags()
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    p = Path(path)
    if p.exists():
        raise LogError(f"{p}: exists; a bag is written into a new folder")
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    private = p.parent / f".{p.name}.{secrets.token_hex(6)}"
    tmp = private / p.name
    private.mkdir(parents=True)
    rows = list(robot.rows)
    try:
        with Writer(tmp, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            conn = {n: writer.add_connection(n, kind, typestore=ts) for n, kind in TOPICS.items()}
            vec, wrench = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Wrench"]

            def put(name: str, ns: int, msg: Any) -> None:
                writer.write(conn[name], ns, ts.serialize_cdr(msg, TOPICS[name]))

            for k, t in enumerate(np.asarray(stamps, dtype=float).tolist()):
                ns = round(t * 1e9)
                header = T["std_msgs/msg/Header"](
                    stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                    frame_id="world",
                )
                six = np.zeros(6)
                six[rows] = series["w"][k]
                put("/fdi/residual", ns, T[_F64](data=float(series["residual"][k])))
                put("/fdi/threshold", ns, T[_F64](data=float(series["threshold"][k])))
                put("/fdi/estimate", ns, T[_WRENCH](
                    header=header,
                    wrench=wrench(force=vec(x=six[0], y=six[1], z=six[2]),
                                  torque=vec(x=six[3], y=six[4], z=six[5])),
                ))  # fmt: skip
                put("/fdi/alarm", ns, T[_BOOL](data=bool(series["alarm"][k])))
                code = int(series["diagnosis"][k])
                put("/fdi/diagnosis", ns, T[_STR](data=DIAGNOSES[code]))
                put("/fdi/momentum_ratio", ns, T[_F64](data=float(series["momentum_ratio"][k])))
        os.replace(tmp, p)
    finally:
        shutil.rmtree(private, ignore_errors=True)
    return p
