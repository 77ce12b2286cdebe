"""The compiled engine: a whole closed-loop run (model terms, observers, force and fault,
controller, RK4 plant, metrics and recording) in one compiled loop, which releases the GIL
(``fdi.sim.batch`` runs many on Python threads).

A run is a ``fdi.sim.run.Run`` of plain arrays that the loop advances in place, a chunk of
samples at a time (``advance``), so the caller can stop between chunks (Ctrl-C) and keep what is
done. Python hands the loop the run by the address of its value (``advance_at``,
``fdi.core.record_address``): an entry that unboxed the run's 342 members cost a sixth of
the first compile. Runs in a batch share nothing writable and the arithmetic does not
depend on the batch or the thread count, so a run inside a batch is bit for bit the run
alone.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial
from typing import Any

import numba

from ..core.jit import COMPILE_ESTIMATE, entry_point, kernel, subkernel
from ..core.record_address import Packed, pack, record_at
from ..model.rigid_body import difference, terms
from ..world.plant import plant_step
from .loop import control_step, sample_time
from .run import NON_FINITE, SINGULAR_MASS, Run

__all__ = ["advance", "advance_at", "advance_packed", "packed_entry"]


def advance(R: Run, k_end: int) -> None:
    """Run samples R.status[0] .. k_end - 1 of R, in place (``advance_run``)."""
    advance_packed(pack(R), k_end)


def advance_packed(packed: Packed, k_end: int) -> None:
    """``advance`` for a run packed once (``fdi.core.record_address.pack``, about 1 ms for
    the paper's run), for a caller that advances it many times."""
    if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]  # the kernels in Python
        advance_run(packed.record, k_end)
    else:
        advance_at(packed.address, k_end, packed.type)


def packed_entry(packed: Packed) -> Callable[[int], None]:
    """``advance_packed`` bound to ``packed``, through the loop's entry point, which skips
    numba's dispatch: for a caller that advances a run one sample at a time."""
    if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]
        return partial(advance_packed, packed)
    entry = entry_point(advance_at, packed.address, 0, packed.type, estimate=COMPILE_ESTIMATE)

    def advance_to(k_end: int) -> None:
        entry(packed.address, k_end, packed.type)

    return advance_to


@kernel
def advance_at(address: int, k_end: int, run_type: Any) -> None:
    """``advance_run`` for the run whose value is at ``address``, which only ``pack``
    gives: any other address is read as a run."""
    advance_run(record_at(address, run_type), k_end)  # type: ignore[call-arg]  # numba's


@subkernel
def advance_run(R: Run, k_end: int) -> None:
    """Run samples status[0] .. k_end - 1 (or until the run fails or ends).

    Each sample is taken at the plant's state R.q, R.v: the measured velocity, the model
    terms at the measured state, and the control step (the torque for the coming period
    left in R.state.ctrl.tau); a singular mass matrix ends the run there. Then the plant
    moves over the period; but a run whose plant is outside (P.sensed, the MuJoCo engine)
    stops after one sample, for its caller to step the plant and call again.
    """
    # One function, not a loop over a ``sample`` kernel: a kernel's arguments are passed
    # leaf by leaf, so a call that passes the whole run is as large to compile as the
    # kernel itself (docs/engine.md, "The first compile")
    P = R.params
    dt, steps = P.dt, P.steps
    q, v, vm = R.q, R.v, R.v_meas
    n = v.shape[0]
    noisy_v = R.velocity_noise.shape[0] > 0
    k = int(R.status[0])
    while k < k_end and k < steps:
        t = sample_time(P, k)
        for i in range(n):
            vm[i] = v[i] + (P.velocity_noise_std[i] * R.velocity_noise[k, i] if noisy_v else 0.0)
        # g and C^T v only for the momentum observer, which reads them
        if not terms(R.rb, R.work, q, vm, R.terms, P.momentum.enabled):
            R.status[1], R.status[2] = SINGULAR_MASS, t
            break
        if k > 0:
            difference(R.rb, R.q_prev, q, R.dq)
        if P.ctrl.redundant:
            difference(R.rb, q, R.posture, R.dq_posture)
        control_step(
            P,
            R.state,
            R.terms,
            k,
            q,
            v,
            vm,
            R.dq,
            R.dq_posture,
            R.force_noise,
            R.fault_noise,
            R.rec,
        )
        k += 1
        if k == steps:
            break
        for i in range(q.shape[0]):
            R.q_prev[i] = q[i]
        if P.sensed:
            break
        tau = R.state.ctrl.tau
        ok = plant_step(
            R.rb_plant,
            R.work_plant,
            R.terms_plant,
            R.plant,
            R.plant_work,
            P.force_code,
            P.force_p,
            P.force_state,
            t,
            q,
            v,
            tau,
            dt,
        )
        finite = True
        for i in range(q.shape[0]):
            finite &= math.isfinite(q[i])
        for i in range(n):
            finite &= math.isfinite(v[i])
        if not (ok and finite):
            big = 0.0
            for i in range(n):
                big = max(big, abs(tau[i]))
            R.status[1], R.status[2], R.status[3] = NON_FINITE, t + dt, big
            break
    R.status[0] = k
