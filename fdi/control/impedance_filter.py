"""The impedance filter of Section 3: p_f = [Md s^2 + Bd s + Kd]^-1 f, the position
adjustment a measured force asks for, discretised exactly."""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

__all__ = ["ImpedanceFilter"]


class ImpedanceFilter:
    """p_f = [Md s^2 + Bd s + Kd]^-1 f, kept as its own state z = (p_f, dp_f).

    The state is advanced by the exact zero-order-hold discretisation of the linear filter,
    so dp_f and ddp_f come from the state, never from differentiating a signal.
    """

    def __init__(self, Md: np.ndarray, Bd: np.ndarray, Kd: np.ndarray, dt: float) -> None:
        m = Md.shape[0]
        self.m = m
        self.dt = dt  # period [s]
        self.Md_inv = np.linalg.inv(Md)
        A = np.zeros((2 * m, 2 * m))  # continuous state matrix of (p_f, dp_f)
        A[:m, m:] = np.eye(m)
        A[m:, :m] = -self.Md_inv @ np.asarray(Kd, float)
        A[m:, m:] = -self.Md_inv @ np.asarray(Bd, float)
        self.A_acc = A[m:, :].copy()  # (m, 2m): ddp_f = A_acc z + Md^-1 f
        block = np.zeros((3 * m, 3 * m))
        block[: 2 * m, : 2 * m] = A
        block[m : 2 * m, 2 * m :] = self.Md_inv
        e = expm(block * dt)
        self.Ad = e[: 2 * m, : 2 * m].copy()  # (2m, 2m)
        self.Bz = e[: 2 * m, 2 * m :].copy()  # (2m, m)
        self.z = np.zeros(2 * m)  # (p_f, dp_f)

    def reset(self) -> None:
        self.z = np.zeros(2 * self.m)

    @property
    def p(self) -> np.ndarray:
        return self.z[: self.m]

    @property
    def dp(self) -> np.ndarray:
        return self.z[self.m :]

    def ddp(self, f: np.ndarray) -> np.ndarray:
        """ddp_f = Md^-1 (f - Bd dp_f - Kd p_f) for the input f (m,) [N] applied now."""
        return self.A_acc @ self.z + self.Md_inv @ f

    def step(self, f: np.ndarray) -> None:
        """Advance one period with f held (a new array: earlier views stay valid)."""
        self.z = self.Ad @ self.z + self.Bz @ f
