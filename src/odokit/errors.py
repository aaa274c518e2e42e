"""Exceptions raised by odokit.

Every error caused by bad input is a :class:`OdokitInputError`, a subclass of
:class:`ValueError`, whose message names the argument, says what was expected
and what came.
"""

from __future__ import annotations

__all__ = ["OdokitInputError"]


class OdokitInputError(ValueError):
    """Bad input to an odokit function: the message names the argument and the expectation."""
