"""Campaigns on dask.distributed: the spec and its draws, one task on its worker, the
Parquet store and resume, the report with confidence intervals, and its figures. Only
this package imports dask and pyarrow for campaigns, and only when used.
"""

from __future__ import annotations

import sys
import types
from typing import Any


class _Package(types.ModuleType):
    """``fdi.campaign(...)`` stays the function once this package is imported: importing
    ``fdi.campaign.spec`` binds the package, not ``fdi.campaign.runner.campaign``, to the
    name ``campaign`` on ``fdi``."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        from .runner import campaign

        return campaign(*args, **kwargs)


sys.modules[__name__].__class__ = _Package
