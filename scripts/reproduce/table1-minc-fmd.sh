#!/usr/bin/env bash
# The paper's Table I on MINC-2500 and FMD (see table1-minc-fmd.py --help):
#   scripts/reproduce/table1-minc-fmd.sh MINC_ROOT FMD_ROOT --out OUT [--init RESNET101.pth] [--dry-run]
exec python3 "$(dirname "$0")/table1-minc-fmd.py" "$@"
