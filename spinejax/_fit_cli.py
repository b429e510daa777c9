"""`spinejax fit` (placeholder)."""


def add_parsers(sub) -> None:
    return None


def run(args) -> int:
    raise NotImplementedError
