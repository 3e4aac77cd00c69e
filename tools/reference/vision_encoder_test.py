"""Unit tests of the vision encoder reference (run by CTest as encoder_reference_python).

    /usr/bin/python3 tools/reference/vision_encoder_test.py
"""
import json
import os
import tempfile
import unittest

import numpy as np
import torch
import torch.nn.functional as F

import vision_encoder as ve
from export_vision_encoder import export_encoder
from make_demo_encoder import DEMO_VOCAB, SMALL, build, read_st
from tolerance import close_scaled

HERE = os.path.dirname(os.path.abspath(__file__))
GOLD = os.path.join(HERE, "goldens", "vision_encoder")


class Tokenizer(unittest.TestCase):
    def test_committed_cases(self):
        # The same file is checked by tests/unit/vision/encoder/tokenizer_test.cpp.
        with open(os.path.join(GOLD, "tokenizer_cases.json")) as f:
            data = json.load(f)
        self.assertEqual(data["vocab"], DEMO_VOCAB)
        for case in data["cases"]:
            self.assertEqual(ve.tokenize(case["text"], data["vocab"], data["max_text_tokens"]),
                             case["ids"], case["text"])

    def test_rules(self):
        vocab = [ve.PAD, ve.UNK, "pick", "red", "cube", "café", "2"]
        t = lambda s: ve.tokenize(s, vocab, 4)
        self.assertEqual(t(""), [])
        self.assertEqual(t(" \t\n.,;!"), [])
        self.assertEqual(t("PICK Red cUBE"), [2, 3, 4])
        self.assertEqual(t("pick,red;cube!"), [2, 3, 4])
        self.assertEqual(t("pick the red cube now"), [2, 1, 3, 4])
        self.assertEqual(t("Café"), [5])
        self.assertEqual(t("CAFÉ"), [1])
        self.assertEqual(t("cube2 2"), [1, 6])
        self.assertEqual(t("red_cube"), [3, 4])
        self.assertEqual(t("x" * 1000 + " red"), [1, 3])
        self.assertEqual(t("<pad> <unk>"), [1, 1])

    def test_bad_vocab(self):
        for vocab in ([ve.UNK, ve.PAD], [ve.PAD, ve.UNK, "a", "a"], [ve.PAD, ve.UNK, "Red"],
                      [ve.PAD, ve.UNK, "two words"], [ve.PAD, ve.UNK, "a" * 65]):
            with self.assertRaises(ValueError):
                ve.EncoderConfig(vocab=vocab).validate()


class Module(unittest.TestCase):
    def setUp(self):
        torch.manual_seed(0)
        self.cfg = ve.EncoderConfig(image_tokens=9, **SMALL)
        self.model = build(self.cfg, seed=3, ln_random=True)

    def test_patch_embed_is_a_strided_conv(self):
        img = torch.randn(3, 32, 32)
        p, d = self.cfg.patch, self.cfg.d_model
        w = self.model.patch_embed.weight.view(d, 3, p, p)
        conv = F.conv2d(img[None], w, self.model.patch_embed.bias, stride=p)  # [1, d, g, g]
        lin = self.model.patch_embed(self.model.patches(img))  # [P, d]
        # Two kernels (GEMM vs convolution) sum 3 * p * p products in different orders.
        ok, err, bound = close_scaled(lin, conv[0].reshape(d, -1).t(), 1e-5, 3 * p * p)
        self.assertTrue(ok, f"max err {err:.3g} > {bound:.3g}")

    def test_output_layout(self):
        imgs = torch.randn(2, 3, 32, 32)
        tok, is_image, valid = self.model(imgs, [2, 3])
        n_img = 2 * self.cfg.image_tokens
        self.assertEqual(tuple(tok.shape), (n_img + self.cfg.max_text_tokens, self.cfg.vl_dim))
        self.assertTrue(bool(is_image[:n_img].all()) and not bool(is_image[n_img:].any()))
        self.assertEqual(valid.tolist(), [True] * (n_img + 2) + [False] * 3)
        self.assertTrue(bool((tok[n_img + 2:] == 0).all()))
        # Cameras are independent except for their camera embedding.
        tok1, _, _ = self.model(imgs[:1], [2, 3])
        torch.testing.assert_close(tok1[:self.cfg.image_tokens], tok[:self.cfg.image_tokens])

    def test_pool_keep_all_is_identity(self):
        cfg = ve.EncoderConfig(image_tokens=16, **SMALL)
        m = build(cfg, seed=4, ln_random=True)
        img = torch.randn(3, 32, 32)
        x = m.patch_embed(m.patches(img)) + m.pos_emb.weight + m.cam_emb.weight[0]
        for blk in m.blocks:
            x = blk(x)
        torch.testing.assert_close(m.encode_image(img, 0), m.proj(m.final_norm(x)))

    def test_export_round_trip(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "enc.safetensors")
            export_encoder(self.model, path)
            md, tensors = read_st(path)
            self.assertEqual(md["format"], ve.FORMAT)
            cfg = ve.EncoderConfig.from_metadata(md)
            self.assertEqual(cfg, self.cfg)
            sd = self.model.state_dict()
            self.assertEqual(set(tensors), set(sd))
            for k, v in sd.items():
                np.testing.assert_array_equal(tensors[k], v.numpy())

    def test_hash_image_is_stable(self):
        # Pinned values: tests/unit/vision/encoder/encoder_test_util.cpp computes the same hash
        # (and encoder_tokenizer_test pins the same 8 bytes on the C++ side).
        img = ve.hash_image(1, 4, 2)
        self.assertEqual(img.shape, (4, 4, 3))
        self.assertEqual(img.reshape(-1)[:8].tolist(), [254, 79, 255, 166, 68, 48, 12, 248])
        self.assertEqual(img.dtype, np.uint8)
        np.testing.assert_array_equal(img, ve.hash_image(1, 4, 2))
        self.assertFalse(np.array_equal(img, ve.hash_image(0, 4, 2)))

    def test_preprocess(self):
        rgb = np.zeros((2, 2, 3), dtype=np.uint8)
        rgb[0, 0, 0] = 255
        x = ve.preprocess(rgb, ve.IMAGENET_MEAN, ve.IMAGENET_STD)
        self.assertEqual(tuple(x.shape), (3, 2, 2))
        self.assertAlmostEqual(float(x[0, 0, 0]), (1 - 0.485) / 0.229, places=5)
        self.assertAlmostEqual(float(x[2, 1, 1]), -0.406 / 0.225, places=5)


if __name__ == "__main__":
    unittest.main()
