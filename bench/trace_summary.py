#!/usr/bin/python3
"""Sums up a torch op trace (bench_train --trace FILE) by op: self time, total time, calls.

Self time is an op's duration less that of the ops nested in it on the same thread, so the
column adds up to the traced step. Usage: bench/trace_summary.py FILE [TOP]
"""
import collections
import json
import sys


def summarise(events):
    by_thread = collections.defaultdict(list)
    for e in events:
        if e.get("ph") == "X":
            by_thread[e["tid"]].append(e)
    self_us, total_us, calls = collections.Counter(), collections.Counter(), collections.Counter()
    for evs in by_thread.values():
        evs.sort(key=lambda e: (e["ts"], -e["dur"]))
        stack, children = [], collections.Counter()
        for i, e in enumerate(evs):
            while stack and evs[stack[-1]]["ts"] + evs[stack[-1]]["dur"] <= e["ts"]:
                stack.pop()
            if stack:
                children[stack[-1]] += e["dur"]
            stack.append(i)
        for i, e in enumerate(evs):
            self_us[e["name"]] += e["dur"] - children[i]
            total_us[e["name"]] += e["dur"]
            calls[e["name"]] += 1
    return self_us, total_us, calls


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    top = int(sys.argv[2]) if len(sys.argv) > 2 else 25
    with open(sys.argv[1]) as f:
        self_us, total_us, calls = summarise(json.load(f))
    print(f"{'self ms':>9} {'total ms':>9} {'calls':>6}  op")
    for name, t in self_us.most_common(top):
        print(f"{t / 1e3:9.2f} {total_us[name] / 1e3:9.2f} {calls[name]:6d}  {name}")
    print(f"{sum(self_us.values()) / 1e3:9.2f} {'':9} {'':6}  (all ops, self)")


if __name__ == "__main__":
    main()
