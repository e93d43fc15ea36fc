#!/usr/bin/env bash
# cmake --install of a build tree into a temporary prefix, then: the installed program finds its model cards,
# and a project of its own builds and runs against the installed CMake package (find_package(cnnslam)).
#   bash tests/install/test_install.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
src=$(cd "$2" && pwd)
work=$(mktemp -d /tmp/cnnslam_install.XXXXXX)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" > "$work/install.log"
for f in bin/cnnslam share/cnnslam/models/pydnet-matterport-320x256.yaml lib/cmake/cnnslam/cnnslamConfig.cmake \
         include/cnnslam/system/system.h share/doc/cnnslam/LICENSE; do
  [ -e "$work/prefix/$f" ] || { echo "FAIL: $f not installed"; exit 1; }
done
# The installed program finds the installed cards (its weights may or may not be found: exit 0 or 1, not 2+).
set +e
(cd "$work" && "$work/prefix/bin/cnnslam" models > "$work/models.log" 2>&1)
code=$?
set -e
grep -q "share/cnnslam/models/pydnet-matterport-320x256.yaml" "$work/models.log" && [ "$code" -le 1 ] \
  || { echo "FAIL: the installed program does not list the installed cards (exit $code)"; cat "$work/models.log"; exit 1; }
cmake -S "$src/tests/install/consumer" -B "$work/consumer" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" > "$work/configure.log" 2>&1 \
  || { cat "$work/configure.log"; echo "FAIL: find_package(cnnslam) against the installed package"; exit 1; }
cmake --build "$work/consumer" > "$work/build.log" 2>&1 || { tail -30 "$work/build.log"; echo "FAIL: the consumer does not build"; exit 1; }
out=$("$work/consumer/consumer")
[ "$out" = ok ] || { echo "FAIL: the consumer printed '$out'"; exit 1; }
echo "installed, found its cards, and a project of its own built and ran against it"
