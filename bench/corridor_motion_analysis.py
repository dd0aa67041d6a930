#!/usr/bin/env python3
"""Parses corridor_experiment --verbose stderr (session 10, the motion model): per method, the
frames whose step the remapping kept at the prior (a direction below min_constraint) and there
the mean |step x error| of the estimate, and of all other frames; per seed at frame 5 against a
baseline run (2nd file) better / worse by more than 1 mm."""
import re, sys, math, collections, statistics as st
fr = re.compile(r"^  seed (\d+) (.{14}) frame (\d): error \(([-+.\d]+) ([-+.\d]+) ([-+.\d]+)\).* kept (\d) step x ([-+.\d]+) prior step x ([-+.\d]+)")
def load(path):
    rows = {}
    for line in open(path):
        m = fr.match(line)
        if m:
            e = [float(m[i]) for i in (4, 5, 6)]
            rows[(int(m[1]), m[2].strip(), int(m[3]))] = (math.hypot(*e), int(m[7]), float(m[8]), float(m[9]))
    return rows
cur = load(sys.argv[1])
names = [n for n in ["ICP only", "person removal", "semi-dynamic", "oracle"] if any(k[1] == n for k in cur)]
for n in names:
    kept = [v for k, v in cur.items() if k[1] == n and v[1] > 0]
    rest = [v for k, v in cur.items() if k[1] == n and v[1] == 0]
    f5 = [v[0] for k, v in cur.items() if k[1] == n and k[2] == 5]
    print(f"{n:15s} kept {len(kept):2d}: |step x| {st.mean(abs(v[2]) for v in kept) if kept else 0:.4f} "
          f"(prior {st.mean(abs(v[3]) for v in kept) if kept else 0:.4f}); others |step x| "
          f"{st.mean(abs(v[2]) for v in rest):.4f}; frame 5 mean {st.mean(f5):.4f}")
if len(sys.argv) > 2:
    base = load(sys.argv[2])
    for n in names:
        better = worse = 0
        for (s, nn, k), v in cur.items():
            if nn == n and k == 5 and (s, nn, k) in base:
                d = v[0] - base[(s, nn, k)][0]
                better += d < -0.001
                worse += d > 0.001
        print(f"{n:15s} frame 5 vs baseline: better {better}, worse {worse}")
