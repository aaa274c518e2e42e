"""Every exception odokit raises on purpose, in one hierarchy.

::

    OdokitError                      anything odokit raises deliberately
    ├── OdokitInputError (ValueError)  bad input: the message names the argument
    │   ├── DataFormatError            a file that cannot be read as documented
    │   │   └── FixesFormatError       ... a fixes CSV
    │   ├── CounterError               a counter reading no counter can give
    │   ├── ImplausibleInputError      input no wheeled robot can give: names the likely mistake
    │   ├── UndeterminedError          runs that cannot determine a model: names what to record
    │   └── OutputError                an output odokit refuses to write
    │       └── EarlierOutputKept      ... and the earlier one is kept aside
    └── SimulationError (RuntimeError) a simulation that did not complete

Every error caused by bad input is an :class:`OdokitInputError`, a :class:`ValueError`,
whose message names the argument (or the file and row), says what was expected and what
came. The command line turns it into exit status 2 and one line on stderr; a
:class:`SimulationError` into exit status 1 (``docs/errors.md``).
"""

from __future__ import annotations

__all__ = [
    "CounterError",
    "DataFormatError",
    "EarlierOutputKept",
    "FixesFormatError",
    "ImplausibleInputError",
    "OdokitError",
    "OdokitInputError",
    "OutputError",
    "SimulationError",
    "TooFewSetsError",
    "UndeterminedError",
]


class OdokitError(Exception):
    """The base of every exception odokit raises deliberately."""


class OdokitInputError(OdokitError, ValueError):
    """Bad input to an odokit function: the message names the argument and the expectation."""


class DataFormatError(OdokitInputError):
    """A data file that cannot be read as documented; the message names the file (and
    the row, counting the header as row 1)."""


class FixesFormatError(DataFormatError):
    """A fixes file that cannot be read as documented; the message names the file (and
    the row, counting the header as row 1)."""


class CounterError(OdokitInputError):
    """A reading a counter cannot give, or a jump it cannot tell from a wrap-around;
    ``index`` is the position of the offending reading."""

    def __init__(self, message: str, index: int) -> None:
        super().__init__(message)
        self.index = index


class ImplausibleInputError(OdokitInputError):
    """Input that reads well but that no wheeled robot can give (a wheel turning at 300 m/s,
    a wheel 84 m across): the message names the value, the bound and the likely mistake.
    ``index`` is the position of the offending sample (None for a robot's geometry),
    ``quantity`` what was out of bounds (``"wheel_speed"``, ``"left_diameter"``, ...),
    ``value`` its value (SI units) and ``detail`` the finding without the guess at its
    cause (for a caller that knows more)."""

    def __init__(
        self,
        message: str,
        index: int | None = None,
        quantity: str = "",
        detail: str = "",
        value: float = float("nan"),
    ) -> None:
        super().__init__(message)
        self.index = index
        self.quantity = quantity
        self.detail = detail or message
        self.value = value


class UndeterminedError(OdokitInputError):
    """Runs from which a calibration cannot determine a parameter (or the covariance on the
    motions the robot will make): the message names the parameter and the motions to
    record; ``parameters`` the names concerned; ``fatal`` when no conservative result
    (upper interval ends) can stand in for what the runs lack."""

    def __init__(
        self, message: str, parameters: tuple[str, ...] = (), *, fatal: bool = False
    ) -> None:
        super().__init__(message)
        self.parameters = parameters
        self.fatal = fatal


class TooFewSetsError(UndeterminedError):
    """Runs from too few recording sets (each determining the geometry on its own) to show
    how the systematic parameters move between days, floors and loads: a covariance from
    them would assume the calibration's conditions repeat. ``note`` says what the sets
    showed (``"1 recording set"``, ``"2 of 15 recording sets determine the geometry on
    their own; not: ..."``); always ``fatal`` (upper interval ends do not stand in for a day
    the runs never saw)."""

    def __init__(self, message: str, note: str) -> None:
        super().__init__(message, fatal=True)
        self.note = note


class OutputError(OdokitInputError):
    """An output that odokit refuses to write (the message names the path and why)."""


class EarlierOutputKept(OutputError):
    """A folder output that could not be swapped in, whose earlier version could not be
    put back either: the earlier output is kept in the staging folder the message names."""


class SimulationError(OdokitError, RuntimeError):
    """A simulation that did not complete (a worker or the executor failed)."""
