#!/usr/bin/env python3
"""Reads `tunebench compare`'s IOHprofiler export (ioh/) with a parser written from the format's
documentation, independent of tunebench, and checks it against curves.csv and truth.csv:

    /usr/bin/python3 tests/ioh_check.py COMPARE_DIR

Every .info names a data file that exists; each data block starts with the quoted header line,
has strictly improving best-so-far values, ends at the run's last experiment, and its values are
the noise-free best J minus J*. Exits 1 with the first mismatch."""
import csv
import glob
import math
import os
import re
import sys


def fail(message):
    print("ioh_check: " + message)
    sys.exit(1)


def main(folder):
    curves = {}
    with open(os.path.join(folder, "curves.csv")) as f:
        for row in csv.DictReader(f):
            key = (row["tuner"], row["problem"], int(row["instance"]), int(row["repetition"]))
            curves.setdefault(key, []).append(float(row["best_J"]))
    j_star = {}
    with open(os.path.join(folder, "truth.csv")) as f:
        for row in csv.DictReader(f):
            j_star[(row["problem"], int(row["instance"]))] = float(row["J_star"])
    infos = glob.glob(os.path.join(folder, "ioh", "*", "IOHprofiler_f*.info"))
    if not infos:
        fail("no .info file")
    blocks_checked = 0
    for info in infos:
        tuner = os.path.basename(os.path.dirname(info))
        lines = open(info).read().strip().split("\n")
        if len(lines) != 3 or lines[1].strip() != "%":
            fail(f"{info}: expected the 3-line structure")
        meta = dict(re.findall(r"(\w+) = '?([^,']*)'?", lines[0]))
        for key in ("funcId", "DIM", "algId"):
            if key not in meta:
                fail(f"{info}: no {key}")
        if meta["algId"] != tuner:
            fail(f"{info}: algId {meta['algId']} is not its folder {tuner}")
        problem = meta["funcName"]
        parts = [p.strip() for p in lines[2].split(",")]
        dat = os.path.join(os.path.dirname(info), parts[0])
        if not os.path.exists(dat):
            fail(f"{info}: data file {parts[0]} missing")
        entries = [re.match(r"(\d+):(\d+)\|(\S+)", p).groups() for p in parts[1:]]
        blocks, block = [], None
        for line in open(dat):
            if line.startswith('"function evaluation"'):
                block = []
                blocks.append(block)
            else:
                e, v = line.split()
                block.append((int(e), float(v)))
        if len(blocks) != len(entries):
            fail(f"{dat}: {len(blocks)} runs, the .info lists {len(entries)}")
        # Runs of one (tuner, problem) in curves.csv order: instance, then repetition.
        runs = sorted(k for k in curves if k[0] == tuner and k[1] == problem)
        if len(runs) != len(blocks):
            fail(f"{dat}: {len(blocks)} runs, curves.csv has {len(runs)}")
        for key, block, entry in zip(runs, blocks, entries):
            best = curves[key]
            js = j_star[(problem, key[2])]
            if block[-1][0] != len(best) or int(entry[1]) != len(best) or int(entry[0]) != key[2]:
                fail(f"{dat}: run {key} does not end at its last experiment {len(best)}")
            for e, v in block:
                want = best[e - 1] - js
                if not math.isclose(v, want, rel_tol=1e-9, abs_tol=1e-15):
                    fail(f"{dat}: run {key} at {e}: {v} != best J − J* = {want}")
            improving = [v for _, v in block[:-1]]
            if any(b >= a for a, b in zip(improving, improving[1:])):
                fail(f"{dat}: run {key}: best-so-far does not improve strictly")
            blocks_checked += 1
    print(f"ioh_check: {len(infos)} .info files, {blocks_checked} runs agree with curves.csv")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
