"""``spinejax sensitivity`` (temporary: forwards to the old module until _sensitivity/ lands)."""

from .. import _uq_cli as _old

NAME = "sensitivity"


def add_parser(sub) -> None:
    pass  # added with mc by the old module


def run(args) -> int:
    return _old.run(args)
