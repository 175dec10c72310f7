#!/usr/bin/env bash
# meson install into a temporary root, then build tests/install/example.c
# against it with pkg-config alone, and run it on an example scene and the
# small shear scene (to 1 % RLD), loading the library by its soname.
set -euo pipefail
build="$1"; src="$2"
root=$(mktemp -d)
trap 'rm -rf "$root"' EXIT
meson install -C "$build" --destdir "$root" --no-rebuild >/dev/null
pc=$(dirname "$(find "$root" -name dexfem.pc | head -n1)")
export PKG_CONFIG_PATH="$pc" PKG_CONFIG_SYSROOT_DIR="$root"
flags=$(pkg-config --cflags --libs dexfem)
cc -std=c17 -Wall -Wextra -Werror "$src/tests/install/example.c" $flags -o "$root/example"
lib=$(find "$root" -name 'libdexfem.so' | head -n1)
# the program records the soname (libdexfem.so.N, N = DX_API_VERSION), not the link name
soname=$(objdump -p "$lib" | awk '/SONAME/ {print $2}')
objdump -p "$root/example" | grep -q "NEEDED *$soname" || { echo "example does not need $soname"; exit 1; }
LD_LIBRARY_PATH="$(dirname "$lib")" \
  "$root/example" "$src/scenes/examples/two-particles.json" "$src/scenes/direct-shear-small.json"
echo "1 passed, 0 failed"
