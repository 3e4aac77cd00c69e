"""Metrics of one driftd episode on the MuJoCo scene, from its MCAP recording (docs/evaluation.md,
"MuJoCo"): the definitions of the in-process evaluation (tests/bench/eval) applied to what the
recorder wrote.

- executed rows (before the safety filter): per action step k, the row of the chunk the executor
  held at the end of step k (the adoption happens within the step), NaN while no chunk covers k
  (the robot holds or decelerates);
- the policy's own velocity / acceleration / jerk: first, second and third differences of the
  executed rows x action rate (x rate^2, x rate^3), over runs of covered steps;
- per tick after the filter: clamps (joint values changed) and which limits (`clamp_limits`,
  rt/safety_filter.hpp kClamp* bits);
- seams at each adoption after the first (step a, new chunk against the one it replaced):
  dpos = max_j |new(a) - old(a)|, dvel = max_j |slope_new(a) - slope_old(a)| x rate, old taken
  from the command held (extrapolated from its last two ticks) where no chunk covered a;
- jerk spike: the largest |third difference| of the stencils that straddle a, against the largest
  inside the new chunk's own executed segment (until the next adoption);
- inside the prefix: adoptions with prefix_len > 0, not late, a < start + L; dpos must be 0;
- hold time: steps after the first adoption that no chunk covered;
- measured delay: k_adopt - obs_step of every adoption (the recorder's `delay`).

Arm joints only for positions, seams and jerk (the gripper is in metres); the limit ratios
(max |v| / velocity_limit, max |a| / acceleration_limit) cover every joint.
"""
import json
import math
import os
import re
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "record"))
import mcap_read  # noqa: E402

import yaml  # noqa: E402

CLAMP_BITS = {"position": 1, "velocity": 2, "acceleration": 4, "feed_forward": 8}


def _nan_row(n):
    return [math.nan] * n


# The tick fields the metrics use, from the recorder's JSON (keys sorted, record/record_schema.cpp)
# without decoding the whole message: json.loads of every tick was most of an episode's metric
# time. Anything else falls back to json.loads.
_TICK = re.compile(rb'^\{"clamp_limits":(\d+),"clamps":(\d+),"command":\{[^}]*?"position":\[([^\]]*)\]'
                   rb'[^}]*\},.*?"k":(-?\d+),.*?"safe_stop":(true|false),"seq":(\d+),'
                   rb'.*?"tick":(\d+),')


def _num(x):
    return math.nan if x == b"null" else float(x)


def _tick(data):
    m = _TICK.match(data)
    if m is None:
        t = json.loads(data)
        return (t["tick"], t["k"], t["seq"], t["command"]["position"], t["clamps"],
                t.get("clamp_limits", 0), t["safe_stop"])
    return (int(m.group(7)), int(m.group(4)), int(m.group(6)),
            [_num(x) for x in m.group(3).split(b",")] if m.group(3) else [],
            int(m.group(2)), int(m.group(1)), m.group(5) == b"true")


def load(path):
    """The messages of one recording that the metrics use (tick fields, chunks, adoptions) and
    the recorded config."""
    r = mcap_read.Recording(path)
    cfg = yaml.safe_load(r.attachments["config.yaml"].decode())
    ticks, chunks, adoptions = [], {}, []
    for topic, _, data in r.messages:
        if topic == "/drift/tick":
            ticks.append(_tick(data))
        elif topic == "/drift/chunk":
            c = json.loads(data)
            chunks[c["seq"]] = c
        elif topic == "/drift/chunk_event":
            e = json.loads(data)
            if e["event"] == "adopted":
                adoptions.append(e)
    return cfg, ticks, chunks, adoptions


def row_of(chunk, k):
    if chunk is None:
        return None
    i = k - chunk["start_step"]
    if i < 0 or i >= chunk["rows"]:
        return None
    data = chunk["data"]
    if data and isinstance(data[0], list):
        r = data[i]
    else:
        d = chunk["dims"]
        r = data[i * d:(i + 1) * d]
    return [math.nan if x is None else x for x in r]


