"""tools/research/eval_mujoco.py and its metrics.

1. The metric code on a constructed MCAP whose seams, prefix, delays, hold time, clamps and
   motion are known exactly.
2. The harness end to end (with DRIFTD set and /usr/bin/python3's torch): a tiny grid, one
   episode per cell, an untrained head of the scene's shape, real driftd processes on MuJoCo:
   the measured delay is the injected one, the recordings are gone, the tables are written and a
   BENCHMARKS-like file gets its section between the markers.

    /usr/bin/python3 tools/research/test_eval_mujoco.py [--no-driftd]
"""
import csv
import glob
import json
import os
import struct
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import eval_mujoco  # noqa: E402
import mujoco_metrics  # noqa: E402

import yaml  # noqa: E402


def _s(x):
    b = x.encode()
    return struct.pack("<I", len(b)) + b


def _rec(op, body):
    return struct.pack("<BQ", op, len(body)) + body


def write_mcap(path, config_text, messages):
    """A minimal MCAP (the records mcap_read.py walks): channels, messages, one attachment,
    DataEnd without CRC."""
    out = bytearray(b"\x89MCAP0\r\n")
    out += _rec(0x01, _s("") + _s("test"))  # Header
    topics = sorted({t for t, _ in messages})
    cid = {t: i + 1 for i, t in enumerate(topics)}
    for t in topics:
        out += _rec(0x04, struct.pack("<HH", cid[t], 0) + _s(t) + _s("json") +
                    struct.pack("<I", 0))
    att = struct.pack("<QQ", 0, 0) + _s("config.yaml") + _s("application/yaml")
    data = config_text.encode()
    att += struct.pack("<Q", len(data)) + data
    out += _rec(0x09, att + struct.pack("<I", 0))
    for n, (t, m) in enumerate(messages):
        # As the recorder writes them: keys sorted, no spaces (record/record_schema.cpp).
        body = json.dumps(m, sort_keys=True, separators=(",", ":")).encode()
        out += _rec(0x05, struct.pack("<HIQQ", cid[t], n, n, n) + body)
    out += _rec(0x0F, struct.pack("<I", 0))
    out += _rec(0x02, struct.pack("<QQI", 0, 0, 0))  # Footer
    out += b"\x89MCAP0\r\n"
    open(path, "wb").write(bytes(out))


CONFIG = """robot:
  joints:
    - {name: a, position_limits: [-2, 2], velocity_limit: 1.0, acceleration_limit: 10.0}
    - {name: gripper, position_limits: [0, 0.04], velocity_limit: 0.2, acceleration_limit: 4.0}
rates: {action_hz: 50, ticks_per_step: 2}
"""


def constructed(path):
    """Chunk 1: steps 0..11, joint a at 0.01 k. Chunk 2 starts at 6 with a 3-row prefix copied
    from chunk 1, then continues at 0.02 per step; adopted at 7 (inside the prefix). Chunk 3 (no
    prefix) starts at 12, 0.1 above where chunk 2 would be, adopted at 14 after the robot held
    at steps 12 and 13 because chunk 2 had only 6 rows (steps 6..11)."""
    c1 = [[0.01 * k, 0.0] for k in range(12)]
    c2 = [[0.01 * k, 0.0] for k in (6, 7, 8)] + [[0.08 + 0.02 * i, 0.0] for i in range(1, 4)]
    c3 = [[0.14 + 0.1 + 0.02 * i, 0.0] for i in range(10)]
    chunks = [(1, 0, 0, c1, 0), (2, 6, 4, c2, 3), (3, 12, 12, c3, 0)]
    adopt = {1: (0, 0), 2: (7, 3), 3: (14, 2)}  # seq: (k, delay)
    msgs = []
    for seq, start, obs, rows, plen in chunks:
        k = adopt[seq][0]
        msgs.append(("/drift/chunk", {"tick": 2 * k, "k": k, "seq": seq, "start_step": start,
                                      "obs_step": obs, "rows": len(rows), "dims": 2,
                                      "prefix_len": plen, "data": rows}))
        msgs.append(("/drift/chunk_event", {"tick": 2 * k, "k": k, "event": "adopted",
                                            "seq": seq, "delay": adopt[seq][1], "late": False,
                                            "prefix_len": plen}))
    seq = 0
    for tick in range(2 * 20):
        k = tick // 2
        for s, (ka, _) in adopt.items():
            if tick == 2 * ka:
                seq = s
        cmd = [0.01 * k, 0.0]
        clamps, bits = (1, 2) if tick % 4 == 0 else (0, 0)  # a quarter of the ticks: rate
        msgs.append(("/drift/tick", {"tick": tick, "k": k, "seq": seq,
                                     "command": {"position": cmd}, "clamps": clamps,
                                     "clamp_limits": bits, "safe_stop": k >= 19,
                                     "took_estop": False}))
    msgs.sort(key=lambda m: m[1]["tick"])
    write_mcap(path, CONFIG, msgs)


