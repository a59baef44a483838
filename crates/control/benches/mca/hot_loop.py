#!/usr/bin/env python3
"""Extracts the hot loop of one function from `perf annotate --stdio --no-source` output.

usage: hot_loop.py ANNOTATE_TXT OUT_ASM [MIN_PERCENT]

The loop is the address range from the first to the last instruction with at least MIN_PERCENT
(default 0.3) of the samples, without the cold blocks inside it (runs of 40 or more instructions
that took no sample). Jumps and calls are dropped (llvm-mca cannot follow them), and the
instruction mix is printed: instructions, vector arithmetic, memory loads and stores.
"""
import collections
import re
import sys

rows = []
for line in open(sys.argv[1]):
    m = re.match(r"\s*([0-9.]+)\s*:\s*([0-9a-f]+):\s*(\S+)\s*(.*)", line)
    if m:
        rows.append((float(m.group(1)), int(m.group(2), 16), m.group(3), m.group(4)))
if not rows:
    sys.exit("hot_loop.py: no annotated instructions in " + sys.argv[1])
cut = float(sys.argv[3]) if len(sys.argv) > 3 else 0.3
hot = [r for r in rows if r[0] >= cut]
lo, hi = min(r[1] for r in hot), max(r[1] for r in hot)
body = [r for r in rows if lo <= r[1] <= hi]
# Cold blocks the compiler laid out inside the loop (a lane's refill, say) show as long runs of
# instructions without a sample: drop every run of at least COLD_RUN of them (a hot block's
# instructions can miss the sampling too, but not 40 in a row at these sample counts).
COLD_RUN = 40
kept, run = [], []
for r in body + [(1.0, None, "", "")]:
    if r[0] == 0.0:
        run.append(r)
        continue
    if len(run) < COLD_RUN:
        kept.extend(run)
    else:
        print(f"left out a cold block of {len(run)} instructions at {run[0][1]:#x}")
    run = []
    if r[1] is not None:
        kept.append(r)
body = kept
mix = collections.Counter(op for _, _, op, _ in body)
loads = stores = 0
for _, _, op, args in body:
    # `lea` computes an address and `nop` has an operand of the form `0x0(%rax,%rax,1)`: neither
    # touches memory.
    if "(" in args and not op.startswith(("lea", "nop")):
        stores_to_mem = re.search(r"\)$", args.strip()) and not op.startswith(("cmp", "vcmp", "test", "vptest"))
        if stores_to_mem:
            stores += 1
        else:
            loads += 1
arith = sum(v for k, v in mix.items() if re.match(r"v?(add|sub|mul|fmadd|fmsub|fnmadd|fnmsub)\d*[ps]d$", k))
print(f"hot loop {lo:#x}..{hi:#x}: {len(body)} instructions, {sum(r[0] for r in body):.1f}% of samples")
print(f"floating-point add/sub/mul/fma: {arith}; memory loads: {loads}; stores: {stores}")
print("most frequent:", " ".join(f"{k}:{v}" for k, v in mix.most_common(16)))
with open(sys.argv[2], "w") as out:
    for _, _, op, args in body:
        if op.startswith(("j", "call")):
            continue
        args = re.sub(r"\s*#.*$", "", args)
        args = re.sub(r"\s*<[^>]*>", "", args)
        out.write(f"{op} {args}".strip() + "\n")
