#!/usr/bin/env bash
# The paper's job: the breakage-disabled (BD) and breakage-enabled (BE)
# direct shear tests from one confined sample, then their figures side by
# side and the comparison table.
#   tools/direct_shear.sh [SCENE] [OUT]   (defaults: scenes/direct-shear.json, results/<scene name>)
# The default scene reads Table 3's K_N for a 1 cm slice (kappa = K_N /
# (sigma_v t) = 1000), the reading whose BD sample behaves like the paper's;
# scenes/direct-shear-literal.json reads it for a 1 m slice (kappa = 10:
# overlaps of 8 % of a particle, e = 0.12, no peak).  docs/stiffness.md.
# Extra dexfem options (e.g. --threads 2, --quiet) go in DEXFEM_OPTS.
set -euo pipefail
cd "$(dirname "$0")/.."
scene="${1:-scenes/direct-shear.json}"
name="$(basename "$scene" .json)"
out="${2:-results/$name}"
exe=./build/dexfem
[ -x "$exe" ] || { echo "direct_shear: build first (bash tools/setup.sh build)" >&2; exit 1; }
opts=${DEXFEM_OPTS:-}

echo "== BD: breakage disabled -> $out/bd" >&2
$exe run "$scene" --set breakage.enabled=false --out "$out/bd" --no-figures $opts
echo "== BE: breakage enabled, from the BD sample's confined checkpoint -> $out/be" >&2
$exe run "$scene" --set breakage.enabled=true --from "$out/bd/checkpoint-confined.dxc" \
  --out "$out/be" --no-figures $opts

if /usr/bin/python3 -c "import matplotlib" 2>/dev/null; then
  echo "== figures -> $out/figures" >&2
  /usr/bin/python3 tools/plot/dexfem_plot.py "$out/bd" "$out/be" --labels BD BE --out "$out/figures" >&2 ||
    echo "direct_shear: some figures failed (the results are complete)" >&2
  /usr/bin/python3 tools/plot/compare.py "$out/bd" "$out/be" --labels BD BE > "$out/comparison.md"
  echo "== comparison ($out/comparison.md)" >&2
  cat "$out/comparison.md"
else
  echo "direct_shear: figures skipped (needs Debian's python3-matplotlib)" >&2
fi
