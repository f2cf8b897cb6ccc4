#!/usr/bin/env bash
# Run the test suite on a fresh Debian machine with Python 3.11 (no browser needed).
# Usage: bash scripts/test.sh [pytest arguments...]
#   bash scripts/test.sh                    # everything, as CI runs it (about 10 min on a quiet 2-core machine)
#   bash scripts/test.sh -m "not quiet"     # on a busy machine: leaves out what needs a quiet one
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python3.11}"
command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3

if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet -e '.[test]'

# The browser tests drive Debian's Chromium through Playwright; Playwright's own
# browser download ("playwright install") is never used. The LaTeX export test compiles the
# derivation with pdflatex (texlive-latex-base, ~25 s to install).
PACKAGES=""
[ -x /usr/bin/chromium ] || PACKAGES="$PACKAGES chromium"
command -v pdflatex >/dev/null 2>&1 || PACKAGES="$PACKAGES texlive-latex-base"
if [ -n "$PACKAGES" ]; then
    export DEBIAN_FRONTEND=noninteractive
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update
    $SUDO apt-get install -y --no-install-recommends $PACKAGES
fi

exec .venv/bin/python -m pytest "$@"
