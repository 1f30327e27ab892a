"""Flies a campaign's runs in chunks, appending each chunk's records to OUT/runs.jsonl as it
finishes (resumable: ids already there are skipped), then writes OUT/summary.json over the
records gathered so far. The records are those of `ghv campaign` (the same run_one).

    python scripts/campaign_chunks.py SPEC.toml OUT [--runs N] [--threads T] [--chunk C]
"""

import argparse
import json
import os
import sys

import ghv
from ghv import _ghv


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("spec")
    ap.add_argument("out")
    ap.add_argument("--runs", type=int)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--chunk", type=int, default=10)
    a = ap.parse_args()
    text, info = _ghv._campaign_spec(a.spec)
    n = a.runs or info["runs"]
    seed = info["seed"]
    os.makedirs(a.out, exist_ok=True)
    path = os.path.join(a.out, "runs.jsonl")
    have = {}
    if os.path.exists(path):
        for line in open(path):
            if line.strip():
                have[json.loads(line)["id"]] = line.strip()
    todo = [i for i in range(n) if i not in have]
    with open(path, "a") as f:
        for k in range(0, len(todo), a.chunk):
            ids = todo[k : k + a.chunk]
            for line in _ghv._campaign_runs(text, seed, ids, a.threads, False):
                f.write(line + "\n")
                have[json.loads(line)["id"]] = line
            f.flush()
            print(f"{len(have)}/{n} runs", file=sys.stderr, flush=True)
    lines = [have[i] for i in sorted(have)]
    with open(os.path.join(a.out, "summary.json"), "w") as f:
        f.write(_ghv._campaign_summary(seed, lines) + "\n")


if __name__ == "__main__":
    main()
