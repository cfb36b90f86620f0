#!/usr/bin/env python3
"""Where the time of a sync episode goes on a lossy link, from nfq-netem-rtpslog packet logs.

Reads the two logs of one deploy/loss-test.sh run directory (pkt_<ns_a>.* = ingress of the learner
side, pkt_<ns_b>.* = ingress of the agent side; NETEM_NFQ_LOG=1 writes them) and prints
  - per direction, packets / drops / MB by the first RTPS submessage of each packet and its writer;
  - per episode: trajectory transfer (first fragment seen → every fragment accepted once, + delay),
    learner time (trajectory complete → first Weights fragment), Weights transfer, datagrams sent
    for the Weights sample and its repair bursts;
  - with --sample N, the NACK_FRAG windows (base+bits) the agent sent for Weights sample N.
The trajectory writer is the agent-side writer of fragmented samples, the Weights writer the
learner-side one with the largest samples. Times are the emulator's arrival times, so a packet's
delivery is its arrival + DELAY.
Usage: rtps_breakdown.py RUN_DIR DELAY_MS [--sample N]
"""
import collections
import glob
import statistics
import sys

NAMES = {"15": "DATA", "16": "DATA_FRAG", "07": "HEARTBEAT", "06": "ACKNACK", "12": "NACK_FRAG",
         "13": "HB_FRAG", "08": "GAP"}


def packets(path):
    with open(path) as f:
        for line in f:
            p = line.split()
            if len(p) >= 4 and ">" in p[3]:
                yield float(p[0]), p[1], int(p[2]), [sm.split("/") for sm in p[4:]]


def summary(path):
    count, drops, size = collections.Counter(), collections.Counter(), collections.Counter()
    for _, verdict, length, sms in packets(path):
        key = next((q[0] + " " + q[1] for q in sms if q[0] in NAMES and len(q) > 1), "other")
        count[key] += 1
        size[key] += length
        drops[key] += verdict == "D"
    for key in sorted(size, key=lambda k: -size[k])[:12]:
        kind, _, ent = key.partition(" ")
        print(f"  {NAMES.get(kind, kind):10s} {ent:9s} packets {count[key]:7d} dropped {drops[key]:6d}"
              f"  MB {size[key] / 1e6:7.2f}")


def fragmented(path):
    """writer → {sn: [(t, verdict, fragment)]} and writer → sample size."""
    ev, sizes = collections.defaultdict(lambda: collections.defaultdict(list)), {}
    for t, verdict, _, sms in packets(path):
        for q in sms:
            if q[0] == "16" and len(q) >= 6:
                ev[q[1]][int(q[2])].append((t, verdict, int(q[3])))
                sizes[q[1]] = max(sizes.get(q[1], 0), int(q[5]))
    return ev, sizes


def transfer(events, delay):
    """first seen, complete (all fragments accepted once, + delay), datagrams, bursts (gap > 30 ms)."""
    n = max(f for _, _, f in events)
    got, done, bursts, last = set(), None, 1, events[0][0]
    for t, verdict, frag in events:
        bursts += t - last > 0.03
        last = t
        if verdict == "A":
            got.add(frag)
            if done is None and len(got) == n:
                done = t + delay
    return events[0][0], done, len(events), bursts


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    run, delay = sys.argv[1], float(sys.argv[2]) / 1000
    sample = int(sys.argv[4]) if len(sys.argv) > 4 and sys.argv[3] == "--sample" else None
    side_a = glob.glob(run + "/pkt_*_a.*")
    side_b = glob.glob(run + "/pkt_*_b.*")
    if not side_a or not side_b:
        sys.exit(f"rtps_breakdown.py: no pkt_*_a.* / pkt_*_b.* logs in {run} (run loss-test.sh with NETEM_NFQ_LOG=1)")
    for name, path in (("agent → learner", side_a[0]), ("learner → agent", side_b[0])):
        print(f"-- {name} ({path.split('/')[-1]})")
        summary(path)
    traj_ev, traj_size = fragmented(side_a[0])
    w_ev, w_size = fragmented(side_b[0])
    if not traj_ev or not w_ev:
        sys.exit("rtps_breakdown.py: no fragmented samples in one direction")
    traj_w = max(traj_size, key=lambda k: len(traj_ev[k]))
    weights_w = max(w_size, key=w_size.get)
    trajs = [transfer(traj_ev[traj_w][sn], delay) for sn in sorted(traj_ev[traj_w])]
    weights = [transfer(w_ev[weights_w][sn], delay) for sn in sorted(w_ev[weights_w])]
    nfrag = max(f for _, _, f in w_ev[weights_w][min(w_ev[weights_w])])
    print(f"-- trajectory writer {traj_w} ({traj_size[traj_w]} B max), Weights writer {weights_w}"
          f" ({w_size[weights_w]} B, {nfrag} fragments)")
    print("  ep  traj_ms  learner_ms  weights_ms  w_datagrams  w_bursts")
    rows = []
    # Weights sample 0 is the initial one, published before the first episode.
    for i, (t0, t1, _, _) in enumerate(trajs):
        if i + 1 >= len(weights) or t1 is None or weights[i + 1][1] is None:
            continue
        w0, w1, wn, wb = weights[i + 1]
        rows.append(((t1 - t0) * 1e3, (w0 - t1) * 1e3, (w1 - w0) * 1e3, wn, wb))
        print(f"  {i:3d} {rows[-1][0]:8.0f} {rows[-1][1]:11.0f} {rows[-1][2]:11.0f} {wn:12d} {wb:9d}")
    if rows:
        cols = list(zip(*rows))
        print("  median   " + "  ".join(f"{statistics.median(c):9.0f}" for c in cols))
    if sample is not None:
        base = min(t for t, _, _ in w_ev[weights_w][sample])
        nacks = []
        for t, verdict, _, sms in packets(side_a[0]):
            for q in sms:
                if q[0] == "12" and q[1] == weights_w and len(q) >= 5 and int(q[2]) == sample:
                    nacks.append(f"{(t - base) * 1e3:.0f}ms{verdict}:{q[3]}+{q[4]}")
        print(f"-- NACK_FRAGs for Weights sample {sample} (time since its first fragment, verdict, base+bits)")
        print("  " + " ".join(nacks))


if __name__ == "__main__":
    main()
