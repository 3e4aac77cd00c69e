"""PyTorch reference of drift-rt's built-in vision encoder (vision/encoder/, issue 8).

A small ViT-style feature extractor that turns preprocessed camera frames and a task
instruction into the VL tokens the DrifOv head consumes. This module is the source of the
parameter names, the metadata and the tokenizer that the C++ encoder implements; every op
mirrors one C++ op so that goldens can be compared within 1e-4.

Image path, per camera c (frames are normalized CHW float, see preprocess()):
  patches [P, 3*p*p] (flattened (channel, row, col), a conv with kernel = stride = p)
  -> patch_embed (Linear) + pos_emb[P] + cam_emb[c]
  -> n_blocks pre-LN blocks: x += Attn(LN1(x)); x += MLP(LN2(x)), MLP = fc1 -> tanh-GELU -> fc2
  -> final_norm -> adaptive average pooling of the g x g patch grid to k x k tokens
  -> proj (Linear d_model -> vl_dim).
Text path: text_emb[id] + text_pos[t] for the t < n tokens of the instruction, zero and
invalid padding up to max_text_tokens.
Output: tokens [n_cam * image_tokens + max_text_tokens, vl_dim], is_image, valid.
"""
import json
import math
from dataclasses import asdict, dataclass, field

import torch
import torch.nn as nn
import torch.nn.functional as F

FORMAT = "drift-vision-encoder-v1"
PAD, UNK = "<pad>", "<unk>"
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


@dataclass
class EncoderConfig:
    image_size: int = 224
    patch: int = 16
    d_model: int = 128
    n_blocks: int = 2
    n_heads: int = 4
    ffn_dim: int = 256
    image_tokens: int = 4  # per camera; a square k*k with k <= image_size / patch
    vl_dim: int = 64
    max_text_tokens: int = 8
    max_cameras: int = 2  # rows of the camera embedding
    ln_eps: float = 1e-5
    mean: list = field(default_factory=lambda: list(IMAGENET_MEAN))
    std: list = field(default_factory=lambda: list(IMAGENET_STD))
    vocab: list = field(default_factory=lambda: [PAD, UNK])

    @property
    def grid(self):
        return self.image_size // self.patch

    @property
    def pool_side(self):
        return math.isqrt(self.image_tokens)

    def validate(self):
        if self.image_size % self.patch != 0:
            raise ValueError("image_size must be a multiple of patch")
        if self.d_model % self.n_heads != 0:
            raise ValueError("d_model must be divisible by n_heads")
        k = self.pool_side
        if k * k != self.image_tokens or not 1 <= k <= self.grid:
            raise ValueError("image_tokens must be k*k with 1 <= k <= image_size / patch")
        if len(self.mean) != 3 or len(self.std) != 3 or min(self.std) <= 0:
            raise ValueError("mean and std need 3 values, std > 0")
        if len(self.vocab) < 2 or self.vocab[0] != PAD or self.vocab[1] != UNK:
            raise ValueError("vocab must start with <pad>, <unk>")
        if len(set(self.vocab)) != len(self.vocab):
            raise ValueError("vocab words must be unique")
        for w in self.vocab[2:]:
            if split_words(w) != [w.encode("utf-8")] or len(w.encode("utf-8")) > 64:
                raise ValueError(f"vocab word {w!r} is not one lowercase tokenizer word "
                                 "of at most 64 bytes")

    def metadata(self):
        """The safetensors __metadata__: format and the whole config as one JSON string."""
        cfg = asdict(self)
        cfg["mean"] = [float(v) for v in self.mean]
        cfg["std"] = [float(v) for v in self.std]
        return {"format": FORMAT, "config": json.dumps(cfg, separators=(",", ":"))}

    @staticmethod
    def from_metadata(md):
        if md.get("format") != FORMAT:
            raise ValueError(f"not a {FORMAT} file")
        return EncoderConfig(**json.loads(md["config"]))


# ---- tokenizer (identical rules in vision/encoder/tokenizer.cpp) -------------------------

def _is_word_byte(b):
    # ASCII letters and digits, and every byte of a multi-byte UTF-8 sequence (so that a
    # non-ASCII word stays one word); everything else separates words.
    return (48 <= b <= 57) or (65 <= b <= 90) or (97 <= b <= 122) or b >= 0x80


def split_words(text):
    """Lowercase (ASCII only) and split on every byte that is not a word byte."""
    data = text.encode("utf-8") if isinstance(text, str) else bytes(text)
    words, cur = [], bytearray()
    for b in data:
        if _is_word_byte(b):
            cur.append(b + 32 if 65 <= b <= 90 else b)
        elif cur:
            words.append(bytes(cur))
            cur = bytearray()
    if cur:
        words.append(bytes(cur))
    return words


def tokenize(text, vocab, max_text_tokens):
    """Word ids of the first max_text_tokens words; a word not in vocab is <unk> (1)."""
    index = {w.encode("utf-8"): i for i, w in enumerate(vocab) if i >= 2}
    return [index.get(w, 1) for w in split_words(text)[:max_text_tokens]]


def preprocess(rgb_u8_hwc, mean, std):
    """uint8 RGB [H, W, 3] -> normalized float CHW: (v / 255 - mean) / std, in float32."""
    x = torch.as_tensor(rgb_u8_hwc).to(torch.float32).permute(2, 0, 1)
    m = torch.tensor(mean, dtype=torch.float32).view(3, 1, 1)
    s = torch.tensor(std, dtype=torch.float32).view(3, 1, 1)
    return (x / 255.0 - m) / s


