"""Old import paths of names that moved in 0.2, kept for one release with a warning.

Each old module is a file of three lines whose ``__getattr__`` is :func:`forward`: the old
``from odokit.dead_reckoning import dead_reckon`` still works and warns (DeprecationWarning)
with the new path. Nothing inside odokit imports an old path (a test checks).
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable

__all__ = ["forward"]

REMOVED_IN = "0.3"


def forward(old: str, names: dict[str, str]) -> Callable[[str], object]:
    """A module ``__getattr__`` for ``old`` that finds each moved name in its new module.

    ``names`` maps each public name of the old module to the module that now holds it, or
    to ``"module:new_name"`` where the name changed too.
    """

    def __getattr__(name: str) -> object:
        target = names.get(name)
        if target is None:
            raise AttributeError(f"module {old!r} has no attribute {name!r}")
        module, _, new = target.partition(":")
        new = new or name
        warnings.warn(
            f"`{old}.{name}` moved to `{module}.{new}`; the old path goes in odokit {REMOVED_IN}",
            DeprecationWarning,
            stacklevel=2,
        )
        return getattr(importlib.import_module(module), new)

    return __getattr__
