#!/usr/bin/env python3
"""Parses corridor_experiment --verbose stderr: per method and frame the mean position error
(from the printed components), the frames where the remapping kept a direction, and what the
skip edges held along the frame's weakest direction there and elsewhere."""
import re, sys, math, collections, statistics as st
fr = re.compile(r"^  seed (\d+) (.{14}) frame (\d): error \(([-+.\d]+) ([-+.\d]+) ([-+.\d]+)\).* info ([-\d.]+) ([-\d.]+) ([-\d.]+) weakest .* kept (\d) step x ([-+.\d]+) prior step x ([-+.\d]+)")
sk = re.compile(r"^    seed (\d+) (.{14}) frame (\d) skip from (\d): (FALLBACK )?.*fitness ([\d.]+) correction ([\d.]+) m info ([-\d.]+) ([-\d.]+) ([-\d.]+) along weakest ([-\d.]+)")
gr = re.compile(r"^    seed (\d+) (.{14}) frame (\d) graph moved ([\d.]+) m, x error ([-+.\d]+) -> ([-+.\d]+)")
skip0 = {}; err = collections.defaultdict(list); kept = {}; skips = collections.defaultdict(list); graph = {}
adj_info = {}
for line in open(sys.argv[1]):
    m = fr.match(line)
    if m:
        s, name, k = int(m[1]), m[2].strip(), int(m[3])
        e = [float(m[i]) for i in (4, 5, 6)]
        err[(name, k)].append(math.hypot(e[0], e[1], e[2]))
        kept[(s, name, k)] = int(m[10]); adj_info[(s, name, k)] = float(m[7])
        continue
    m = sk.match(line)
    if m:
        skips[(int(m[1]), m[2].strip(), int(m[3]))].append((int(m[4]), bool(m[5]), float(m[11])))
        skip0[(int(m[1]), m[2].strip(), int(m[3]), int(m[4]))] = float(m[8])
        continue
    m = gr.match(line)
    if m:
        graph[(int(m[1]), m[2].strip(), int(m[3]))] = (float(m[4]), float(m[5]), float(m[6]))
names = sorted({n for n, _ in err}, key=lambda n: ["ICP only", "person removal", "semi-dynamic", "oracle"].index(n) if n in ["ICP only", "person removal", "semi-dynamic", "oracle"] else 9)
print("mean position error [m] (from the printed components), frames 1-5")
for n in names:
    print(f"{n:16s}", " ".join(f"{st.mean(err[(n, k)]):.4f}" for k in range(1, 6)), f"(n={len(err[(n,1)])})")
for n in names:
    deg = [key for key, v in kept.items() if key[1] == n and v > 0]
    rest = [key for key, v in kept.items() if key[1] == n and v == 0 and key[2] >= 2]
    print(f"\n{n}: {len(deg)} frames with a kept direction (of {sum(1 for key in kept if key[1]==n)})")
    for step in (2, 3):
        d = [w for key in deg for (j, fb, w) in skips.get(key, []) if key[2] - j == step]
        dfb = [fb for key in deg for (j, fb, w) in skips.get(key, []) if key[2] - j == step]
        r = [w for key in rest for (j, fb, w) in skips.get(key, []) if key[2] - j == step]
        d0 = [skip0[key + (key[2] - step,)] for key in deg if key + (key[2] - step,) in skip0]
        if d0:
            print(f"  skip (k, k-{step}) in those frames, smallest eigenvalue: median {st.median(d0):.2f} max {max(d0):.2f}")
        if d:
            print(f"  skip (k, k-{step}) in those frames: {len(d)} edges, along weakest median {st.median(d):.2f} max {max(d):.2f} mean {st.mean(d):.2f}; above 0.5: {sum(x > 0.5 for x in d)}; refused {sum(dfb)}")
        if r:
            print(f"  skip (k, k-{step}) elsewhere (k>=2): {len(r)} edges, along weakest median {st.median(r):.2f}")
    a = [adj_info[key] for key in deg]
    if a:
        print(f"  adjacent pair's smallest eigenvalue there: median {st.median(a):.2f} max {max(a):.2f}")
    moved = [graph[key][0] for key in kept if key[1] == n and key in graph]
    if moved:
        print(f"  graph moved frames: median {st.median(moved):.4f} max {max(moved):.4f} m")
    dm = [graph[key] for key in deg if key in graph]
    if dm:
        print(f"  kept frames' |x error| before -> after graph: {st.mean(abs(b) for _, b, _ in dm):.4f} -> {st.mean(abs(c) for _, _, c in dm):.4f}")

# Edges spanning a kept step: for a frame k with a kept direction, frame k+1's edge from k-1
# (the step k-1 -> k lies between them), along frame k's weakest direction (|x| >= 0.99: x).
print("\nedges (k+1, k-1) spanning a kept step k, their smallest eigenvalue (the corridor's x there)")
for n in names:
    deg = [key for key, v in kept.items() if key[1] == n and v > 0]
    span = []
    for (s, nn, k) in deg:
        for (j, fb, w) in skips.get((s, nn, k + 1), []):
            if j == k - 1:
                span.append((fb, skip0[(s, nn, k + 1, j)]))
    if span:
        print(f"  {n}: {len(span)} edges, smallest eigenvalue: median {st.median(w for _, w in span):.2f} max {max(w for _, w in span):.2f}; refused {sum(fb for fb, _ in span)}")
if len(sys.argv) > 2:
    base = collections.defaultdict(dict); cur = collections.defaultdict(dict)
    for path, store in ((sys.argv[2], base), (sys.argv[1], cur)):
        for line in open(path):
            m = fr.match(line)
            if m:
                e = [float(m[i]) for i in (4, 5, 6)]
                store[(m[2].strip(), int(m[3]))][int(m[1])] = math.hypot(*e)
    print("\nsame seeds, baseline (2nd file) -> this run, frames 1-5; per seed at frame 5 better/worse by > 1 mm")
    for n in names:
        row = []
        for k in range(1, 6):
            common = sorted(set(base[(n, k)]) & set(cur[(n, k)]))
            row.append(f"{st.mean(base[(n,k)][s] for s in common):.4f}->{st.mean(cur[(n,k)][s] for s in common):.4f}")
        common = sorted(set(base[(n, 5)]) & set(cur[(n, 5)]))
        b = sum(cur[(n,5)][s] < base[(n,5)][s] - 1e-3 for s in common); w = sum(cur[(n,5)][s] > base[(n,5)][s] + 1e-3 for s in common)
        print(f"  {n:16s}", " ".join(row), f"(seeds {len(common)}; better {b}, worse {w})")
