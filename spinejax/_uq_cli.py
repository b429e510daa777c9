"""`spinejax mc` and `spinejax sensitivity` (placeholder until the uncertainty module lands)."""


def add_parsers(sub) -> None:
    return None


def run(args) -> int:
    raise NotImplementedError
