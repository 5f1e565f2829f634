#!/usr/bin/env bash
# The paper's Table III for TUM RGB-D (or any) sequences (see table3-tum.py --help):
#   scripts/reproduce/table3-tum.sh OUT SEQUENCE... --detector D --classifier C [--ground-truth NAME]
exec python3 "$(dirname "$0")/table3-tum.py" "$@"
