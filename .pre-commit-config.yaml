# pre-commit (https://pre-commit.com): `pip install pre-commit && pre-commit install` runs the
# same checks as CI (.ci/run) before each commit: ruff's lint and format check, and the type
# checker on its symlinked package root (.ci/typecheck), with the project's own environment.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: typecheck
        name: mypy (.ci/typecheck)
        entry: .ci/typecheck
        language: system
        pass_filenames: false
        types_or: [python, pyi]
