"""The ``spinejax`` command line: one module per command, ``main`` maps errors to exit codes.

Each command module has ``NAME``, ``add_parser(subparsers)`` and ``run(args) -> int``.
"""

from .main import main as main
