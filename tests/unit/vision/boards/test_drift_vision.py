"""tools/drift_vision.py against the C++ boards.

    /usr/bin/python3 tests/unit/vision/boards/test_drift_vision.py build-boards/tests/unit/vision/boards/boards_py_helper

The helper (boards_py_helper.cpp) plays the daemon: it creates both boards and writes frames;
this test reads them with drift_vision, checks them, and writes features (token bits of
board_fixture.hpp's tokenBits) that the helper reads back and checks bit-exactly.
"""
import os
import struct
import subprocess
import sys
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "..", "..", "tools"))
import drift_vision as dv  # noqa: E402

HELPER = None


def pixel_pattern(cam, seq, n):
    j = np.arange(n, dtype=np.uint64)
    return ((j * 7 + cam * 31 + seq * 13) & 0xFF).astype(np.uint8)


def token_bits(seq, n):
    """Same as tokenBits in board_fixture.hpp (uint32 wrap-around arithmetic)."""
    i = np.arange(n, dtype=np.uint64)
    x = (i * 2654435761 + seq * 40503 + 0x9E3779B9) & 0xFFFFFFFF
    x ^= x >> 15
    x = np.where(((x >> 23) & 0xFF) == 0xFF, x ^ 0x40000000, x)
    return x.astype(np.uint32)


def shm_name(tag):
    return f"/drift-test-py-{tag}-{os.getpid()}"


class AgainstCpp(unittest.TestCase):
    def test_round_trip_with_the_cpp_daemon_side(self):
        obs_name, feat_name = shm_name("obs"), shm_name("feat")
        p = subprocess.Popen([HELPER, obs_name, feat_name], stdout=subprocess.PIPE, text=True)
        try:
            line = p.stdout.readline()
            self.assertTrue(line.startswith("READY"), line)
            obs = dv.ObservationBoard.open(obs_name)
            self.assertEqual(obs.cameras, ["front", "wrist"])
            self.assertEqual((obs.width, obs.height, obs.joints), (32, 24, 3))
            self.assertEqual(obs.owner_pid, p.pid)
            self.assertTrue(obs.owner_alive())
            self.assertGreater(obs.heartbeat_ns(), 0)
            self.assertEqual(obs.read_instruction(), "pick up the red cube")
            self.assertEqual(obs.read_instruction(with_seq=True), ("pick up the red cube", 1))
            metas = []
            for cam, seq in ((0, 3), (1, 2)):
                meta, img = obs.read_latest(cam)
                self.assertEqual(img.shape, (24, 32, 3))
                self.assertEqual(img.dtype, np.uint8)
                np.testing.assert_array_equal(img.reshape(-1), pixel_pattern(cam, seq, 24 * 32 * 3))
                self.assertEqual(meta["frame_seq"], seq)
                self.assertEqual(meta["capture_ns"], 1000 * seq + cam)
                self.assertEqual(meta["step"], 10 * seq)
                self.assertEqual(meta["state_ns"], 1000 * seq - 5)
                np.testing.assert_array_equal(meta["q"], [seq, seq + 0.25, seq + 0.5])
                metas.append(meta)
            self.assertEqual(obs.read_latest("wrist")[0]["frame_seq"], 2)
            self.assertEqual(obs.latest_frame_seq("front"), 3)

            feat = dv.FeatureBoard.open(feat_name)
            self.assertEqual((feat.max_tokens, feat.dim), (16, 8))
            self.assertEqual(feat.latest_seq(), 0)
            self.assertIsNone(feat.read())
            is_image = np.array([1, 1, 1, 0, 0], np.uint8)
            valid = np.array([1, 1, 1, 1, 0], np.uint8)
            for seq in (1, 2):
                tokens = token_bits(seq, 5 * 8).view(np.float32).reshape(5, 8)
                self.assertEqual(feat.write(tokens, is_image, valid, metas), seq)
            self.assertEqual(feat.latest_seq(), 2)
            meta, tok, img, val = feat.read()
            self.assertEqual(meta["feature_seq"], 2)
            self.assertEqual(meta["obs_frame_seq"], [3, 2])
            self.assertEqual(meta["obs_capture_ns"], 2001)
            np.testing.assert_array_equal(tok.view(np.uint32).reshape(-1), token_bits(2, 40))
            # The writer refuses what the C++ reader would refuse.
            bad = np.zeros((5, 8), np.float32)
            bad[1, 2] = np.nan
            with self.assertRaisesRegex(ValueError, "NaN"):
                feat.write(bad, is_image, valid, metas)
            with self.assertRaisesRegex(ValueError, "masks"):
                feat.write(np.zeros((5, 8), np.float32), is_image, valid * 7, metas)
            with self.assertRaisesRegex(ValueError, r"tokens must be \[S, 8\]"):
                feat.write(np.zeros((5, 9), np.float32), is_image, valid, metas)
            with self.assertRaisesRegex(ValueError, "1..16"):
                feat.write(np.zeros((17, 8), np.float32), np.zeros(17), np.ones(17), metas)
            self.assertEqual(feat.latest_seq(), 2)
            out, _ = p.communicate(timeout=30)
            self.assertEqual(p.returncode, 0, out)
            self.assertIn("OK", out)
            obs.close()
            feat.close()
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
            p.stdout.close()
            for n in (obs_name, feat_name):  # the helper unlinks them unless it was killed
                if os.path.exists("/dev/shm" + n):
                    os.unlink("/dev/shm" + n)


