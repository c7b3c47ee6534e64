# pip install pre-commit && pre-commit install: the CI's linter on every commit
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.6.9
    hooks:
      - id: ruff
        args: [torchrl_ndi, examples, tests, benchmarks, docs/tutorials]
        pass_filenames: false
