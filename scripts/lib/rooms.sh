# Sourced by classifier-rooms.sh and detector-rooms.sh: their arguments, the binary, and the two
# worlds both score on, rendered once with both the crop and the YOLO sets so that either script
# reuses what the other rendered (the crops do not depend on whether the YOLO set is written).
#
#   rooms_setup NAME DEFAULT_ROOMS "$@"   sets OUT ROOMS HELD MATMAP ROOT SYNTH, and ARGS (the rest)
#   rooms_render                          renders OUT/train-ROOMS and OUT/held-out unless present

rooms_setup() {
  NAME=$1
  ROOMS=$2
  shift 2
  OUT=${1:?usage: $NAME.sh OUT [ROOMS] [HELD] [--set KEY=VALUE ...]}
  shift
  HELD=6
  if [ $# -gt 0 ] && [[ $1 != --* ]]; then ROOMS=$1; shift; fi
  if [ $# -gt 0 ] && [[ $1 != --* ]]; then HELD=$1; shift; fi
  ARGS=("$@")
  ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
  MATMAP=${MATMAP:-${CARGO_TARGET_DIR:-$ROOT/target}/debug/matmap}
  [ -x "$MATMAP" ] || { echo "$NAME: $MATMAP: no matmap binary (cargo build)" >&2; exit 1; }
  SYNTH=$ROOT/configs/demo/synth.toml
  mkdir -p "$OUT"
}

# The ROOMS training rooms (seed 0, training textures) and the HELD held-out rooms (seed 11,
# held-out textures only, every 3rd of 75 views per room), each once.
rooms_render() {
  rooms_render_once "$OUT/train-$ROOMS" --seed 0 --set 'textures.split="train"' --set "washington.rooms=$ROOMS"
  rooms_render_once "$OUT/held-out" --seed 11 --set 'textures.split="held_out"' --set "washington.rooms=$HELD" \
    --set yolo.views_per_room=75 --set washington.room_view_step=3
}

rooms_render_once() {
  local dir=$1
  shift
  if [ -d "$dir/washington" ] && [ -d "$dir/yolo" ]; then return; fi
  [ ! -e "$dir" ] || {
    echo "$NAME: $dir has no washington/ and yolo/ sets (an older or interrupted rendering): remove it" >&2
    exit 1
  }
  "$MATMAP" synth --out "$dir" --config "$SYNTH" --parts crops,yolo "$@"
}
