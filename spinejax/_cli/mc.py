"""``spinejax mc`` (temporary: forwards to the old module until _uq/ lands)."""

from .. import _uq_cli as _old

NAME = "mc"


def add_parser(sub) -> None:
    _old.add_parsers(sub)  # adds mc and sensitivity


def run(args) -> int:
    return _old.run(args)
