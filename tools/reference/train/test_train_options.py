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


if __name__ == "__main__":
    unittest.main()
