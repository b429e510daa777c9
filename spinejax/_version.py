"""The installed version of spinejax, in one place (the package, the reports and the CLI
read it from here, so no module needs the half-initialised package to know it)."""

import importlib.metadata

try:
    __version__ = importlib.metadata.version("spinejax")
except importlib.metadata.PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0+unknown"
