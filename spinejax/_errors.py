"""The one hierarchy of errors spinejax raises on purpose.

``SpinejaxInputError`` and its subclasses mean "what you gave is wrong": they name the field,
the value and what was expected, and the CLI maps exactly these to exit status 2. They derive
from ``ValueError`` so ``except ValueError`` keeps catching them. ``SolveError`` means a solve
failed for a reason the message states (exit 1); ``OutputError`` means the output folder
cannot be used (exit 1). Anything else escaping the CLI is a bug in spinejax (exit 70,
"internal error").
"""

from __future__ import annotations


class SpinejaxInputError(ValueError):
    """Bad input: the message names the field, the value and what was expected."""


class UnitError(SpinejaxInputError):
    """A quantity with a missing, unknown or wrong-dimension unit."""


class PropertyError(SpinejaxInputError):
    """A property value outside the model's physical range."""


class OptionError(SpinejaxInputError):
    """A solve or command option out of range (mode counts, tolerances, times, ...)."""


class PulseError(SpinejaxInputError):
    """A pulse specification or pulse table that cannot be used."""


class SpecError(SpinejaxInputError):
    """A bad uncertainty spec (names the file and the field)."""


class CampaignError(SpinejaxInputError):
    """A bad fitting campaign or data file (names the file and the key)."""


class PulseWarning(UserWarning):
    """A pulse that runs but may not be what was meant: a table spanning a tiny part of the
    run, or a time column whose values look like the other unit (ms vs s)."""


class UnitWarning(UserWarning):
    """A value that is physical but far outside what a spinal column has: most likely a
    number given in another unit than SI (``Properties.paper_1970(E=7428)``: Pa, not psi)."""


class SolveError(RuntimeError):
    """The solve failed: the reason (step limit, non-finite state, ...) is in the message."""


class OutputError(OSError):
    """The output folder cannot be used (exists with foreign files, cannot be created)."""
