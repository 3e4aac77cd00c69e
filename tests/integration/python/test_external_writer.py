"""tools/drift_shm.py as an external writer of a running driftd (policy.source: external).

Usage: /usr/bin/python3 test_external_writer.py DRIFTD SOURCE_DIR
"""
import json
import math
import os
import signal
import sys
import tempfile
import time
import unittest

DRIFTD, SOURCE = sys.argv[1], sys.argv[2]
sys.path.insert(0, os.path.join(SOURCE, "tools"))
import numpy as np  # noqa: E402
import drift_shm  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from driftd_fixture import Driftd, external_config  # noqa: E402


class ExternalWriter(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="drift-py-")
        self.cfg = os.path.join(self.tmp, "ext.yaml")
        with open(self.cfg, "w") as f:
            f.write(external_config(SOURCE))
        self.shm = f"/drift-py-{os.getpid()}"
        self.report = os.path.join(self.tmp, "report.json")
        self.driftd = Driftd(DRIFTD, self.cfg, self.shm, os.path.join(self.tmp, "driftd.log"),
                             ("--report-json", self.report))
        self.d = self.driftd.proc
        self.seg = self.driftd.wait_for_segment(drift_shm, self.shm)
        self.assertIsNotNone(self.seg, "driftd did not come up")

    def tearDown(self):
        self.driftd.close()

    def test_python_writer_drives_the_robot(self):
        seg = self.seg
        self.assertEqual(seg.D, 6)
        w = seg.writer()
        q0 = seg.state()["position"]
        self.assertEqual(len(q0), 6)
        n_pub = 0
        t_end = time.monotonic() + 3.0
        while time.monotonic() < t_end:
            k = seg.current_step()
            steps = np.arange(k + 1, k + 1 + seg.H)
            rows = q0[None, :] + 0.2 * np.sin(0.05 * steps)[:, None]
            w.publish(rows.astype(np.float32), start_step=k + 1, obs_step=k)
            n_pub += 1
            time.sleep(0.1)  # 5 steps at 50 Hz: chunks overlap
        self.assertGreaterEqual(seg.adopted(), n_pub - 2)
        self.assertGreaterEqual(seg.last_delay(), 1)
        q = seg.state()["position"]
        k = seg.current_step()
        # The robot follows: within a few centiradians of the commanded sine.
        self.assertLess(abs(q[0] - (q0[0] + 0.2 * math.sin(0.05 * k))), 0.08)
        with self.assertRaises(ValueError):
            w.publish(np.full((4, 6), np.nan, np.float32), start_step=k + 1, obs_step=k)
        with self.assertRaises(ValueError):
            w.publish(np.zeros((4, 5), np.float32), start_step=k + 1, obs_step=k)
        with self.assertRaises(RuntimeError):
            drift_shm.Segment(self.shm).writer()  # the lease is ours, and we are alive
        # e-stop through the mailbox latches the fault; chunks of the old epoch are refused.
        old_epoch = seg.epoch()
        seg.request(1)
        for _ in range(200):
            if seg.epoch() != old_epoch:
                break
            time.sleep(0.01)
        self.assertNotEqual(seg.epoch(), old_epoch)
        with self.assertRaises(ValueError):
            w.publish(np.zeros((4, 6), np.float32), start_step=seg.current_step() + 1,
                      obs_step=seg.current_step(), epoch=old_epoch)
        w.close()
        self.d.send_signal(signal.SIGTERM)
        # 3: the run latched a fault (the e-stop above), although it ended in the safe stop.
        self.assertEqual(self.d.wait(30), 3)
        with open(self.report) as f:
            report = json.load(f)
        self.assertGreaterEqual(report["telemetry"]["chunks_adopted"], n_pub - 2)
        self.assertEqual(report["telemetry"]["fault"], "estop")
        self.assertTrue(report["driftd"]["safe_stop"])
        # The external source reports what the writer did: one lease, released by close(),
        # every publish counted (the refused ones never reached the queue), and no trajectory
        # or worker keys filled.
        ext = report["driftd"]["external"]
        self.assertEqual(report["driftd"]["source"], "external")
        self.assertEqual(ext["leases_taken"], 1)
        self.assertEqual(ext["lease_holder_pid"], 0)
        self.assertEqual(ext["writer_chunks_published"], n_pub)
        self.assertEqual(ext["writer_chunks_adopted"], report["telemetry"]["chunks_adopted"])
        self.assertIsNone(report["driftd"]["worker"])
        self.assertEqual(report["driftd"]["trajectory_chunks_published"], 0)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