def test_metrics_on_constructed_mcap(tmp):
    path = os.path.join(tmp, "c.mcap")
    constructed(path)
    # The tick fields are read without decoding the whole message: that path must be the one
    # taken, and agree with json.
    import mcap_read
    for topic, _, data in mcap_read.Recording(path).messages:
        if topic == "/drift/tick":
            j = json.loads(data)
            assert mujoco_metrics._TICK.match(data) is not None, data
            assert mujoco_metrics._tick(data) == (
                j["tick"], j["k"], j["seq"], j["command"]["position"], j["clamps"],
                j["clamp_limits"], j["safe_stop"])
    m = mujoco_metrics.episode_metrics(path)
    assert m["ticks"] == 38, m  # cut where the safe stop begins (step 19)
    assert m["adoptions"] == 3
    assert (m["delay_min"], m["delay_max"]) == (0, 3) and abs(m["delay_mean"] - 5 / 3) < 1e-12
    assert m["seams"] == 2  # the first adoption (from rest) is left out
    assert m["inside_prefix"] == 1 and m["inside_prefix_nonzero"] == 0
    # Seam 2 at step 14 against the command held (0.13 at both ticks of step 13: slope 0):
    # chunk 3's row for 14 is 0.24 + 0.04; its slope 0.02 per step x 50 = 1 rad/s.
    rel = lambda a, b: abs(a - b) <= 1e-9 * max(1.0, abs(b))  # noqa: E731
    assert rel(m["seam_dpos_max"], 0.28 - 0.13), m["seam_dpos_max"]
    assert rel(m["seam_dvel_max"], 1.0), m["seam_dvel_max"]
    assert m["seam_dpos_mean"] == m["seam_dpos_max"] / 2  # the seam inside the prefix is 0
    assert rel(m["hold_s"], 2 / 50)  # steps 12 and 13 without a covering chunk
    assert rel(m["clamps_per_tick"], 10 / 38) and rel(m["clamp_frac_velocity"], 10 / 38)
    assert m["clamp_frac_position"] == 0 and m["clamp_frac_acceleration"] == 0
    # Own motion before the filter: 0.02 per step (chunk 2 and 3 suffixes) = 1 rad/s = 1.0 x
    # the limit; the 0.01 -> 0.02 per step change is 0.5 rad/s per step = 25 rad/s^2 = 2.5 x.
    assert rel(m["own_v_over_limit"], 1.0), m["own_v_over_limit"]
    assert rel(m["own_a_over_limit"], 2.5), m["own_a_over_limit"]
    print("metrics on a constructed MCAP: ok")


def test_wilson():
    p, lo, hi = eval_mujoco.wilson(10, 50)
    assert p == 0.2 and abs(lo - 0.1124) < 1e-3 and abs(hi - 0.3304) < 1e-3, (lo, hi)
    assert abs(eval_mujoco.wilson(0, 10)[1]) < 1e-12 and abs(eval_mujoco.wilson(10, 10)[2] - 1) < 1e-12


