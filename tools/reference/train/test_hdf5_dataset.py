"""The HDF5 demonstration path of the trainer (data.source: hdf5): samples, split, statistics,
errors on malformed files, and the chunk-motion check (run by CTest: train_losses)."""
import os
import sys
import tempfile
import unittest

import h5py
import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(HERE))
import hdf5_dataset as hd  # noqa: E402
import mujoco_features as mf  # noqa: E402
import mujoco_train as mt  # noqa: E402
import normalizer_reference as nref  # noqa: E402

J = 7


def demo_arrays(T, base):
    """Distinct, known values per demo: action row k = base + k + 0.01 j."""
    k = np.arange(T, dtype=np.float64)[:, None]
    j = np.arange(J, dtype=np.float64)[None, :]
    act = base + k + 0.01 * j
    q = act - 0.5
    pose = np.zeros((T, 7))
    pose[:, 0] = 0.4 + 0.001 * k[:, 0]  # the cube moves in x
    pose[:, 1] = 0.1
    pose[:, 2] = 0.42
    pose[:, 3] = 1.0  # identity quaternion (w first)
    return act, q, pose


def write_file(path, demos, drop=None, bad_shape=None, no_success_attr=None):
    """demos: list of (T, success). drop: a key to leave out; bad_shape: a key written with 6
    columns; no_success_attr: a demo index written without attrs success."""
    with h5py.File(path, "w") as f:
        g = f.create_group("data")
        for i, (T, ok) in enumerate(demos):
            act, q, pose = demo_arrays(T, 100.0 * i)
            d = g.create_group(f"demo_{i}")
            for key, arr in (("actions", act), ("obs/joint_pos", q), ("obs/cube_pose", pose)):
                full = f"data/demo_{i}/{key}"
                if full == drop:
                    continue
                if full == bad_shape:
                    arr = arr[:, :6]
                d.create_dataset(key, data=arr)
            if no_success_attr != i:
                d.attrs["success"] = ok
            d.attrs["seed"] = 10 + i


class ReadTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.path = os.path.join(self.tmp.name, "demos.hdf5")

    def tearDown(self):
        self.tmp.cleanup()

    def test_reads_successful_demos_in_order(self):
        write_file(self.path, [(5, True), (4, False), (6, True)] + [(3, True)] * 8)
        demos = hd.read_demos(self.path, J)
        names = [d["name"] for d in demos]
        # demo_10 sorts after demo_9 (numeric, not lexicographic); demo_1 failed: dropped.
        self.assertEqual(names, ["demo_0", "demo_2"] + [f"demo_{i}" for i in range(3, 11)])
        self.assertEqual(demos[1]["seed"], 12)
        np.testing.assert_array_equal(demos[1]["actions"], demo_arrays(6, 200.0)[0])
        self.assertEqual(len(hd.read_demos(self.path, J, only_successful=False)), 11)

    def assert_error(self, needle, **kw):
        write_file(self.path, [(5, True), (4, True)], **kw)
        with self.assertRaises(hd.DemoFileError) as cm:
            hd.read_demos(self.path, J)
        self.assertIn(needle, str(cm.exception))
        self.assertIn(self.path, str(cm.exception))

    def test_missing_key_is_named(self):
        self.assert_error("missing key 'data/demo_1/obs/cube_pose'", drop="data/demo_1/obs/cube_pose")
        self.assert_error("missing key 'data/demo_0/actions'", drop="data/demo_0/actions")

    def test_wrong_columns_are_named(self):
        self.assert_error("'data/demo_1/obs/joint_pos' has shape [4, 6], want [T, 7]",
                          bad_shape="data/demo_1/obs/joint_pos")

    def test_missing_success_attribute_is_named(self):
        self.assert_error("'data/demo_1.attrs[success]'", no_success_attr=1)

    def test_no_data_group_and_no_success(self):
        with h5py.File(self.path, "w") as f:
            f.create_group("other")
        with self.assertRaises(hd.DemoFileError) as cm:
            hd.read_demos(self.path, J)
        self.assertIn("missing key 'data'", str(cm.exception))
        write_file(self.path, [(5, False)])
        with self.assertRaises(hd.DemoFileError) as cm:
            hd.read_demos(self.path, J)
        self.assertIn("no demo has attrs success = true", str(cm.exception))
        with self.assertRaises(hd.DemoFileError) as cm:
            hd.read_demos(os.path.join(self.tmp.name, "absent.hdf5"), J)
        self.assertIn("no such file", str(cm.exception))


class SampleTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.path = os.path.join(self.tmp.name, "demos.hdf5")
        write_file(self.path, [(12, True), (7, True), (9, False), (10, True)])
        self.demos = hd.read_demos(self.path, J)

    def tearDown(self):
        self.tmp.cleanup()

    def test_split_by_demo_is_disjoint_and_seeded(self):
        tr, va = hd.split_demos(self.demos, 0.34, split_seed=0)
        self.assertEqual(len(va), 1)
        self.assertEqual(len(tr) + len(va), 3)
        self.assertFalse({d["name"] for d in tr} & {d["name"] for d in va})
        tr2, va2 = hd.split_demos(self.demos, 0.34, split_seed=0)
        self.assertEqual([d["name"] for d in va], [d["name"] for d in va2])

    def test_stats_are_min_max_of_training_demos(self):
        st = hd.compute_stats(self.demos)
        self.assertEqual(len(st["action"]), 1)
        g = st["action"][0]
        self.assertEqual(g["mode"], "min_max")
        self.assertEqual(len(g["min"]), J)
        # demo_0 starts at 0, demo_3 (index 2 of the successful ones) ends at 300 + 9.
        self.assertAlmostEqual(g["min"][0], 0.0)
        self.assertAlmostEqual(g["max"][6], 309.06)
        self.assertAlmostEqual(st["state"][0]["min"][0], -0.5)

    def test_sample_k_is_tokens_state_and_padded_chunk(self):
        H = 5
        st = hd.compute_stats(self.demos)
        tok = hd.mujoco_token_fn(16, 2, 1)
        d = hd.HDF5Dataset(self.demos, st, tok, H, J, J)
        self.assertEqual(d.n, 12 + 7 + 10)
        # Sample 12 + 4: demo_1 (7 steps, base 100), step 4: rows 4, 5, 6, 6, 6.
        i = 12 + 4
        b = d.batch(torch.tensor([i]))
        act, q, pose = demo_arrays(7, 100.0)
        want = nref.normalize(st["action"], act[[4, 5, 6, 6, 6]])
        np.testing.assert_allclose(b["chunk"][0].numpy(), want, rtol=0, atol=1e-6)
        np.testing.assert_allclose(b["state"][0].numpy(), nref.normalize(st["state"], q[4]),
                                   rtol=0, atol=1e-6)
        ref = mf.mujoco_tokens(pose[4, :3], pose[4, 3:], 16, 2, 1)
        np.testing.assert_array_equal(b["vl"][0].numpy(), ref[0])
        self.assertEqual(b["is_image"][0].tolist(), [True, True, False])
        self.assertEqual(int(d.step[i]), 4)
        np.testing.assert_array_equal(d.obs[i], mf.mujoco_obs(pose[4, :3], pose[4, 3:]))


    def test_steps_without_a_pose_are_not_samples(self):
        # The recording has no truth sample for step 2 of demo_0: NaN row.
        with h5py.File(self.path, "a") as f:
            p = f["data/demo_0/obs/cube_pose"]
            row = p[2]
            row[:] = np.nan
            p[2] = row
        demos = hd.read_demos(self.path, J)
        st = hd.compute_stats(demos)
        d = hd.HDF5Dataset(demos, st, hd.mujoco_token_fn(16, 2, 1), 5, J, J)
        self.assertEqual(d.n, 12 + 7 + 10 - 1)
        self.assertEqual(d.n_missing_pose, 1)
        # Sample 1 is step 1, sample 2 is step 3; step 1's chunk still holds action row 2.
        self.assertEqual([int(d.step[i]) for i in range(3)], [0, 1, 3])
        b = d.batch(torch.tensor([1]))
        act = demo_arrays(12, 0.0)[0]
        np.testing.assert_allclose(b["chunk"][0].numpy(),
                                   nref.normalize(st["action"], act[1:6]), rtol=0, atol=1e-6)
        self.assertTrue(np.all(np.isfinite(d.cube_pose)))


class MotionTest(unittest.TestCase):
    def test_chunk_motion_against_hand_values(self):
        lim = {"velocity": np.array([2.0, 1.0]), "accel": np.array([20.0, 10.0]),
               "rate_hz": 50.0}
        c = np.zeros((1, 4, 2))
        c[0, :, 0] = [0.0, 0.02, 0.06, 0.06]  # v = 1, 2, 0 rad/s; a = 50, -100 rad/s^2
        c[0, :, 1] = [0.0, 0.01, 0.02, 0.03]  # v = 0.5 rad/s; a = 0
        m = mt.chunk_motion(c, lim)
        self.assertAlmostEqual(m["v_ratio_max"], 1.0)
        self.assertAlmostEqual(m["v_over_frac"], 0.0)
        self.assertAlmostEqual(m["a_ratio_max"], 5.0)
        self.assertAlmostEqual(m["a_over_frac"], 1.0)
        c[0, 2, 0] = 0.07  # v = 2.5 rad/s on the second transition: 1 of 3 over
        m = mt.chunk_motion(c, lim)
        self.assertAlmostEqual(m["v_ratio_max"], 1.25)
        self.assertAlmostEqual(m["v_over_frac"], 1.0 / 3.0)

    def test_limits_from_the_mujoco_config(self):
        lim = mt.load_motion_limits(os.path.join(HERE, "..", "..", "..", "config",
                                                 "mujoco-pick.yaml"))
        self.assertEqual(lim["names"][-1], "gripper")
        self.assertEqual(lim["velocity"].tolist(), [2.0, 2.0, 2.0, 3.0, 3.0, 3.0, 0.2])
        self.assertEqual(lim["accel"][-1], 4.0)
        self.assertEqual(lim["rate_hz"], 50.0)


if __name__ == "__main__":
    unittest.main()
