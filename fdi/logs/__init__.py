"""Real data: a log's columns on the arm's joints, CSV and Parquet files, ROS 2 bags, and a
log replayed through the observers.
"""

from typing import Any


def __getattr__(name: str) -> Any:
    # fdi 0.2's module fdi.logs had names this package holds in its modules now
    from .._legacy import package_attribute

    return package_attribute(__name__, name)
