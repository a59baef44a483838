#!/usr/bin/env bash
# The lane kernel's hot loop at one width: instruction mix and llvm-mca's port model.
#
#   bash crates/control/benches/mca/run.sh [avx2|avx512|scalar] [mcpu]
#
# Needs `perf` (software event cpu-clock is enough), python3 and llvm-mca (Debian: apt install
# llvm). Builds the `lanes_timing` example, samples it at one width, extracts the loop the samples
# fall in (hot_loop.py) and runs llvm-mca on it (default model icelake-server: LLVM 14 has no
# Golden Cove model, whose fast adders on port 5 make the real core somewhat faster). One
# llvm-mca iteration is one step of every candidate in flight (8 for AVX2 and AVX-512, 4 scalar).
set -euo pipefail
width=${1:-avx2}
mcpu=${2:-icelake-server}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../../../.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for tool in perf python3 llvm-mca; do
  command -v "$tool" >/dev/null || { echo "run.sh: needs $tool" >&2; exit 2; }
done
cd "$root"
cargo build --release -p tautline-control --example lanes_timing >&2
bin="${CARGO_TARGET_DIR:-$root/target}/release/examples/lanes_timing"
perf record -q -e cpu-clock -o "$work/perf.data" "$bin" 256 "$width" | { grep -v driver || true; }
case $width in
  avx2) sym='pulp::x86::v3::V3::vectorize::imp' ;;
  avx512) sym='pulp::x86::v4::V4::vectorize::imp' ;;
  # The hottest symbol (the kernel's seven batches outweigh the one pass of fitness_of).
  *) sym=$(perf report -i "$work/perf.data" --stdio 2>/dev/null | awk '/\[\.\]/ && !found { sub(/.*\[\.\] /, ""); print; found = 1 }') ;;
esac
perf annotate -i "$work/perf.data" --stdio --no-source -s "$sym" 2>"$work/annotate.err" \
  | { grep -E '^\s+[0-9.]+\s*:' || true; } > "$work/annotate.txt"
if [ ! -s "$work/annotate.txt" ]; then
  echo "run.sh: perf annotate found no samples in '$sym':" >&2
  cat "$work/annotate.err" >&2
  exit 1
fi
python3 "$here/hot_loop.py" "$work/annotate.txt" "$work/loop.s"
llvm-mca -mcpu="$mcpu" -iterations=200 "$work/loop.s" > "$work/mca.txt"
sed -n '/^Iterations/,/^Block RThroughput/p' "$work/mca.txt"
sed -n '/^Resources:/,/^$/p;/^Resource pressure per iteration/,/^$/p' "$work/mca.txt"