def test_end_to_end(tmp, driftd):
    base = yaml.safe_load(open(os.path.join(ROOT, "config", "mujoco-pick.yaml")))
    base["hal"]["mujoco"]["model"] = os.path.join(ROOT, "models", "mujoco", "pick_place.xml")
    n = len(base["robot"]["joints"])
    base["policy"] = {"source": "builtin", "builtin": {
        "planner": "head", "model": {"weights": "x", "stats": "x"},
        "scene": {"goals": [base["hal"]["mujoco"]["initial_position"][:n]]}}}
    cfg = os.path.join(tmp, "base.yaml")
    yaml.safe_dump(base, open(cfg, "w"), sort_keys=False)
    heads = os.path.join(tmp, "heads")
    subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "tools", "reference",
                                                       "make_demo_model.py"),
                    "--config", cfg, "--out", os.path.join(heads, "idp-s0")], check=True,
                   cwd=os.path.join(ROOT, "tools", "reference"))
    bench = os.path.join(tmp, "BENCH.md")
    open(bench, "w").write("# bench\n\n" + eval_mujoco.MARK_BEGIN + "\nold\n" +
                           eval_mujoco.MARK_END + "\n\nafter\n")
    rec_tmp = os.path.join(tmp, "episodes")
    os.makedirs(rec_tmp)
    out = os.path.join(tmp, "out")
    rc = eval_mujoco.main(["--heads", heads, "--objectives", "idp", "--base-config", cfg,
                           "--driftd", driftd, "--out", out, "--grid", "tiny", "--episodes", "1",
                           "--sim-duration", "3", "--tmp", rec_tmp, "--benchmarks", bench])
    assert rc == 0
    rows = list(csv.DictReader(open(os.path.join(out, "episodes.csv"))))
    assert len(rows) == 2, rows
    for r in rows:
        assert r["exit"] == "0" and r["stop_reason"] == "sim_duration", r
        assert r["delay_min"] == r["delay_max"] == "2", r  # exactly the injected delay
        assert r["rec_dropped"] == "0" and int(r["ticks"]) >= 2900, r
        assert r["mujoco_seed"] == "1000"
    sync = [r for r in rows if r["strategy"] == "synchronous"][0]
    assert float(sync["hold_s"]) > 0 and int(sync["inside_prefix"]) == 0, sync
    copy = [r for r in rows if r["strategy"] == "prefix_copy"][0]
    assert int(copy["inside_prefix"]) > 0 and copy["inside_prefix_nonzero"] == "0", copy
    assert glob.glob(os.path.join(rec_tmp, "**", "*.mcap"), recursive=True) == []
    md = open(bench).read()
    assert md.startswith("# bench\n\n" + eval_mujoco.MARK_BEGIN) and md.endswith("\nafter\n")
    assert "\nold\n" not in md and "| idp | DrifOv prefix copy | 2 |" in md, md
    # A rerun finds every episode done and only rewrites the tables.
    assert eval_mujoco.main(["--heads", heads, "--objectives", "idp", "--base-config", cfg,
                             "--driftd", driftd, "--out", out, "--grid", "tiny",
                             "--episodes", "1", "--tmp", rec_tmp]) == 0
    assert len(list(csv.DictReader(open(os.path.join(out, "episodes.csv"))))) == 2
    print("harness end to end: ok")


def main():
    with tempfile.TemporaryDirectory() as tmp:
        test_wilson()
        test_metrics_on_constructed_mcap(tmp)
        driftd = os.environ.get("DRIFTD", os.path.join(ROOT, "build", "daemon", "driftd"))
        if "--no-driftd" not in sys.argv:
            test_end_to_end(tmp, driftd)
    return 0


if __name__ == "__main__":
    sys.exit(main())
