"""Shared fixtures: paths and the arms the identity tests run on (built once per session)."""

from __future__ import annotations

import signal
from pathlib import Path

import numpy as np
import pytest

import fdi

# a suite started in the background by a shell (``cmd &``, nohup, some CI runners) inherits
# SIGINT ignored, and so does every command it starts; the tests of Ctrl-C need it heard
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
URDF = ROOT / "robots" / "reyes_kelly.urdf"


@pytest.fixture(scope="session")
def reyes_kelly() -> fdi.Robot:
    return fdi.load_robot(CONFIGS / "reyes_kelly.yaml")


# name -> how to build it; Panda with its fingers locked, Kinova with nq != nv
ARMS = {
    "reyes_kelly": lambda: fdi.load_robot(CONFIGS / "reyes_kelly.yaml"),
    "panda": lambda: fdi.load_robot(
        "panda",
        ee_frame="panda_hand_tcp",
        locked_joints=["panda_finger_joint1", "panda_finger_joint2"],
    ),
    "ur5": lambda: fdi.load_robot("ur5", task="xyz"),
    "kinova": lambda: fdi.load_robot("kinova", task="xyz"),
}


@pytest.fixture(scope="session", params=sorted(ARMS))
def arm(request: pytest.FixtureRequest) -> fdi.Robot:
    return ARMS[request.param]()


def random_states(robot: fdi.Robot, count: int, seed: int) -> list[tuple[np.ndarray, ...]]:
    """(q, v, a) triples drawn with a fixed seed, 0.1 rad inside the joint limits."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        q = robot.random_configuration(rng, margin=0.1)
        out.append((q, rng.uniform(-2.0, 2.0, robot.nv), rng.uniform(-5.0, 5.0, robot.nv)))
    return out


def tangent_basis(robot: fdi.Robot) -> np.ndarray:
    """The unit tangent directions (nv, nv), one row per joint velocity coordinate."""
    return np.eye(robot.nv)


def assert_close(
    actual: object, desired: object, *, rtol: float, atol: float, err_msg: str = ""
) -> None:
    """|actual - desired| <= atol + rtol |desired| elementwise, both tolerances given: the
    one comparison of the suite (numpy's own default rtol of 1e-7 is never implied)."""
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=atol, err_msg=err_msg)
