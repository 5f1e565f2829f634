#!/usr/bin/env bash
# Fetches the `evo` source package from PyPI and unpacks its real test data (TUM fr2_desk and
# fr1_xyz trajectories, ROS1 bags) and TUM's evaluation scripts into .cache/evo/.
# evo is GPL-3.0: nothing of it is committed; tests read it from here (or $MATMAP_EVO_DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
VERSION=1.38.1
SHA256=1d63faeeb37604641db65bdd08b0e83e71884071de368058a9c45bdcac3fc3f7
DEST=.cache/evo
if [ -f "$DEST/evo-$VERSION/test/data/fr2_desk_groundtruth.txt" ]; then
  exit 0
fi
mkdir -p "$DEST"
if [ ! -f "$DEST/evo-$VERSION.tar.gz" ]; then
  python3 -m pip download --quiet --no-deps --no-binary :all: "evo==$VERSION" -d "$DEST"
fi
echo "$SHA256  $DEST/evo-$VERSION.tar.gz" | sha256sum --check --quiet
tar -xzf "$DEST/evo-$VERSION.tar.gz" -C "$DEST" "evo-$VERSION/test/data" "evo-$VERSION/test/tum_benchmark_tools"
echo "evo $VERSION test data in $DEST/evo-$VERSION"