# ---- the module ---------------------------------------------------------------------------

def attention(q, k, v, n_heads):
    t, d = q.shape
    hd = d // n_heads
    qh = q.view(t, n_heads, hd).transpose(0, 1)
    kh = k.view(t, n_heads, hd).transpose(0, 1)
    vh = v.view(t, n_heads, hd).transpose(0, 1)
    p = torch.softmax(qh @ kh.transpose(1, 2) / math.sqrt(hd), dim=-1)
    return (p @ vh).transpose(0, 1).reshape(t, d)


class SelfAttention(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.qkv = nn.Linear(c.d_model, 3 * c.d_model)
        self.out = nn.Linear(c.d_model, c.d_model)
        self.nh = c.n_heads

    def forward(self, x):
        q, k, v = self.qkv(x).chunk(3, dim=-1)
        return self.out(attention(q, k, v, self.nh))


class Mlp(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.fc1 = nn.Linear(c.d_model, c.ffn_dim)
        self.fc2 = nn.Linear(c.ffn_dim, c.d_model)

    def forward(self, x):
        return self.fc2(F.gelu(self.fc1(x), approximate="tanh"))


class Block(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.norm1 = nn.LayerNorm(c.d_model, eps=c.ln_eps)
        self.attn = SelfAttention(c)
        self.norm2 = nn.LayerNorm(c.d_model, eps=c.ln_eps)
        self.mlp = Mlp(c)

    def forward(self, x):
        x = x + self.attn(self.norm1(x))
        return x + self.mlp(self.norm2(x))


class VisionEncoder(nn.Module):
    def __init__(self, c: EncoderConfig):
        super().__init__()
        c.validate()
        self.c = c
        p, d = c.patch, c.d_model
        self.patch_embed = nn.Linear(3 * p * p, d)
        self.pos_emb = nn.Embedding(c.grid * c.grid, d)
        self.cam_emb = nn.Embedding(c.max_cameras, d)
        self.blocks = nn.ModuleList([Block(c) for _ in range(c.n_blocks)])
        self.final_norm = nn.LayerNorm(d, eps=c.ln_eps)
        self.proj = nn.Linear(d, c.vl_dim)
        self.text_emb = nn.Embedding(len(c.vocab), c.vl_dim)
        self.text_pos = nn.Embedding(c.max_text_tokens, c.vl_dim)

    def patches(self, img):
        """[3, H, W] -> [P, 3*p*p]: patch (row-major over the grid), flattened (ch, y, x)."""
        p, g = self.c.patch, self.c.grid
        x = img.reshape(3, g, p, g, p).permute(1, 3, 0, 2, 4)
        return x.reshape(g * g, 3 * p * p)

    def encode_image(self, img, cam):
        c = self.c
        x = self.patch_embed(self.patches(img)) + self.pos_emb.weight + self.cam_emb.weight[cam]
        for blk in self.blocks:
            x = blk(x)
        x = self.final_norm(x)
        k = c.pool_side
        grid = x.t().reshape(1, c.d_model, c.grid, c.grid)
        pooled = F.adaptive_avg_pool2d(grid, (k, k)).reshape(c.d_model, k * k).t()
        return self.proj(pooled)  # [k*k, vl_dim], tokens row-major over the pooled grid

    def encode_text(self, text_ids):
        c = self.c
        n = len(text_ids)
        if n > c.max_text_tokens:
            raise ValueError("too many text tokens")
        out = torch.zeros(c.max_text_tokens, c.vl_dim)
        valid = torch.zeros(c.max_text_tokens, dtype=torch.bool)
        if n:
            ids = torch.as_tensor(text_ids, dtype=torch.long)
            out[:n] = self.text_emb(ids) + self.text_pos.weight[:n]
            valid[:n] = True
        return out, valid

    def forward(self, images, text_ids):
        """images [N_cam, 3, H, W] normalized; text_ids list of ints (<= max_text_tokens).
        Returns tokens [N_cam*image_tokens + max_text_tokens, vl_dim], is_image, valid."""
        c = self.c
        img = [self.encode_image(images[i], i) for i in range(images.shape[0])]
        txt, txt_valid = self.encode_text(text_ids)
        tokens = torch.cat(img + [txt], dim=0)
        n_img = images.shape[0] * c.image_tokens
        is_image = torch.zeros(tokens.shape[0], dtype=torch.bool)
        is_image[:n_img] = True
        valid = torch.cat([torch.ones(n_img, dtype=torch.bool), txt_valid])
        return tokens, is_image, valid


def hash_image(cam, size, seed=0):
    """Deterministic pseudo-random uint8 RGB [size, size, 3] from an integer hash, computed
    bit-identically by the C++ tests (tests/unit/vision/encoder/encoder_test_util.cpp) so that
    golden inputs need not be stored."""
    import numpy as np
    i = np.arange(size * size * 3, dtype=np.uint64)
    h = (i + np.uint64(cam * 1000003 + seed * 7919)) * np.uint64(2654435761)
    h = (h ^ (h >> np.uint64(15))) & np.uint64(0xFFFFFFFF)
    h = (h * np.uint64(2246822519)) & np.uint64(0xFFFFFFFF)
    return ((h >> np.uint64(13)) & np.uint64(255)).astype(np.uint8).reshape(size, size, 3)
