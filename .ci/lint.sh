#!/usr/bin/env bash
# Lint: the checks of .pre-commit-config.yaml without pre-commit (nothing to fetch but two pip
# packages): ruff check and ruff format --check on the Python files and notebooks (settings in
# pyproject.toml), clang-format --dry-run on cpp/ (the repo's .clang-format). Checks the files
# git tracks, as `pre-commit run --all-files` does; changes no file. Exits 1 if any check finds
# something, 2 if the tools cannot be installed.
#   .ci/lint.sh                      # PYTHON=python3.12 .ci/lint.sh to pick the interpreter
#   LINT_NO_INSTALL=1 .ci/lint.sh    # use the ruff and clang-format already installed
set -uo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python}
# The versions of the hooks' revs in .pre-commit-config.yaml.
RUFF_VERSION=0.17.7
CLANG_FORMAT_VERSION=23.1.5

if [[ -z "${LINT_NO_INSTALL:-}" ]]; then
    PIP_ROOT_USER_ACTION=ignore "$PYTHON" -m pip install --quiet --disable-pip-version-check \
        "ruff==$RUFF_VERSION" "clang-format==$CLANG_FORMAT_VERSION" || exit 2
fi
# The pip package's clang-format, not another one earlier on PATH.
CLANG_FORMAT="$("$PYTHON" -c 'import sysconfig; print(sysconfig.get_path("scripts"))')/clang-format"
"$PYTHON" -m ruff --version || exit 2
"$CLANG_FORMAT" --version || exit 2

# Tracked files of the given patterns, NUL-separated (all files of those names outside git).
files() {
    if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
        git ls-files -z -- "$@"
    else
        local args=() p
        for p in "$@"; do args+=(-o -path "./$p"); done
        find . -type f \( "${args[@]:1}" \) -not -path './build/*' -print0
    fi
}

status=0
echo "== ruff check"
files '*.py' '*.pyi' '*.ipynb' | xargs -0 -r "$PYTHON" -m ruff check --force-exclude || status=1
echo "== ruff format --check"
files '*.py' '*.pyi' '*.ipynb' | xargs -0 -r "$PYTHON" -m ruff format --check --force-exclude ||
    status=1
echo "== clang-format (cpp/)"
files 'cpp/*.h' 'cpp/*.hpp' 'cpp/*.cc' 'cpp/*.cpp' 'cpp/*.c' |
    xargs -0 -r "$CLANG_FORMAT" --style=file --dry-run --Werror || status=1

if [[ $status -eq 0 ]]; then echo "lint: clean"; else echo "lint: findings above" >&2; fi
exit $status
