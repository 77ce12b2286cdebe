"""The observer interface, and the PI fault observer behind it for a streaming loop.

``Observer`` is what the simulator, a replay of logged data and a real 1 kHz control loop
call: ``update(t, q, v, tau, f)`` once per sample, with the caller's own timestamp.
``FaultObserver`` is the paper's PI observer (Section 4.2) behind that interface; its maths
is the one compiled step ``fdi.observer_kernel.observer_step``, the same the simulation
engines run.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Sequence
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from . import rigid_body
from ._jit import as_array
from .errors import FdiError
from .observer_kernel import observer_step
from .observer_state import (
    ADAPTING,
    ALARM,
    DEAD_ZONE,
    DET_TIME,
    OVER,
    RESIDUAL,
    THRESHOLD,
    new_observer_state,
    observer_params,
    reset_observer_state,
)
from .records import ObserverConfig
from .robot import Robot, Terms

__all__ = ["Estimate", "FaultObserver", "Observer"]


class Estimate(NamedTuple):
    """An observer's outputs at one sample.

    t [s]; residual: ||e_x||; threshold: the detection threshold; dead_zone: epsilon(t) of
    Eq. (18); alarm: latched; detection_time [s] or None; isolated (m,) bool: task axes
    marked faulty; w (m,) [N]: the fault estimate; adapting: w moved this sample; valid:
    False when the sample was not finite and was skipped (the state is untouched).
    """

    t: float
    residual: float
    threshold: float
    dead_zone: float
    alarm: bool
    detection_time: float | None
    isolated: np.ndarray  # (m,) bool
    w: np.ndarray  # (m,) [N]
    adapting: bool
    valid: bool = True


@runtime_checkable
class Observer(Protocol):
    """A fault observer of a manipulator with a wrist force sensor, fed one sample at a time.

    n joints (velocity coordinates), m task axes. ``update`` takes, at time t [s], the state
    measured now (q (nq,), v (n,)), the torque applied over the period that just ended
    (tau (n,) [N m], None on the first sample) and the force reading now (f (m,) [N]).
    """

    n: int
    m: int

    def update(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray | None,
        f: np.ndarray,
        terms: Terms | None = None,
    ) -> Estimate: ...

    def reset(self) -> None: ...

    def acknowledge(self) -> None: ...


class FaultObserver:
    """The PI observer (Eqs. 13, 16-18): detection, isolation and identification of an
    additive force-sensor fault. Build it from a robot and an observer config (or from a
    config file with ``from_config``): nothing about simulation is needed.

    One instance keeps one model-evaluation buffer: use one per thread.
    """

    def __init__(self, robot: Robot, cfg: ObserverConfig) -> None:
        n, m = robot.nv, robot.m
        if cfg.Lambda.shape != (2 * n,) or cfg.Gamma.shape != (m, m):
            raise FdiError(
                f"observer gains: Lambda {cfg.Lambda.shape} and Gamma {cfg.Gamma.shape} do not "
                f"fit n={n}, m={m}; expected ({2 * n},) and ({m}, {m})"
            )
        self.robot, self.cfg = robot, cfg
        self.n, self.m = n, m
        self.params = observer_params(cfg, n, m, robot.damping)
        self.state = new_observer_state(n, m)
        self._rb = robot.compiled
        if self._rb is not None:
            self._work = rigid_body.new_work(self._rb)
            self._terms = rigid_body.new_terms(n, m)
        self._dq = np.zeros(n)
        self._zero_tau = np.zeros(n)
        self._q_prev: np.ndarray | None = None
        self._t_prev: float | None = None

    @classmethod
    def from_config(
        cls, path: str | os.PathLike[str], overrides: Sequence[str] = ()
    ) -> FaultObserver:
        """From a config's ``robot`` and ``observer`` sections (``load_observer_config``)."""
        from .config import load_observer_config  # YAML only when a file is read

        robot, cfg = load_observer_config(path, overrides)
        return cls(robot, cfg)

    # -- state --------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget everything: the next update restarts with xhat = x and w = 0."""
        reset_observer_state(self.state)
        self._q_prev = None
        self._t_prev = None

    def acknowledge(self) -> None:
        """Clear the alarm and the isolation flags, keeping the estimate w: the detector
        re-arms, and a fault still present is detected again."""
        s = self.state.scal
        s[ALARM], s[OVER], s[DET_TIME] = 0.0, 0.0, math.nan
        self.state.isolated[:] = 0.0

    def copy(self) -> FaultObserver:
        """An independent observer in the same state (it shares only robot and config)."""
        new = copy.copy(self)
        new.state = type(self.state)(*(a.copy() for a in self.state))
        if self._rb is not None:
            new._work = rigid_body.new_work(self._rb)
            new._terms = rigid_body.new_terms(self.n, self.m)
        new._dq = np.zeros(self.n)
        new._q_prev = None if self._q_prev is None else self._q_prev.copy()
        return new

    @property
    def w(self) -> np.ndarray:
        """The fault estimate (m,) [N] (a copy)."""
        return self.state.w.copy()

    @property
    def alarm(self) -> bool:
        return bool(self.state.scal[ALARM])

    @property
    def detection_time(self) -> float | None:
        d = float(self.state.scal[DET_TIME])
        return None if math.isnan(d) else d

    # -- the step -----------------------------------------------------------------------------
    def _input(self, name: str, x: object, size: int) -> np.ndarray:
        a = np.asarray(x, dtype=float)
        if a.shape != (size,):
            raise FdiError(f"update: {name} has shape {a.shape}, expected ({size},)")
        return as_array(a)

    def update(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray | None,
        f: np.ndarray,
        terms: Terms | None = None,
    ) -> Estimate:
        """Take the sample at time t [s]: the state measured now, the torque that acted over
        the period that just ended (None on the first sample) and the force reading now.

        terms: ``robot.terms(q, v)`` if the caller already has it (a controller does). A
        sample with a non-finite value is skipped and returned with ``valid=False``.
        """
        t = float(t)
        qa = self._input("q", q, self.robot.nq)
        va = self._input("v", v, self.n)
        fa = self._input("f", f, self.m)
        ta = None if tau is None else self._input("tau", tau, self.n)
        if not math.isfinite(t):
            raise FdiError(f"update: t = {t}, expected a finite time [s]")
        if self._t_prev is not None and not t > self._t_prev:
            raise FdiError(
                f"update: t = {t!r} s is not after the previous sample's {self._t_prev!r} s; "
                "timestamps must increase"
            )
        finite = all(np.all(np.isfinite(a)) for a in (qa, va, fa)) and (
            ta is None or bool(np.all(np.isfinite(ta)))
        )
        if not finite:
            return self._estimate(t, valid=False)
        have_input = self._q_prev is not None and ta is not None
        dt = t - self._t_prev if self._t_prev is not None else 0.0
        if terms is None:
            terms = self._model(qa, va)
        if have_input:
            if self._rb is not None:
                rigid_body.difference(self._rb, self._q_prev, qa, self._dq)
            else:
                self._dq[:] = self.robot.difference(self._q_prev, qa)
        observer_step(
            self.params,
            self.state,
            terms,
            t,
            dt,
            self._dq,
            va,
            self._zero_tau if ta is None else ta,
            fa,
            have_input,
        )
        self._q_prev = qa.copy()
        self._t_prev = t
        return self._estimate(t)

    def _model(self, q: np.ndarray, v: np.ndarray) -> Terms:
        if self._rb is None:
            return self.robot.terms(q, v)
        if not rigid_body.terms(self._rb, self._work, q, v, self._terms, False):
            raise FdiError("update: the mass matrix is not positive definite at this state")
        return self._terms

    def _estimate(self, t: float, valid: bool = True) -> Estimate:
        s = self.state
        return Estimate(
            t,
            float(s.out[RESIDUAL]),
            float(s.out[THRESHOLD]),
            float(s.out[DEAD_ZONE]),
            self.alarm,
            self.detection_time,
            s.isolated > 0,
            s.w.copy(),
            bool(s.out[ADAPTING]) and valid,
            valid,
        )
