#!/usr/bin/python3
"""Longest off-CPU gaps of named threads in an ftrace sched_switch/sched_wakeup text trace.

  sched_gaps.py TRACE [--tids PS_L_FILE] [COMM ...]   (default: drift-dds-tx recvUC drift-exec)

--tids: only the threads listed in a `ps -L -o tid,...` output (one driftd; other processes'
threads of the same name are left out of the gaps, though still shown as what ran).

For each gap of a thread (switched out -> switched in again): its length, the state it left
in (S = blocked or sleeping, D = uninterruptible, R/R+ = preempted while runnable), who woke
it (the task in whose context sched_wakeup fired: the releaser of a futex, the sender on a
socket, or whatever a timer interrupt found running) and how long the wake-up
waited for a CPU; and what ran on each CPU during the gap (comm:pid prio -> ms). ftrace
priorities: 0..98 = SCHED_FIFO 99..1 (prio = 99 - rtprio), 100..139 = SCHED_OTHER.
Used by tests/stress/dds_load.sh's DDS_LOAD_TRACE recorder (BENCHMARKS.md). With
DDS_LOAD_TRACE=all the trace holds only the switches of the named threads, so "what ran" then
lists only the tasks they switched from and to.
"""
import collections
import re
import sys

LINE = re.compile(r"^\s*(?P<task>.+?)-(?P<pid>\d+)\s+\[(?P<cpu>\d+)\]\s+\S+\s+(?P<ts>[\d.]+):\s+"
                  r"(?P<ev>sched_switch|sched_wakeup):\s+(?P<rest>.*)$")
SWITCH = re.compile(r"prev_comm=(?P<pc>.*?) prev_pid=(?P<pp>\d+) prev_prio=(?P<ppr>\d+) "
                    r"prev_state=(?P<ps>\S+) ==> next_comm=(?P<nc>.*?) next_pid=(?P<np>\d+) "
                    r"next_prio=(?P<npr>\d+)")
WAKE = re.compile(r"comm=(?P<c>.*?) pid=(?P<p>\d+) prio=(?P<pr>\d+)")


def main():
    args = sys.argv[1:]
    path = args.pop(0)
    tids = None
    if args[:1] == ["--tids"]:
        args.pop(0)
        tids = {int(l.split()[0]) for l in open(args.pop(0)) if l.split() and l.split()[0].isdigit()}
    names = args or ["drift-dds-tx", "recvUC", "drift-exec"]
    ours = (lambda pid: True) if tids is None else (lambda pid: pid in tids)
    running = {}          # cpu -> (comm, pid, prio, since)
    out_since = {}        # pid -> (ts, state)
    woke = {}             # pid -> (ts, waker comm:pid prio)
    comm_of = {}
    gaps = collections.defaultdict(list)   # comm -> [(len, start, end, state, waker, wake_lat)]
    cpu_runs = []         # (cpu, comm, pid, prio, start, end)
    first = last = None
    cpu_first = {}        # cpu -> its oldest event (each CPU's ring buffer wraps on its own)
    for line in open(path, errors="replace"):
        m = LINE.match(line)
        if not m:
            continue
        ts = float(m["ts"])
        first = ts if first is None else first
        last = ts
        cpu = int(m["cpu"])
        cpu_first.setdefault(cpu, ts)
        if m["ev"] == "sched_wakeup":
            w = WAKE.search(m["rest"])
            if w and w["c"] in names and ours(int(w["p"])):
                # The task in whose context the wake-up ran: a futex or socket wake-up's
                # sender, or whatever an interrupt (a timer) found running.
                waker = f"{m['task']}:{m['pid']}"
                if tids is not None and int(m["pid"]) in tids:
                    waker += " (this driftd)"
                woke[int(w["p"])] = (ts, waker)
            continue
        s = SWITCH.search(m["rest"])
        if not s:
            continue
        pp, np_ = int(s["pp"]), int(s["np"])
        if cpu in running:
            c = running[cpu]
            cpu_runs.append((cpu, c[0], c[1], c[2], c[3], ts))
        running[cpu] = (s["nc"], np_, int(s["npr"]), ts)
        comm_of[pp], comm_of[np_] = s["pc"], s["nc"]
        if s["pc"] in names and ours(pp):
            out_since[pp] = (ts, s["ps"])
        if s["nc"] in names and ours(np_) and np_ in out_since:
            t0, st = out_since.pop(np_)
            wk = woke.pop(np_, None)
            if wk is not None and wk[0] >= t0:
                waker, lat = wk[1], ts - wk[0]
            else:  # no wake-up: it was preempted (R) or never slept
                waker, lat = ("(preempted)" if st.startswith("R") else "-"), 0.0
            gaps[s["nc"]].append((ts - t0, t0, ts, st, waker, lat))
    # Before every CPU's buffer has begun, a wake-up from another CPU may be missing.
    start = max(cpu_first.values())
    for name in list(gaps):
        gaps[name] = [g for g in gaps[name] if g[1] >= start]
    print(f"trace {path}: {first:.6f} .. {last:.6f} s; all CPUs from {start:.6f} "
          f"({(last - start):.3f} s analysed)")
    # Who woke each thread: for drift-dds-tx the executor (its command), for recvUC the peer's
    # packet; a Cyclone thread (tev, recv, dq.*, gc, lease) waking one of them released a lock
    # or condition it was blocked on.
    print("\n== wakers (thread <- waker comm: wake-ups, of which after a gap > 2.5 ms, longest gap)")
    for name in names:
        by = collections.defaultdict(lambda: [0, 0, 0.0])
        for length, t0, t1, st, waker, lat in gaps.get(name, []):
            w = waker.split(":")[0]
            by[w][0] += 1
            by[w][1] += length > 2.5e-3
            by[w][2] = max(by[w][2], length)
        for w, (n, nl, mx) in sorted(by.items(), key=lambda kv: -kv[1][0]):
            print(f"  {name} <- {w:16s} {n:7d} {nl:6d} {mx * 1e3:9.2f} ms")
    for name in names:
        g = sorted(gaps.get(name, []), reverse=True)
        print(f"\n== {name}: {len(g)} gaps; longest:")
        for length, t0, t1, st, waker, lat in g[:8]:
            print(f"  {length * 1e3:8.2f} ms  {t0:.6f}..{t1:.6f}  left {st:3s} woken by {waker}"
                  f" (waited {lat * 1e3:.2f} ms for a CPU)")
            busy = collections.Counter()
            for cpu, c, pid, prio, a, b in cpu_runs:
                ov = min(b, t1) - max(a, t0)
                if ov > 0:
                    busy[(cpu, f"{c}:{pid} prio {prio}")] += ov
            for (cpu, who), dt in sorted(busy.items(), key=lambda kv: -kv[1])[:6]:
                print(f"        cpu{cpu} {who:40s} {dt * 1e3:7.2f} ms")


if __name__ == "__main__":
    main()
