#!/usr/bin/env python3
"""Per-function instruction profile of a qemu-system-arm run (docs/FIRMWARE.md).

Reads the log of `qemu-system-arm ... -d exec,nochain,in_asm -D LOG` (a file or a
FIFO, so the log need not be stored) and prints the instructions executed per
symbol: for every translation block, its executions (the `Trace` lines; nochain
makes every execution one line) times its length (the instructions listed
under its `IN:` block).

  tools/qemu_profile.py LOG [TOP_SYMBOLS [TOP_BLOCKS]]
"""
import collections
import re
import sys


def main():
    path = sys.argv[1]
    top = int(sys.argv[2]) if len(sys.argv) > 2 else 40
    top_tbs = int(sys.argv[3]) if len(sys.argv) > 3 else 0
    tb_len, tb_sym = {}, {}
    runs = collections.Counter()
    trace = re.compile(r'^Trace \d+: \S+ \[[0-9a-f]+/([0-9a-f]+)/[0-9a-f]+/[0-9a-f]+\] ?(.*)$')
    insn = re.compile(r'^0x([0-9a-f]+):')
    pc, n, inside = None, 0, False
    with open(path, 'r', errors='replace') as f:
        for line in f:
            if line.startswith('Trace'):
                if inside and pc is not None:
                    tb_len[pc] = n
                inside = False
                m = trace.match(line)
                if m:
                    at = int(m.group(1), 16)
                    runs[at] += 1
                    tb_sym.setdefault(at, m.group(2).strip())
            elif line.startswith('IN:'):
                if inside and pc is not None:
                    tb_len[pc] = n
                inside, pc, n = True, None, 0
            elif inside:
                m = insn.match(line)
                if m:
                    if pc is None:
                        pc = int(m.group(1), 16)
                    n += 1
                elif not line.strip() and pc is not None:
                    tb_len[pc] = n
                    inside = False
    per, blocks, total = collections.Counter(), collections.Counter(), 0
    for at, c in runs.items():
        k = tb_len.get(at, 0) * c
        per[tb_sym.get(at) or hex(at)] += k
        blocks[at] = k
        total += k
    print('total instructions %d' % total)
    for s, k in per.most_common(top):
        print('%12d %5.1f%%  %s' % (k, 100.0 * k / max(total, 1), s))
    for at, k in blocks.most_common(top_tbs):
        print('%12d %5.1f%%  0x%08x  %d instructions x %d  %s' %
              (k, 100.0 * k / max(total, 1), at, tb_len.get(at, 0), runs[at], tb_sym.get(at, '')))


if __name__ == '__main__':
    main()
