#!/usr/bin/env bash
# The README's test command: everything the tests need on a fresh Debian machine with Python and
# a C/C++ compiler. Debian's Chromium for the browser tests of `tarek animate` and Debian's clang
# for the exported controller's warning check (installed, in one apt-get call, when missing and
# this runs as root; otherwise the command that installs them is printed: chromium is required,
# without clang its test is skipped), a virtual environment with tarek and its test extra, then the
# lint, format, type and layer checks and pytest (arguments are passed to pytest). .ci/run runs
# exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."
missing=()
command -v chromium > /dev/null || missing+=(chromium)
# clang, or one of Debian's versioned clang-NN (what tests/test_export_controller.py looks for)
command -v clang > /dev/null || compgen -c clang- | grep -E '^clang-[0-9]+$' > /dev/null || missing+=(clang)
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    echo "tests/run.sh: installing Debian's ${missing[*]} for the tests" >&2
    apt-get update -q > /dev/null && apt-get install -y -q "${missing[@]}" > /dev/null
  elif [[ " ${missing[*]} " == *" chromium "* ]]; then
    echo "tests/run.sh: the browser tests need Debian's chromium: sudo apt-get install ${missing[*]}" >&2
    exit 1
  else
    echo "tests/run.sh: without clang the exported controller's clang check is skipped: sudo apt-get install clang" >&2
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
