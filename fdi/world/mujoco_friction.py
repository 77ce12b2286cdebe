"""fdi's Coulomb law on MuJoCo (``plant.coulomb.law: tanh``): the tanh friction of fdi's own
plant, ``fdi.world.plant.friction_torque``, as a passive force of MuJoCo's.

MuJoCo's own dry friction is the joint's ``frictionloss``, a constraint its solver holds
(stiction, one magnitude a joint): another law than fdi's, so the two plants cannot agree
where friction matters. To compare the plants on the same physics, this adds fdi's law to
``qfrc_passive`` through MuJoCo's ``mjcb_passive`` callback, which MuJoCo calls in every
evaluation of the dynamics: each RK4 stage sees the friction of its own velocity, as in
fdi's plant. The law's arithmetic is fdi's kernel, called through its entry point
(about 1.5 us a call, docs/model.md).

``mjcb_passive`` is one pointer for the whole process, not per model. So it is installed
only while a plant steps (``acting``) and then dispatches by MjData: another MjData stepped
meanwhile (a caller's own MuJoCo, in another thread) gets the callback that was installed
before, if that is a Python callable, and it is put back when the last acting plant
leaves. A caller who sets ``mjcb_passive`` while a plant of this law runs replaces it.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from ..core.jit import as_array, entry_point, kernel
from .plant import PlantParams, friction_torque

__all__ = ["PassiveFriction", "coulomb_passive"]


@kernel
def coulomb_passive(
    P: PlantParams,
    dof: np.ndarray,
    qvel: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    qfrc_passive: np.ndarray,
) -> None:
    """qfrc_passive[dof] -= the friction torque of P at v = qvel[dof]; v, tau (n,) scratch.
    P's damping is MuJoCo's joints' own, so the caller gives P zero damping."""
    n = dof.shape[0]
    for i in range(n):
        v[i] = qvel[dof[i]]
    friction_torque(P, v, tau)
    for i in range(n):
        qfrc_passive[dof[i]] -= tau[i]


_lock = threading.Lock()
_acting: dict[int, Callable[[], None]] = {}  # id(MjData) -> its friction, while stepping
_before: list[Any] = []  # the callback installed before the first acting plant


def _dispatch(model: Any, data: Any) -> None:
    own = _acting.get(id(data))
    if own is not None:
        own()
    elif _before and callable(_before[0]):
        _before[0](model, data)


class PassiveFriction:
    """fdi's Coulomb friction of ``params`` on the MjData ``data``, whose Pinocchio
    velocity v[k] is qvel[dof[k]] (``fdi.world.mujoco_model.JointMap``)."""

    def __init__(self, mj: Any, data: Any, params: PlantParams, dof: np.ndarray) -> None:
        n = int(dof.shape[0])
        self._mj, self._data = mj, data
        self._P = params._replace(damping=as_array(np.zeros(n)))
        self._dof = as_array(dof, np.int64)
        self._args = (self._P, self._dof, data.qvel, np.zeros(n), np.zeros(n), data.qfrc_passive)
        self._call = entry_point(coulomb_passive, *self._args)

    def _apply(self) -> None:
        self._call(*self._args)

    @property
    def installed(self) -> bool:
        """This plant's friction acts in MuJoCo's steps now."""
        return id(self._data) in _acting

    @contextmanager
    def acting(self) -> Iterator[None]:
        """While inside, MuJoCo's steps of this plant's data feel the friction; nested, the
        outer one keeps it acting."""
        mj, key = self._mj, id(self._data)
        if key in _acting:
            yield
            return
        with _lock:
            if not _acting:
                _before[:] = [mj.get_mjcb_passive()]
                mj.set_mjcb_passive(_dispatch)
            _acting[key] = self._apply
        try:
            yield
        finally:
            with _lock:
                del _acting[key]
                if not _acting:
                    mj.set_mjcb_passive(_before.pop() if _before else None)
