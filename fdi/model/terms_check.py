"""A caller's model terms, checked before a compiled step reads them.

``ImpedanceController.update``, ``FaultObserver.update`` and ``ContactObserver.update``
take the caller's ``Terms`` (``robot.terms(q, v)``, or a ``Diagnoser``'s) so that a loop
computes them once. The compiled steps read them through entry points that unbox without
checking types (``fdi.core.jit.entry_point``), and without bounds checks: a record of
another kind, an array of another dtype, layout or size would be read as if it were right,
and a torque computed from it. So each object checks the terms it is given once per
``Terms`` object (a loop that passes the same buffers every period pays one identity test).
"""

from __future__ import annotations

import numpy as np

from ..core.errors import FdiError
from .rigid_body import new_terms
from .spatial import Terms

__all__ = ["TermsCheck"]


class TermsCheck:
    """Checks ``Terms`` for an arm of nv velocities and m task axes; joints: the rows of
    ``Jj`` the reader needs (the links' Jacobians of the contact diagnosis), None when it
    does not read them. who: the caller named in errors."""

    def __init__(self, nv: int, m: int, joints: int | None, who: str) -> None:
        # the shapes of the record the compiled steps fill themselves (rigid_body.new_terms)
        like = new_terms(nv, m, 0 if joints is None else joints)
        self._shapes = {name: a.shape for name, a in zip(Terms._fields, like, strict=True)}
        self._joints, self._who = joints, who
        self._last: Terms | None = None

    def __call__(self, terms: object) -> Terms:
        """terms, once checked: fdi's ``Terms`` of writable, C-contiguous float64 arrays of
        this arm's shapes (``Jj``'s rows only when they are read); an FdiError otherwise."""
        if terms is self._last and self._last is not None:
            return self._last
        if not isinstance(terms, Terms):
            raise FdiError(
                f"{self._who}: terms is a {type(terms).__name__}, expected fdi's Terms "
                "(robot.terms(q, v), or a Diagnoser's terms)"
            )
        for name, a in zip(Terms._fields, terms, strict=True):
            shape = self._shapes[name]
            if not isinstance(a, np.ndarray) or a.dtype != np.float64 or a.ndim != len(shape):
                got = (
                    f"a {a.dtype} array of shape {a.shape}"
                    if isinstance(a, np.ndarray)
                    else f"a {type(a).__name__}"
                )
                raise FdiError(
                    f"{self._who}: terms.{name} is {got}, expected a float64 array of shape {shape}"
                )
            if name == "Jj" and self._joints is None:
                shape = (a.shape[0], *shape[1:])
            if a.shape != shape:
                raise FdiError(
                    f"{self._who}: terms.{name} has shape {a.shape}, expected {shape}"
                    + (" (robot.terms(q, v, joints=True))" if name == "Jj" else "")
                )
            if not (a.flags.c_contiguous and a.flags.writeable):
                raise FdiError(
                    f"{self._who}: terms.{name} is a read-only or strided view, expected a "
                    "writable C-contiguous array (np.ascontiguousarray(x).copy())"
                )
        self._last = terms
        return terms
