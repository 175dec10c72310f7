#!/usr/bin/env bash
# meson install into a temporary root, then build tests/install/example.c
# against it with pkg-config alone, and run it on an example scene.
set -euo pipefail
build="$1"; src="$2"
root=$(mktemp -d)
trap 'rm -rf "$root"' EXIT
meson install -C "$build" --destdir "$root" --no-rebuild >/dev/null
pc=$(dirname "$(find "$root" -name dexfem.pc | head -n1)")
export PKG_CONFIG_PATH="$pc" PKG_CONFIG_SYSROOT_DIR="$root"
flags=$(pkg-config --cflags --libs dexfem)
cc -std=c17 -Wall -Wextra -Werror "$src/tests/install/example.c" $flags -o "$root/example"
LD_LIBRARY_PATH="$(dirname "$(find "$root" -name 'libdexfem.so' | head -n1)")" \
  "$root/example" "$src/scenes/examples/two-particles.json"
echo "1 passed, 0 failed"
