#!/usr/bin/env bash
# Main job: set up (idempotent), then run the Table I sweep and write its report.
# Extra arguments go to `wheelsim table1` (e.g. --full, --out DIR, --workers N).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bash "$here/scripts/setup.sh"
source "$here/scripts/env.sh"
cd "$here"
exec .venv/bin/wheelsim table1 "$@"
