# `pre-commit install` once per clone (pre-commit is not a dependency of the project): ruff checks and formats the
# code and the notebooks (as make lint does), nbstripout keeps the notebooks in notebooks/ free of outputs.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.8.4
    hooks:
      - id: ruff
        args: [--fix]
      - id: ruff-format
  - repo: https://github.com/kynan/nbstripout
    rev: 0.8.1
    hooks:
      - id: nbstripout
        files: ^notebooks/
