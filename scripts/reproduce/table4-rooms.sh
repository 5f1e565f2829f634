#!/usr/bin/env bash
# The paper's Table IV for any list of rooms (see table4-rooms.py --help):
#   scripts/reproduce/table4-rooms.sh OUT SEQUENCE... [--poses groundtruth] [--detector D --classifier C]
exec python3 "$(dirname "$0")/table4-rooms.py" "$@"
