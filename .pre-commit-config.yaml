# Lint hooks: ruff check, ruff format --check (settings in pyproject.toml) and clang-format on
# cpp/ (the repo's .clang-format). They only check, nothing is rewritten; to fix:
#   ruff check --fix . && ruff format . && clang-format -i --style=file cpp/*/*.h cpp/*/*.cc
# .ci/lint.sh runs the same checks with the same versions without pre-commit (no hook
# repositories to fetch): change a version here and there together.
#   pip install pre-commit && pre-commit install     # run the hooks on every commit
#   pre-commit run --all-files                       # or .ci/lint.sh
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7
    hooks:
      - id: ruff-check
      - id: ruff-format
        args: [--check]
  - repo: https://github.com/pre-commit/mirrors-clang-format
    rev: v23.1.5
    hooks:
      - id: clang-format
        files: ^cpp/
        types_or: [c++, c]
        args: [--style=file, --dry-run, --Werror]
