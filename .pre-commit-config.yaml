# pre-commit (https://pre-commit.com): `pip install pre-commit && pre-commit install`.
# The same checks as .ci/run's lint step, run through the project's own pinned tools.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check
        language: system
        types: [python]
      - id: mypy
        name: mypy (ir, pipeline, codegen, runtime, schemes, settings)
        entry: mypy
        language: system
        pass_filenames: false
        types: [python]
      - id: generated-fresh
        name: generated/ is not stale
        entry: smcgen regenerate --check
        language: system
        pass_filenames: false
        files: ^(smcgen|models)/
