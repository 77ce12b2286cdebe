"""The YAML binding, above every domain package: an experiment config, an observer-only
config for a real arm, and the generator of a config for a new arm (fdi-init).
"""

from typing import Any


def __getattr__(name: str) -> Any:
    # fdi 0.2's module fdi.config had names this package holds in its modules now
    from .._legacy import package_attribute

    return package_attribute(__name__, name)
