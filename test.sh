#!/usr/bin/env bash
# Tests: set up (idempotent), then run the default suite (slow tests excluded).
# `bash test.sh --slow` runs only the slow tests; other arguments go to pytest.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bash "$here/scripts/setup.sh"
source "$here/scripts/env.sh"
cd "$here"
if [ "${1:-}" = "--slow" ]; then shift; exec .venv/bin/python -m pytest -m slow "$@"; fi
exec .venv/bin/python -m pytest -m "not slow" "$@"
