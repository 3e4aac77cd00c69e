"""Training-procedure options of train.py (learning-rate schedule, weight EMA), by hand
(run by CTest: train_losses)."""
import math
import os
import sys
import types
import unittest

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import train as T  # noqa: E402


class LrScheduleTest(unittest.TestCase):
    def sched(self, **tc):
        base = {"lr": 1.0, "warmup_steps": 10, "steps": 110}
        base.update(tc)
        return types.SimpleNamespace(tc=base)

    def test_warmup_peak_and_floor(self):
        s = self.sched(lr_min_frac=0.02)
        self.assertAlmostEqual(T.Trainer.lr_at(s, 0), 0.1)
        self.assertAlmostEqual(T.Trainer.lr_at(s, 9), 1.0)
        self.assertAlmostEqual(T.Trainer.lr_at(s, 10), 1.0)
        # halfway through the cosine: lo + (1 - lo) / 2
        self.assertAlmostEqual(T.Trainer.lr_at(s, 60), 0.02 + 0.98 * 0.5)
        self.assertAlmostEqual(T.Trainer.lr_at(s, 110), 0.02)

    def test_default_floor_is_ten_percent(self):
        s = self.sched()
        self.assertAlmostEqual(T.Trainer.lr_at(s, 110), 0.1)
        x = 0.25
        self.assertAlmostEqual(T.Trainer.lr_at(s, 35),
                               0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * x)))


    def test_wall_fraction_drives_the_cosine_when_further_along(self):
        s = self.sched(lr_min_frac=0.02)
        # Step 35 is a quarter of the cosine; a wall fraction of 0.5 is further: halfway.
        self.assertAlmostEqual(T.Trainer.lr_at(s, 35, 0.5), 0.02 + 0.98 * 0.5)
        # A smaller wall fraction leaves the step schedule; past the budget: the floor.
        self.assertAlmostEqual(T.Trainer.lr_at(s, 35, 0.1), T.Trainer.lr_at(s, 35))
        self.assertAlmostEqual(T.Trainer.lr_at(s, 35, 1.7), 0.02)
        # The warm-up is by steps only.
        self.assertAlmostEqual(T.Trainer.lr_at(s, 4, 0.9), 0.5)


class EmaTest(unittest.TestCase):
    def test_update_with_decay_warmup(self):
        model = torch.nn.Linear(1, 1, bias=False)
        ema = torch.nn.Linear(1, 1, bias=False)
        with torch.no_grad():
            model.weight.fill_(1.0)
            ema.weight.fill_(0.0)
        t = types.SimpleNamespace(model=model, ema=ema, ema_decay=0.999)
        T.Trainer.update_ema(t, 0)  # d = min(0.999, 1/10) = 0.1
        self.assertAlmostEqual(float(ema.weight), 0.9, places=6)
        T.Trainer.update_ema(t, 10 ** 6)  # d = 0.999
        self.assertAlmostEqual(float(ema.weight), 0.999 * 0.9 + 0.001, places=6)

    def test_off(self):
        t = types.SimpleNamespace(ema=None)
        T.Trainer.update_ema(t, 0)  # no-op


class SmoothPosEmbTest(unittest.TestCase):
    def test_cosine_basis_by_hand(self):
        e = T.smooth_pos_emb(40, 8)
        self.assertEqual(tuple(e.shape), (40, 8))
        r2 = 2.0 ** 0.5
        # k = 0: constant sqrt(2) in column 0, zero in column 1.
        self.assertAlmostEqual(float(e[7, 0]), r2, places=6)
        self.assertEqual(float(e[7, 1]), 0.0)
        # k = 2, h = 9: a = sqrt(2) / 1.5, angle pi * 2 * 9.5 / 40.
        ang = math.pi * 2 * 9.5 / 40
        self.assertAlmostEqual(float(e[9, 4]), r2 / 1.5 * math.cos(ang), places=6)
        self.assertAlmostEqual(float(e[9, 5]), r2 / 1.5 * math.sin(ang), places=6)

    def test_smoother_than_the_default_init(self):
        # Row-to-row second differences: the point of the init (docs/training.md "MuJoCo").
        torch.manual_seed(0)
        rnd = torch.nn.Embedding(40, 64).weight.detach()
        e = T.smooth_pos_emb(40, 64)
        d2 = lambda x: float(torch.diff(x, n=2, dim=0).pow(2).mean() / x.pow(2).mean())
        self.assertLess(d2(e), 0.1 * d2(rnd))

    def test_trainer_applies_it(self):
        cfg = T.load_config(os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                         "mujoco.yaml"))
        cfg["init"] = {"pos_emb": "smooth"}
        tr = T.Trainer(cfg, None, None)
        self.assertTrue(torch.equal(tr.model.pos_emb.weight.detach(),
                                    T.smooth_pos_emb(40, cfg["model"]["d_model"])))
        self.assertTrue(tr.model.training)
        self.assertFalse(tr.ema.training)


if __name__ == "__main__":
    unittest.main()
