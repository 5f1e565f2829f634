#!/usr/bin/env bash
# The paper's Table II on the Washington RGB-D Object dataset (see table2-washington.py --help):
#   scripts/reproduce/table2-washington.sh WASHINGTON_ROOT --out OUT [--init RESNET101.pth] [--dry-run]
exec python3 "$(dirname "$0")/table2-washington.py" "$@"