class Rejections(unittest.TestCase):
    def setUp(self):
        self.name = shm_name("bad")
        self.path = "/dev/shm" + self.name

    def tearDown(self):
        if os.path.exists(self.path):
            os.unlink(self.path)

    def fake(self, magic, version, header_bytes, size=8192, total=8192, ready=1):
        with open(self.path, "wb") as f:
            f.write(bytes(size))
        with open(self.path, "r+b") as f:
            f.write(struct.pack("<QIIIIqQQ", magic, version, header_bytes, 1, ready, 0, 0, total))

    def test_wrong_version(self):
        self.fake(dv.OBS_MAGIC, 2, dv.OBS_HEADER_BYTES)
        with self.assertRaisesRegex(dv.LayoutError, "layout version 2, this client speaks version 1"):
            dv.ObservationBoard.open(self.name)
        self.fake(dv.FEAT_MAGIC, 99, dv.FEAT_HEADER_BYTES)
        with self.assertRaisesRegex(dv.LayoutError, "layout version 99"):
            dv.FeatureBoard.open(self.name)

    def test_bad_magic_and_wrong_board(self):
        self.fake(0x1234, 1, dv.OBS_HEADER_BYTES)
        with self.assertRaisesRegex(dv.LayoutError, "bad magic"):
            dv.ObservationBoard.open(self.name)
        self.fake(dv.FEAT_MAGIC, 1, dv.FEAT_HEADER_BYTES)
        with self.assertRaisesRegex(dv.LayoutError, "is a feature board"):
            dv.ObservationBoard.open(self.name)

    def test_truncated_and_sizes(self):
        self.fake(dv.OBS_MAGIC, 1, dv.OBS_HEADER_BYTES, size=100)
        with self.assertRaisesRegex(dv.LayoutError, "smaller than the header"):
            dv.ObservationBoard.open(self.name)
        self.fake(dv.OBS_MAGIC, 1, dv.OBS_HEADER_BYTES, total=1 << 20)
        with self.assertRaisesRegex(dv.LayoutError, "truncated"):
            dv.ObservationBoard.open(self.name)
        self.fake(dv.OBS_MAGIC, 1, dv.OBS_HEADER_BYTES, ready=0)
        with self.assertRaisesRegex(dv.LayoutError, "not initialised"):
            dv.ObservationBoard.open(self.name)
        # Geometry that does not match the sizes/hash in the header.
        self.fake(dv.FEAT_MAGIC, 1, dv.FEAT_HEADER_BYTES)
        with open(self.path, "r+b") as f:
            f.seek(64)
            f.write(struct.pack("<4I", 4, 4, 8, 0))
        with self.assertRaisesRegex(dv.LayoutError, "layout hash/sizes/offsets differ"):
            dv.FeatureBoard.open(self.name)


class Normalize(unittest.TestCase):
    def test_chw_float32(self):
        rgb = (np.arange(4 * 5 * 3, dtype=np.uint32).reshape(4, 5, 3) * 13 % 256).astype(np.uint8)
        mean, std = (0.485, 0.456, 0.406), (0.229, 0.224, 0.225)
        x = dv.normalize(rgb, mean, std)
        self.assertEqual(x.shape, (3, 4, 5))
        self.assertEqual(x.dtype, np.float32)
        self.assertTrue(x.flags["C_CONTIGUOUS"])
        for c in range(3):
            # Bit-exact with vision::normalizeChw's float32 v * scale + bias ...
            scale = np.float32(1) / (np.float32(255) * np.float32(std[c]))
            bias = -np.float32(mean[c]) / np.float32(std[c])
            want = rgb[:, :, c].astype(np.float32) * scale + bias
            np.testing.assert_array_equal(x[c], want)
            # ... which is (v / 255 - mean) / std up to float32 rounding.
            ref = (rgb[:, :, c] / 255.0 - mean[c]) / std[c]
            np.testing.assert_allclose(x[c], ref, rtol=0, atol=1e-5)
        with self.assertRaises(ValueError):
            dv.normalize(np.zeros((4, 4)), mean, std)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit("usage: test_drift_vision.py PATH/TO/boards_py_helper")
    HELPER = sys.argv.pop(1)
    unittest.main()
