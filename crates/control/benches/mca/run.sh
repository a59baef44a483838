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
cd "$root"
cargo build --release -p tautline-control --example lanes_timing >&2
bin="$root/target/release/examples/lanes_timing"
perf record -q -e cpu-clock -o "$work/perf.data" "$bin" 256 "$width" | grep -v driver
case $width in
  avx2) sym='pulp::x86::v3::V3::vectorize::imp' ;;
  avx512) sym='pulp::x86::v4::V4::vectorize::imp' ;;
  *) sym=$(perf report -i "$work/perf.data" --stdio 2>/dev/null | grep -v '^#' | grep -m1 -o '\[\.\] .*' | cut -c5-) ;;
esac
perf annotate -i "$work/perf.data" --stdio --no-source -s "$sym" 2>/dev/null | grep -E '^\s+[0-9.]+\s*:' > "$work/annotate.txt"
python3 "$here/hot_loop.py" "$work/annotate.txt" "$work/loop.s"
llvm-mca -mcpu="$mcpu" -iterations=200 "$work/loop.s" 2>/dev/null | sed -n '/^Iterations/,/^Block RThroughput/p'
llvm-mca -mcpu="$mcpu" -iterations=200 "$work/loop.s" 2>/dev/null | sed -n '/^Resources:/,/^$/p;/^Resource pressure per iteration/,/^$/p'
rm -rf "$work"
