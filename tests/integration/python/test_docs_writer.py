"""A writer written from docs/queue.md alone (docs_writer.py) against a running driftd: it
publishes, stops heartbeating, loses the lease to another writer, and its chunks are refused.

Usage: /usr/bin/python3 test_docs_writer.py DRIFTD SOURCE_DIR LIBDRIFT_SHM_ATOMICS
"""
import os
import signal
import struct
import subprocess
import sys
import tempfile
import time
import unittest

DRIFTD, SOURCE, ATOMICS = sys.argv[1], sys.argv[2], sys.argv[3]
os.environ["DRIFT_SHM_ATOMICS"] = ATOMICS
sys.path.insert(0, os.path.join(SOURCE, "tools"))
import drift_shm  # noqa: E402  (the *other* writer, and the telemetry reader)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from driftd_fixture import Driftd, external_config  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
NO_LEASE = 8


class DocsWriter(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="drift-docs-")
        cfg = os.path.join(self.tmp, "ext.yaml")
        with open(cfg, "w") as f:
            f.write(external_config(SOURCE, lease_timeout_s=0.5))
        self.shm = f"/drift-docs-{os.getpid()}"
        self.driftd = Driftd(DRIFTD, cfg, self.shm, os.path.join(self.tmp, "driftd.log"))
        self.d = self.driftd.proc
        self.seg = self.driftd.wait_for_segment(drift_shm, self.shm)
        self.assertIsNotNone(self.seg, "driftd did not come up")

    def tearDown(self):
        self.driftd.close()

    def rejected(self, reason):
        return struct.unpack_from("<Q", self.seg.mm, self.seg.tel_off + 240 + 8 * reason)[0]

    def test_publishes_loses_the_lease_and_is_refused(self):
        p = subprocess.Popen([sys.executable, os.path.join(HERE, "docs_writer.py"), self.shm,
                              ATOMICS], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        line = p.stdout.readline().split()
        self.assertEqual(line[0], "leased", line)
        self.assertEqual(p.stdout.readline().split(), ["published", "20"])
        self.assertEqual(p.stdout.readline().strip(), "quiet")
        self.assertEqual(self.rejected(NO_LEASE), 0)
        # While its heartbeat is fresh, nobody else gets the lease.
        with self.assertRaises(RuntimeError):
            self.seg.writer()
        w = None
        deadline = time.monotonic() + 10.0
        while w is None and time.monotonic() < deadline:
            try:
                w = self.seg.writer()  # once the quiet writer's heartbeat is 0.5 s old
            except RuntimeError:
                time.sleep(0.02)
        self.assertIsNotNone(w, "the quiet writer kept the lease")
        self.assertNotEqual(w.token, int(line[1]))
        adopted = self.seg.adopted()
        self.assertGreaterEqual(adopted, 18)  # its chunks ran: 20 published, 2.5 steps apart
        self.assertTrue(w.heartbeat())
        p.stdin.write("go\n")
        p.stdin.flush()
        self.assertEqual(p.stdout.readline().split(), ["lost", line[1]])
        forced = p.stdout.readline().split()
        self.assertEqual(forced[0], "forced")
        self.assertEqual(p.stdout.readline().strip(), "refused")  # we heartbeat (just took it)
        self.assertEqual(p.wait(10), 0)
        for _ in range(100):
            if self.rejected(NO_LEASE) >= 1:
                break
            time.sleep(0.01)
        self.assertEqual(self.rejected(NO_LEASE), 1)
        self.assertEqual(self.seg.adopted(), adopted)
        w.close()
        self.d.send_signal(signal.SIGTERM)
        self.assertEqual(self.d.wait(30), 0)
        with open(os.path.join(self.tmp, "driftd.log")) as f:
            text = f.read()
        self.assertIn(f"chunk seq {forced[1]} rejected: no_lease", text)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
