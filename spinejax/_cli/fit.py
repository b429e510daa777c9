"""``spinejax fit`` (temporary: forwards to the old module until _fit/ lands)."""

from .. import _fit_cli as _old

NAME = "fit"


def add_parser(sub) -> None:
    _old.add_parsers(sub)


def run(args) -> int:
    return _old.run(args)
