"""The batched training forward evaluates exactly the reference DrifOvHead forward, and an
exported head loads back unchanged (load_head)."""
import os
import sys
import tempfile
import unittest

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(HERE))
import batched_head as bh  # noqa: E402
from drifov_reference import DrifOvConfig, DrifOvHead  # noqa: E402
from export_safetensors import export_head  # noqa: E402
from load_head import load_head  # noqa: E402
from tolerance import close_scaled  # noqa: E402

CFG = dict(n_blocks=2, d_model=32, n_heads=4, ffn_dim=64, horizon=8, max_state_dim=6,
           max_action_dim=6, vl_dim=16, n_embodiments=2, state_hidden=16, decoder_hidden=16)


def inputs(B=3, S=5, H=8, A=6):
    g = torch.Generator().manual_seed(3)
    vl = torch.randn(B, S, 16, generator=g)
    is_image = torch.tensor([[True, True, True, False, False]] * B)
    valid = torch.ones(B, S, dtype=torch.bool)
    valid[1, 3:] = False  # sample 1 has no valid text token: its odd blocks attend nothing
    state = torch.randn(B, 6, generator=g)
    prefix = torch.randn(B, H, A, generator=g)
    L = torch.tensor([0, 3, 7])
    offset = torch.tensor([0, 2, 5])
    mask = (torch.arange(H).view(1, H, 1) < L.view(B, 1, 1)).float().expand(B, H, A).clone()
    mask[2, 1, 3] = 0.0
    seed = torch.randn(B, H, A, generator=g)
    t = torch.tensor([0.0, 0.9, 0.3])
    return vl, is_image, valid, state, prefix, mask, L, offset, seed, t


class BatchedHeadTest(unittest.TestCase):
    def check(self, cfg, e):
        torch.manual_seed(0)
        model = DrifOvHead(DrifOvConfig(**cfg))
        vl, is_image, valid, state, prefix, mask, L, offset, seed, t = inputs()
        with torch.no_grad():
            mem = bh.memory_kv(model, vl, is_image, valid)
            y = bh.forward(model, mem, state, prefix, mask, L, offset, seed, t, e=e)
            for i in range(3):
                ref = model(vl[i], is_image[i], valid[i], state[i], e, prefix[i], mask[i],
                            int(L[i]), int(offset[i]), action_seed=seed[i], t=float(t[i]))
                # Batched vs per-sample route: same ops, other GEMM shapes and summation orders
                # (longest dot product ffn_dim); scaled to the chunk (tolerance.py).
                ok, err, bound = close_scaled(y[i], ref, 1e-5, cfg["ffn_dim"])
                self.assertTrue(ok, f"max err {err:.3g} > {bound:.3g}")
        return model

    def test_matches_reference(self):
        self.check(CFG, e=1)

    def test_matches_reference_unconditioned(self):
        self.check(dict(CFG, prefix_conditioning=False), e=0)

    def test_export_round_trip(self):
        model = self.check(CFG, e=0)
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "head.safetensors")
            export_head(model, path)
            back = load_head(path)
        self.assertEqual(back.c, model.c)
        for (n, a), (_, b) in zip(model.state_dict().items(), back.state_dict().items()):
            self.assertTrue(torch.equal(a, b), n)

    def test_dropout_only_in_train_mode(self):
        """Residual dropout (the seed's 0.1): eval mode is deterministic and equals the
        reference forward (which the C++ head mirrors); train mode draws a new mask per call;
        the rate is not part of the exported metadata."""
        cfg = dict(CFG, dropout=0.1)
        torch.manual_seed(0)
        model = DrifOvHead(DrifOvConfig(**cfg))
        self.assertTrue(model.training)  # nn.Module's default: dropout active
        vl, is_image, valid, state, prefix, mask, L, offset, seed, t = inputs()

        def run():
            mem = bh.memory_kv(model, vl, is_image, valid)
            return bh.forward(model, mem, state, prefix, mask, L, offset, seed, t)
        with torch.no_grad():
            model.eval()
            a, b = run(), run()
            ref = model(vl[0], is_image[0], valid[0], state[0], 0, prefix[0], mask[0],
                        int(L[0]), int(offset[0]), action_seed=seed[0], t=float(t[0]))
            r2 = model(vl[0], is_image[0], valid[0], state[0], 0, prefix[0], mask[0],
                       int(L[0]), int(offset[0]), action_seed=seed[0], t=float(t[0]))
            model.train()
            c, d = run(), run()
            r3 = model(vl[0], is_image[0], valid[0], state[0], 0, prefix[0], mask[0],
                       int(L[0]), int(offset[0]), action_seed=seed[0], t=float(t[0]))
        self.assertTrue(torch.equal(a, b))
        self.assertTrue(torch.equal(ref, r2))
        ok, err, bound = close_scaled(a[0], ref, 1e-5, cfg["ffn_dim"])
        self.assertTrue(ok, f"max err {err:.3g} > {bound:.3g}")
        self.assertFalse(torch.equal(c, d))
        self.assertFalse(torch.equal(c, a))
        # Dropout is a perturbation, not a different function: a rate of 0.1 moves the chunk
        # but does not swamp it (loose bound: mean |diff| below the chunk's mean |value|).
        self.assertLess(float((c - a).abs().mean()), float(a.abs().mean()))
        self.assertGreater(float((r3 - ref).abs().max()), 0.0)
        self.assertNotIn("dropout", model.c.metadata())
        with tempfile.TemporaryDirectory() as dd:
            path = os.path.join(dd, "head.safetensors")
            export_head(model, path)
            back = load_head(path)
        self.assertFalse(back.training)
        self.assertEqual(back.c.dropout, 0.0)
        with torch.no_grad():
            mem = bh.memory_kv(back, vl, is_image, valid)
            e = bh.forward(back, mem, state, prefix, mask, L, offset, seed, t)
        self.assertTrue(torch.equal(e, a))


if __name__ == "__main__":
    unittest.main()
