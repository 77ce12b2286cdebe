"""The console scripts (their signal handling comes first), what they share on the console,
and one module per command: fdi-sim, fdi-robots (with its catalog), fdi-diagnose,
fdi-campaign, fdi-init.
"""

from typing import Any


def __getattr__(name: str) -> Any:
    # fdi 0.2's module fdi.cli had names this package holds in its modules now
    from .._legacy import package_attribute

    return package_attribute(__name__, name)
