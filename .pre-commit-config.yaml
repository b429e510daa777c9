# The same checks as .ci/run, at the same pinned versions (keep ruff's rev equal to the
# ruff pin in pyproject.toml's dev extra). pyright runs from the project's environment
# (pip install -e ".[dev]"), so it sees the installed dependencies.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7
    hooks:
      - id: ruff-format
      - id: ruff-check
  - repo: local
    hooks:
      - id: pyright
        name: pyright
        entry: pyright
        language: system
        types: [python]
        pass_filenames: false
