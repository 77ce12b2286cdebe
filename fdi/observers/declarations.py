"""The declarations checked against the data, sample by sample: is the person's force rate,
the F/T sensor's noise and the velocity noise each within what the config declares?

Every threshold of the observers is built from these declarations; when the data break one
the thresholds are not bounds any more, and the run should say so (docs/contact.md,
"Declarations"). Observed, per sample k and axis (or joint):

- **force rate**: (|f_k - f_{k-1}| - 2 f_bar) / h, the reading's change less what its
  noise can make of it. A change beyond (rho h + 2 f_bar) (1 + margin) is a *jump*: a force
  faster than declared, or a fault of the reading itself (``fdi.observers.momentum_kernel``
  tells the two apart, and a jump that proves to be a sensor fault's onset is not counted
  against the declaration).
- **F/T noise**: |f_k - 3 f_{k-1} + 3 f_{k-2} - f_{k-3}| / 8. The third difference of a
  smooth force is of order h^3 (3e-5 N for 5 N at 3 Hz), while noise of amplitude s makes
  it up to 8 s: so the largest value is a lower bound on the noise's amplitude.
- **velocity noise**: (|v_k - 2 v_{k-1} + v_{k-2}| - h |a_k - a_{k-1}| (1 + mass gain)) / 4
  per joint, the measured velocity's second difference less what the model acceleration's
  change (a, with its mass error) explains, on samples where the joint moves faster than
  ``NEAR_REST`` (slower, friction switches sign and changes the acceleration by more than
  the model knows).

Both noise checks are about the quiet data: a jump of the reading, a contact, the onset of
a fault change the force or the acceleration by more than the model knows, and the
observer sees the cause only some samples later. So the samples are taken in blocks of
``block`` samples, and a block counts only when neither it nor the next one holds an
event (a jump, an observer's residual over its bound).

Each is reported as the largest value observed against the declared one, with the number
of samples where the declaration did not hold and the first of them.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..core.jit import kernel, subkernel

__all__ = [
    "DEFAULT_MARGIN",
    "NEAR_REST",
    "DeclarationParams",
    "DeclarationState",
    "committed_count",
    "count_jump",
    "declaration_params",
    "declaration_report",
    "declaration_step",
    "declare_alone",
    "exceeded_count",
    "exceeded_message",
    "excuse_jump",
    "new_declaration_state",
    "new_warnings",
]

NEAR_REST = 0.05  # [rad/s] below this a joint's friction switches: no velocity-noise check
FLOOR = 1.0e-6  # [N] what the data may exceed a declared F/T noise by (rounding)
# [rad/s] the velocity-noise check's resolution at 1 kHz: what the model acceleration's
# change leaves of a noiseless velocity's second difference (measured: up to 8.5e-5 on
# Panda in 0.5 Hz sine motion with 60 N steps, 1e-5 on the paper's arm after an impact)
VELOCITY_RESOLUTION = 1.0e-4
DEFAULT_MARGIN = 0.1  # the checks' margin where the observer has none of its own

# scalars of DeclarationState.scal: the committed counts and first times, then the two
# blocks' (the one going on, the one before it)
(SEEN, RATE_N, RATE_T, NOISE_N, NOISE_T, VEL_N, VEL_T, PENDING, AGE,
 CUR_EVENT, CUR_NOISE_N, CUR_NOISE_T, CUR_VEL_N, CUR_VEL_T,
 PREV_EVENT, PREV_NOISE_N, PREV_NOISE_T, PREV_VEL_N, PREV_VEL_T, H_PREV) = range(20)  # fmt: skip
N_SCAL = 20
UNEVEN = 0.01  # a period this much off the last one restarts the differences of the noises
BLOCK = 50  # samples of a block where the observer does not say (50 ms at 1 kHz)


class DeclarationParams(NamedTuple):
    """What is declared (the observer's ``Uncertainty``) and the margin of the checks."""

    force_rate: np.ndarray  # (m,) [N/s]
    force_noise: np.ndarray  # (m,) [N] amplitude
    velocity_noise: np.ndarray  # (n,) [rad/s] amplitude
    mass_gain: float  # mass_error / (1 - mass_error)
    margin: float
    block: int  # samples


class DeclarationState(NamedTuple):
    """The last readings and velocities, and what was observed."""

    f1: np.ndarray  # (m,) the readings of the last three samples
    f2: np.ndarray
    f3: np.ndarray
    v1: np.ndarray  # (n,) the velocities of the last two samples
    v2: np.ndarray
    a1: np.ndarray  # (n,) the model acceleration of the last sample
    rate_max: np.ndarray  # (m,) [N/s] observed (jumps once they proved no fault's onset)
    jump_rate: np.ndarray  # (m,) [N/s] the last jump's, until it is judged
    noise_max: np.ndarray  # (m,) [N]
    velocity_max: np.ndarray  # (n,) [rad/s]
    noise_cur: np.ndarray  # (m,) the largest of the block going on
    noise_prev: np.ndarray  # (m,) of the block before it
    velocity_cur: np.ndarray  # (n,)
    velocity_prev: np.ndarray  # (n,)
    scal: np.ndarray  # (N_SCAL,)


def declaration_params(
    force_rate: np.ndarray,
    force_noise: np.ndarray,
    velocity_noise: np.ndarray,
    mass_error: float,
    margin: float,
    block: int = BLOCK,
) -> DeclarationParams:
    return DeclarationParams(
        np.array(force_rate, dtype=float),
        np.array(force_noise, dtype=float),
        np.array(velocity_noise, dtype=float),
        float(mass_error) / (1.0 - float(mass_error)),
        float(margin),
        max(1, int(block)),
    )


def new_declaration_state(n: int, m: int) -> DeclarationState:
    z = np.zeros
    scal = z(N_SCAL)
    scal[RATE_T] = scal[NOISE_T] = scal[VEL_T] = math.nan
    scal[CUR_NOISE_T] = scal[CUR_VEL_T] = scal[PREV_NOISE_T] = scal[PREV_VEL_T] = math.nan
    return DeclarationState(
        z(m), z(m), z(m), z(n), z(n), z(n), z(m), z(m), z(m), z(n), z(m), z(m), z(n), z(n), scal
    )  # fmt: skip


@subkernel
def declaration_step(
    P: DeclarationParams,
    S: DeclarationState,
    t: float,
    h: float,
    f: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    event: bool,
    first: bool,
) -> bool:
    """Take the sample at t [s], h [s] after the last: f (m,) the reading, v (n,) the
    measured velocity, a (n,) the model acceleration; event: an observer's residual is over
    its bound. Returns whether the reading jumped (changed faster than declared)."""
    m, n = f.shape[0], v.shape[0]
    sc = S.scal
    jump = False
    uneven = False
    if first:
        sc[SEEN] = 0.0
    elif sc[SEEN] >= 2.0 and abs(h - sc[H_PREV]) > UNEVEN * sc[H_PREV]:
        # the differences of the noise checks assume even periods: a skipped sample or a
        # late one would read a smooth force's slope as noise; the rate check goes on
        sc[SEEN], uneven = 0.0, True
    sc[H_PREV] = h
    seen = sc[SEEN]
    if (seen >= 1.0 or uneven) and h > 0.0:
        for k in range(m):
            df = abs(f[k] - S.f1[k])
            if df > (P.force_rate[k] * h + 2.0 * P.force_noise[k]) * (1.0 + P.margin) + FLOOR:
                jump = True
        if jump:
            count_jump(S)  # the jump before this one was no fault's onset
            _mark(sc, RATE_N, RATE_T, t)
            sc[PENDING] = 1.0
        for k in range(m):
            rate = max(0.0, abs(f[k] - S.f1[k]) - 2.0 * P.force_noise[k]) / h
            if jump:
                S.jump_rate[k] = rate
            else:
                S.rate_max[k] = max(S.rate_max[k], rate)
    if jump or event:
        sc[CUR_EVENT] = 1.0
    if seen >= 3.0:
        over = False
        for k in range(m):
            d3 = abs(f[k] - 3.0 * S.f1[k] + 3.0 * S.f2[k] - S.f3[k]) / 8.0
            S.noise_cur[k] = max(S.noise_cur[k], d3)
            if d3 > P.force_noise[k] * (1.0 + P.margin) + FLOOR:
                over = True
        if over:
            _mark(sc, CUR_NOISE_N, CUR_NOISE_T, t)
    if seen >= 2.0:
        over = False
        for i in range(n):
            if min(abs(v[i]), abs(S.v1[i]), abs(S.v2[i])) < NEAR_REST:
                continue
            d2 = abs(v[i] - 2.0 * S.v1[i] + S.v2[i])
            noise = max(0.0, d2 - h * abs(a[i] - S.a1[i]) * (1.0 + P.mass_gain)) / 4.0
            S.velocity_cur[i] = max(S.velocity_cur[i], noise)
            if noise > P.velocity_noise[i] * (1.0 + P.margin) + VELOCITY_RESOLUTION:
                over = True
        if over:
            _mark(sc, CUR_VEL_N, CUR_VEL_T, t)
    sc[AGE] += 1.0
    if sc[AGE] >= P.block:
        _next_block(S)
    for k in range(m):
        S.f3[k] = S.f2[k]
        S.f2[k] = S.f1[k]
        S.f1[k] = f[k]
    for i in range(n):
        S.v2[i] = S.v1[i]
        S.v1[i] = v[i]
        S.a1[i] = a[i]
    sc[SEEN] = seen + 1.0
    return jump


@subkernel
def _mark(sc: np.ndarray, count: int, first: int, t: float) -> None:
    """One more sample where a declaration did not hold, at t [s] (the first one kept)."""
    sc[count] += 1.0
    if sc[first] != sc[first]:
        sc[first] = t


@subkernel
def count_jump(S: DeclarationState) -> None:
    """The pending jump counts against the declaration: it was no sensor fault's onset (an
    observer that does not judge jumps counts each at once)."""
    if S.scal[PENDING] != 0.0:
        for k in range(S.rate_max.shape[0]):
            S.rate_max[k] = max(S.rate_max[k], S.jump_rate[k])
        S.scal[PENDING] = 0.0


@kernel
def declare_alone(
    P: DeclarationParams,
    S: DeclarationState,
    t: float,
    h: float,
    f: np.ndarray,
    v: np.ndarray,
    acc: np.ndarray,
    event: bool,
    restart: bool,
) -> float:
    """``declaration_step`` for an observer that judges no jump of the reading (the PI
    observer alone): each jump counts at once. One compiled call per sample; returns
    ``exceeded_count``."""
    declaration_step(P, S, t, h, f, v, acc, event, restart)
    count_jump(S)
    return exceeded_count(S.scal)


def committed_count(sc: np.ndarray) -> float:
    """The samples committed against the declarations so far (a jump waiting for its
    verdict not yet), from a ``DeclarationState.scal``: a caller warns (``new_warnings``)
    only when it changed, not on every sample. Python calls this function itself, so a
    live loop never waits for its compile; kernels call ``exceeded_count``."""
    return float(sc[RATE_N] - sc[PENDING] + sc[NOISE_N] + sc[VEL_N])


exceeded_count = kernel(committed_count)


@subkernel
def _next_block(S: DeclarationState) -> None:
    """The block before the one that ended counts if neither held an event; the one that
    ended becomes the one before."""
    sc = S.scal
    if sc[PREV_EVENT] == 0.0 and sc[CUR_EVENT] == 0.0:
        _commit(S, S.noise_prev, S.velocity_prev, PREV_NOISE_N, PREV_NOISE_T, PREV_VEL_N)
    for k in range(S.noise_cur.shape[0]):
        S.noise_prev[k] = S.noise_cur[k]
        S.noise_cur[k] = 0.0
    for i in range(S.velocity_cur.shape[0]):
        S.velocity_prev[i] = S.velocity_cur[i]
        S.velocity_cur[i] = 0.0
    sc[PREV_EVENT], sc[PREV_NOISE_N], sc[PREV_NOISE_T] = (
        sc[CUR_EVENT],
        sc[CUR_NOISE_N],
        sc[CUR_NOISE_T],
    )
    sc[PREV_VEL_N], sc[PREV_VEL_T] = sc[CUR_VEL_N], sc[CUR_VEL_T]
    sc[CUR_EVENT] = sc[CUR_NOISE_N] = sc[CUR_VEL_N] = sc[AGE] = 0.0
    sc[CUR_NOISE_T] = sc[CUR_VEL_T] = math.nan


@subkernel
def _commit(
    S: DeclarationState, noise: np.ndarray, velocity: np.ndarray, nn: int, nt: int, vn: int
) -> None:
    """Count a block's observations (its counts at nn, nt, vn, vn + 1 of the scalars)."""
    sc = S.scal
    for k in range(noise.shape[0]):
        S.noise_max[k] = max(S.noise_max[k], noise[k])
    for i in range(velocity.shape[0]):
        S.velocity_max[i] = max(S.velocity_max[i], velocity[i])
    if sc[nn] > 0.0:
        sc[NOISE_N] += sc[nn]
        if sc[NOISE_T] != sc[NOISE_T]:
            sc[NOISE_T] = sc[nt]
    if sc[vn] > 0.0:
        sc[VEL_N] += sc[vn]
        if sc[VEL_T] != sc[VEL_T]:
            sc[VEL_T] = sc[vn + 1]


@subkernel
def excuse_jump(S: DeclarationState) -> None:
    """The last jump proved to be a sensor fault's onset: not a force faster than declared,
    so neither counted nor reported as one."""
    sc = S.scal
    if sc[PENDING] != 0.0:
        sc[PENDING] = 0.0
        sc[RATE_N] -= 1.0
        if sc[RATE_N] <= 0.0:
            sc[RATE_T] = math.nan


def declaration_report(P: DeclarationParams, S: DeclarationState) -> dict[str, Any]:
    """What summary.json says of each declaration: declared, the largest observed, the
    samples where it did not hold and the first of them [s] (None: it always held)."""
    sc = S.scal

    def entry(declared: np.ndarray, observed: np.ndarray, n: float, t: float) -> dict:
        return {
            "declared": np.asarray(declared, dtype=float).tolist(),
            "observed": np.asarray(observed, dtype=float).tolist(),
            "exceeded_samples": int(n),
            "first_exceeded": None if n <= 0 or t != t else float(t),
        }

    rate = np.maximum(S.rate_max, S.jump_rate) if sc[PENDING] != 0.0 else S.rate_max
    noise, velocity = S.noise_max.copy(), S.velocity_max.copy()
    counts = [sc[NOISE_N], sc[NOISE_T], sc[VEL_N], sc[VEL_T]]
    # the blocks not judged yet count as they stand: the last one has no next to wait for
    blocks = (
        (S.noise_prev, S.velocity_prev, PREV_NOISE_N),
        (S.noise_cur, S.velocity_cur, CUR_NOISE_N),
    )
    for judged, (bn, bv, i) in enumerate(blocks):
        if sc[CUR_EVENT] != 0.0 or (judged == 0 and sc[PREV_EVENT] != 0.0):
            continue
        noise, velocity = np.maximum(noise, bn), np.maximum(velocity, bv)
        for c, (n_i, t_i) in enumerate(((i, i + 1), (i + 2, i + 3))):
            if sc[n_i] > 0.0:
                counts[2 * c] += sc[n_i]
                if counts[2 * c + 1] != counts[2 * c + 1]:
                    counts[2 * c + 1] = sc[t_i]
    return {
        "force_rate": entry(P.force_rate, rate, sc[RATE_N], sc[RATE_T]),
        "force_noise": entry(P.force_noise, noise, counts[0], counts[1]),
        "velocity_noise": entry(P.velocity_noise, velocity, counts[2], counts[3]),
    }


_WHAT = {  # name: (what, unit, the config key that declares it)
    "force_rate": ("force rate", "N/s", "uncertainty.force_rate"),
    "force_noise": ("F/T noise", "N", "uncertainty.force_bound"),
    "velocity_noise": ("velocity noise", "rad/s", "uncertainty.velocity_noise"),
}


def exceeded_message(name: str, entry: dict[str, Any]) -> str:
    """One line for a declaration the data broke (an entry of ``declaration_report``)."""
    what, unit, key = _WHAT[name]
    observed = np.asarray(entry["observed"], dtype=float)
    declared = np.asarray(entry["declared"], dtype=float)
    i = int(np.argmax(observed - declared))
    first = entry["first_exceeded"]
    since = f" from t = {first:.4g} s" if first is not None else ""
    return (
        f"the {what} exceeded its declaration ({key}) on {entry['exceeded_samples']} "
        f"samples{since}: observed {observed[i]:.4g} {unit}, declared {declared[i]:.4g} {unit} "
        f"({'joint' if name == 'velocity_noise' else 'axis'} {i}); the thresholds built on it "
        "are not bounds there"
    )


def new_warnings(P: DeclarationParams, S: DeclarationState, warned: set[str]) -> list[str]:
    """The one-line warnings of the declarations broken since the last call (each once:
    ``warned`` keeps the names already told)."""
    sc = S.scal
    # only what is committed warns: a block waits for the next one, a jump for its verdict
    committed = {"force_rate": sc[RATE_N] - sc[PENDING], "force_noise": sc[NOISE_N]}
    committed["velocity_noise"] = sc[VEL_N]
    if len(warned) == 3 or not any(c > 0 for c in committed.values()):
        return []
    out = []
    for name, entry in declaration_report(P, S).items():
        if committed[name] > 0 and name not in warned:
            warned.add(name)
            out.append(exceeded_message(name, entry))
    return out
