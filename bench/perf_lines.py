"""A function's samples summed by source line, from a perf profile of the model:

    perf record -F 2000 -o perf.data .venv/bin/python bench/profile_frame.py teapot_phong 10
    .venv/bin/python bench/perf_lines.py perf.data fit_rows_phong.arch_x86_64_v4 [TOP]

The library wants line tables (make lib OPT="-O3 -falign-loops=32 -g"). perf annotate --stdio
lists each instruction's share of the function's samples under the source line it came from
(inlined helpers under their own lines); this sums the shares under each line and prints the
TOP largest (25 unless given), each with its line number and text. A sample lands on the
instruction after the one that stalled, so a line's share says where the time is, roughly. The
lines' text is the source as it is now: profile a build of the tree being read.
"""

from __future__ import annotations

import collections
import re
import subprocess
import sys

SOURCE = re.compile(r"\s+:\s+(\d+)\s+(.*)")
INSN = re.compile(r"\s+([\d.]+)\s+:\s+[0-9a-f]+:")


def line_shares(annotate: str) -> collections.Counter:
    shares: collections.Counter = collections.Counter()
    line = "?"
    for text in annotate.splitlines():
        m = SOURCE.match(text)
        if m:
            line = f"{m.group(1)} {m.group(2).strip()[:90]}"
            continue
        m = INSN.match(text)
        if m:
            shares[line] += float(m.group(1))
    return shares


def main(argv: list[str]) -> int:
    if len(argv) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    data, symbol = argv[0], argv[1]
    top = int(argv[2]) if len(argv) == 3 else 25
    run = subprocess.run(["perf", "annotate", "-i", data, "--stdio", "-s", symbol], capture_output=True, text=True)
    shares = line_shares(run.stdout)
    if run.returncode != 0 or not shares:
        print(f"perf_lines.py: {data}: no samples of {symbol} ({run.stderr.strip()[:200]})", file=sys.stderr)
        return 2
    for line, share in shares.most_common(top):
        print(f"{share:6.2f} {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
