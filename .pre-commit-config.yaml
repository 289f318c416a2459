# The checks engineers run before committing: `pip install pre-commit && pre-commit install` once, then every
# `git commit` runs ruff's lint and format check on the staged files (the rules are pyproject.toml's [tool.ruff]).
# The same two run over the whole tree with `ruff check . && ruff format --check .`; tests/test_lint.py runs them too.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.8
    hooks:
      - id: ruff
      - id: ruff-format
        args: [--check]