def compute(cfg, ticks, chunks, adoptions):
    joints = cfg["robot"]["joints"]
    names = [j["name"] for j in joints]
    arm = [i for i, n in enumerate(names) if n != "gripper"]
    vlim = [float(j["velocity_limit"]) for j in joints]
    alim = [float(j.get("acceleration_limit", 0.0) or 0.0) for j in joints]
    hz = float(cfg["rates"]["action_hz"])
    tps = int(cfg["rates"]["ticks_per_step"])
    nj = len(joints)
    # The episode ends where the safe stop begins (the executor then decelerates on its own).
    end = len(ticks)
    for i, t in enumerate(ticks):
        if t[6]:
            end = i
            break
    ticks = ticks[:end]
    m = {"ticks": len(ticks)}
    if not ticks:
        return m
    # Per step: the chunk held at its last tick; per tick: the command and the clamps.
    held = {}
    cmd = []
    clamp_ticks = 0
    clamps = 0
    by_limit = dict.fromkeys(CLAMP_BITS, 0)
    for tick, k, seq, pos, nclamp, bits, _ in ticks:
        held[k] = seq
        cmd.append((tick, pos))
        clamps += nclamp
        if nclamp:
            clamp_ticks += 1
        for name, bit in CLAMP_BITS.items():
            if bits & bit:
                by_limit[name] += 1
    m["clamps_per_tick"] = clamps / len(ticks)
    m["clamped_tick_frac"] = clamp_ticks / len(ticks)
    for name in CLAMP_BITS:
        m["clamp_frac_" + name] = by_limit[name] / len(ticks)
    k0, k1 = min(held), max(held)
    rows = {}
    for k in range(k0, k1 + 1):
        c = chunks.get(held.get(k, 0))
        r = row_of(c, k) if c is not None else None
        rows[k] = r if r is not None else _nan_row(nj)
    first_adopt = min((a["k"] for a in adoptions), default=None)
    m["adoptions"] = len(adoptions)
    delays = [a["delay"] for a in adoptions]
    m["delay_mean"] = sum(delays) / len(delays) if delays else math.nan
    m["delay_min"] = min(delays) if delays else math.nan
    m["delay_max"] = max(delays) if delays else math.nan
    hold = 0
    if first_adopt is not None:
        hold = sum(1 for k in range(first_adopt, k1 + 1) if math.isnan(rows[k][0]))
    m["hold_s"] = hold / hz
    # The policy's own motion before the filter.
    vmax = [0.0] * nj
    amax = [0.0] * nj
    jerk = {}
    jmax = 0.0
    ks = list(range(k0, k1 + 1))
    for k in ks:
        r = [rows.get(k + i) for i in range(4)]
        if r[1] is None or any(math.isnan(x) for x in r[0] + r[1]):
            continue
        for j in range(nj):
            vmax[j] = max(vmax[j], abs(r[1][j] - r[0][j]) * hz)
        if r[2] is None or any(math.isnan(x) for x in r[2]):
            continue
        for j in range(nj):
            amax[j] = max(amax[j], abs(r[2][j] - 2 * r[1][j] + r[0][j]) * hz * hz)
        if r[3] is None or any(math.isnan(x) for x in r[3]):
            continue
        jk = max(abs(r[3][j] - 3 * r[2][j] + 3 * r[1][j] - r[0][j]) for j in arm) * hz ** 3
        jerk[k] = jk
        jmax = max(jmax, jk)
    m["own_v_over_limit"] = max(vmax[j] / vlim[j] for j in range(nj))
    m["own_a_over_limit"] = max((amax[j] / alim[j] for j in range(nj) if alim[j] > 0),
                                default=math.nan)
    m["own_v_max_arm"] = max(vmax[j] for j in arm)
    m["own_a_max_arm"] = max(amax[j] for j in arm)
    m["own_jerk_max_arm"] = jmax
    # Seams at adoptions (the first, from rest, left out).
    cmd_at = {}
    for tick, pos in cmd:
        cmd_at[tick] = pos
    dpos, dvel, spikes = [], [], []
    inside = inside_nonzero = 0
    adopt_steps = sorted(a["k"] for a in adoptions)
    prev_seq = None
    for n, a in enumerate(sorted(adoptions, key=lambda e: e["tick"])):
        new = chunks.get(a["seq"])
        if n == 0 or new is None:
            prev_seq = a["seq"]
            continue
        k = a["k"]
        old = chunks.get(prev_seq)
        prev_seq = a["seq"]
        r_new, r_new1 = row_of(new, k), row_of(new, k + 1)
        if r_new is None:
            continue
        o, o1 = (row_of(old, k), row_of(old, k + 1)) if old is not None else (None, None)
        if o is None:
            # Nothing covered a: the command held, extrapolated from its last two ticks.
            t = a["tick"]
            c1, c2 = cmd_at.get(t - 1), cmd_at.get(t - 2)
            if c1 is None:
                continue
            slope = [(c1[j] - c2[j]) * tps if c2 is not None else 0.0 for j in range(nj)]
            o = c1
            o1 = [c1[j] + slope[j] for j in range(nj)]
        dp = max(abs(r_new[j] - o[j]) for j in arm)
        dpos.append(dp)
        if r_new1 is not None and o1 is not None:
            dvel.append(max(abs((r_new1[j] - r_new[j]) - (o1[j] - o[j])) for j in arm) * hz)
        plen = a.get("prefix_len", 0)
        if plen > 0 and not a.get("late", False) and k < new["start_step"] + plen:
            inside += 1
            if dp != 0.0:
                inside_nonzero += 1
        nxt = min((s for s in adopt_steps if s > k), default=k1 + 1)
        seam = max((jerk[s] for s in range(k - 3, k + 1) if s in jerk), default=None)
        interior = max((jerk[s] for s in range(k + 1, nxt - 3) if s in jerk), default=None)
        if seam is not None and interior is not None and interior > 1.0:
            spikes.append(seam / interior)
    m["seams"] = len(dpos)
    m["seam_dpos_mean"] = sum(dpos) / len(dpos) if dpos else math.nan
    m["seam_dpos_max"] = max(dpos) if dpos else math.nan
    m["seam_dvel_mean"] = sum(dvel) / len(dvel) if dvel else math.nan
    m["seam_dvel_max"] = max(dvel) if dvel else math.nan
    spikes.sort()
    m["jerk_spike_median"] = spikes[len(spikes) // 2] if spikes else math.nan
    m["inside_prefix"] = inside
    m["inside_prefix_nonzero"] = inside_nonzero
    return m


def episode_metrics(path):
    return compute(*load(path))
