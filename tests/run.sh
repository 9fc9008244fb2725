#!/usr/bin/env bash
# The README's test command: everything the tests need on a fresh Debian machine with Python and
# a C/C++ compiler. Debian's Chromium for the browser tests of `tarek animate` (installed when
# missing and this runs as root; otherwise the command that installs it is printed), a virtual
# environment with tarek and its test extra, then the lint, format, type and layer checks and pytest
# (arguments are passed to pytest). .ci/run runs exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium > /dev/null; then
  if [ "$(id -u)" = 0 ]; then
    echo "tests/run.sh: installing Debian's chromium for the browser tests" >&2
    apt-get update -q > /dev/null && apt-get install -y -q chromium > /dev/null
  else
    echo "tests/run.sh: the browser tests need Debian's chromium: sudo apt-get install chromium" >&2
    exit 1
  fi
fi
python3 -m venv .venv
. .venv/bin/activate
python -m pip install --quiet --upgrade pip
pip install --quiet -e ".[test]"
ruff check .
ruff format --check .
mypy
lint-imports --no-cache  # the layers and no import cycle (pyproject.toml, docs/architecture.md)
pytest "$@"
