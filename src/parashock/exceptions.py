"""Named errors and warnings of parashock.

Every error parashock raises on purpose derives from :class:`ParashockError`, in two
families the command line tells apart:

- :class:`InputError`: the input (a file, a field, an argument, an option) is not what
  was expected. Exit status 2, one line on stderr that says where (file, line or
  field), what was expected and what was found.
- the others (:class:`SolverError`, :class:`FitError`): a computation failed on valid
  input. Exit status 1, one line with the reason.
"""

from __future__ import annotations

__all__ = [
    "ParashockError",
    "InputError",
    "RecordFormatError",
    "HeaderError",
    "MissingFieldError",
    "UnitError",
    "ValueRangeError",
    "TableError",
    "FileFormatError",
    "ConditionsError",
    "OptionsError",
    "GeometryDomainError",
    "FunctionTableError",
    "ExtractionError",
    "FitError",
    "SolverError",
    "OutputError",
    "ParashockWarning",
    "FitWarning",
    "DataWarning",
    "PlausibilityWarning",
]


class ParashockError(Exception):
    """Base class of every error parashock raises on purpose."""


class InputError(ParashockError):
    """An input (file, field, argument) is not what was expected.

    Parameters
    ----------
    message : str
        What was expected and what was found.
    source : str, optional
        The file (or command-line option) the input came from.
    line : int, optional
        1-based line number in ``source``.
    field : str, optional
        Header key, column or argument name.
    """

    def __init__(
        self,
        message: str,
        *,
        source: str | None = None,
        line: int | None = None,
        field: str | None = None,
    ):
        self.message = message
        self.source = None if source is None else str(source)
        self.line = line
        self.field = field
        super().__init__(self._render())

    def _render(self) -> str:
        where = []
        if self.source:
            where.append(self.source if self.line is None else f"{self.source}:{self.line}")
        elif self.line is not None:
            where.append(f"line {self.line}")
        if self.field:
            where.append(f"field '{self.field}'")
        prefix = ", ".join(where)
        return f"{prefix}: {self.message}" if prefix else self.message

    def located(self, source: str) -> InputError:
        """Return the same error with ``source`` filled in when it was unknown."""
        if self.source is None:
            self.source = str(source)
            self.args = (self._render(),)
        return self


class RecordFormatError(InputError):
    """A record or test-matrix file does not follow the record format."""


class HeaderError(RecordFormatError):
    """The ``# key: value`` header is missing or malformed."""


class MissingFieldError(RecordFormatError):
    """A required header key or column is absent."""


class UnitError(RecordFormatError):
    """A quantity has no unit, an unknown unit, or a unit of the wrong dimension."""


class ValueRangeError(InputError):
    """A value is outside its physical range (e.g. a diameter that is not positive)."""


class TableError(RecordFormatError):
    """The data table is empty, truncated, non-numeric, or not ordered in time."""


class FileFormatError(InputError):
    """A file is not text, not HDF5, or not a parashock file at all."""


class ConditionsError(InputError):
    """Test or design conditions that the model cannot take (non-positive mass...)."""


class OptionsError(InputError, ValueError):
    """A model option or function argument that is not one of those it takes."""


class GeometryDomainError(InputError):
    """A canopy diameter outside the domain of the geometric canopy model."""


class FunctionTableError(InputError):
    """An area/inflow function table that is malformed or physically invalid."""


class ExtractionError(InputError):
    """A record lacks what an extraction step needs (area samples, filling time...)."""


class EventChoiceError(InputError):
    """A log holds several openings and none was chosen; ``table`` lists them."""

    def __init__(self, message: str, table: str, **where):
        self.table = table
        super().__init__(message, **where)


class FitError(ParashockError):
    """A least-squares fit failed; the message carries the optimiser's."""


class SolverError(ParashockError):
    """The forward integration failed; the message names the case and the reason."""


class OutputError(InputError):
    """An output cannot be written (it would overwrite an input, or the path is bad)."""


class ParashockWarning(UserWarning):
    """Base class of parashock's warnings."""


class DataWarning(ParashockWarning):
    """Input data that is used with a change the warning states (rows left out...)."""


class PlausibilityWarning(ParashockWarning):
    """A value outside the range the docs state as plausible (``--strict``: an error)."""


class FitWarning(ParashockWarning):
    """A fit had to fall back (e.g. a monotone area fit the data do not allow)."""
