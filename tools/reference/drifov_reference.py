"""PyTorch reference of the DrifOv one-step action head.

This module is the source of the parameter names that the C++ head (policy/head/) loads.
It is written for clarity and parity, not speed: every op mirrors one C++ op so that
golden outputs can be compared within 1e-4.
"""
import math
from dataclasses import dataclass, asdict

import torch
import torch.nn as nn
import torch.nn.functional as F


@dataclass
class DrifOvConfig:
    n_blocks: int = 12
    d_model: int = 1024
    n_heads: int = 16
    ffn_dim: int = 4096
    horizon: int = 40
    max_state_dim: int = 132
    max_action_dim: int = 132
    vl_dim: int = 2048
    n_embodiments: int = 32
    state_hidden: int = 1024
    decoder_hidden: int = 1024
    prefix_conditioning: bool = True
    ln_eps: float = 1e-5
    # The largest execution offset (delay, action steps) the head was trained for; -1 = not
    # stated (not written: driftd then falls back to H - 1 with a warning, docs/inference.md).
    max_offset_steps: int = -1
    # Dropout on the attention and feed-forward residual branches while training (the seed:
    # 0.1). Training only: a module in eval() mode, the export and the C++ head ignore it, so
    # it is not written into the metadata. Default 0 keeps older training configs unchanged.
    dropout: float = 0.0

    def metadata(self):
        """The safetensors __metadata__ map (string -> string, as the format requires)."""
        out = {}
        for k, v in asdict(self).items():
            if k == "max_offset_steps" and v < 0:
                continue
            if k == "dropout":
                continue
            if isinstance(v, bool):
                out[k] = "1" if v else "0"
            else:
                out[k] = repr(v) if isinstance(v, float) else str(v)
        out["format"] = "drifov-head-v1"
        return out


class EmbodimentLinear(nn.Module):
    """Per-embodiment linear layer, stored W[E, in, out], b[E, out] (x @ W[e] + b[e])."""

    def __init__(self, n_emb, d_in, d_out):
        super().__init__()
        self.w = nn.Parameter(torch.randn(n_emb, d_in, d_out) / math.sqrt(d_in))
        self.b = nn.Parameter(torch.randn(n_emb, d_out) * 0.02)

    def forward(self, x, e):
        return x @ self.w[e] + self.b[e]


class StateEncoder(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.l1 = EmbodimentLinear(c.n_embodiments, c.max_state_dim, c.state_hidden)
        self.l2 = EmbodimentLinear(c.n_embodiments, c.state_hidden, c.d_model)

    def forward(self, s, e):
        return self.l2(F.relu(self.l1(s, e)), e)


def sinusoidal_time(t, width):
    """tau(t): [sin(t*f_i) || cos(t*f_i)], f_i = 10000^(-i/(width/2))."""
    half = width // 2
    freqs = torch.exp(-math.log(10000.0) * torch.arange(half, dtype=torch.float32) / half)
    args = t * freqs
    return torch.cat([torch.sin(args), torch.cos(args)], dim=-1)


class ActionEncoder(nn.Module):
    """W3_e(swish(W2_e([W1_e(a) || tau(t)])))."""

    def __init__(self, c):
        super().__init__()
        d = c.d_model
        self.l1 = EmbodimentLinear(c.n_embodiments, c.max_action_dim, d)
        self.l2 = EmbodimentLinear(c.n_embodiments, 2 * d, d)
        self.l3 = EmbodimentLinear(c.n_embodiments, d, d)
        self.d = d

    def forward(self, a, t, e):
        h = self.l1(a, e)  # [H, d]
        tau = sinusoidal_time(t, self.d).expand(h.shape[0], self.d)
        return self.l3(F.silu(self.l2(torch.cat([h, tau], dim=-1), e)), e)


class PrefixEncoder(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.fc1 = nn.Linear(c.max_action_dim, c.d_model)
        self.fc2 = nn.Linear(c.d_model, c.d_model)

    def forward(self, p):
        return self.fc2(F.silu(self.fc1(p)))


def attention(q, k, v, n_heads, key_valid=None):
    """Multi-head attention on [Tq, d] x [Tk, d]; rows with no valid key give zeros."""
    tq, d = q.shape
    tk = k.shape[0]
    hd = d // n_heads
    qh = q.view(tq, n_heads, hd).transpose(0, 1)
    kh = k.view(tk, n_heads, hd).transpose(0, 1)
    vh = v.view(tk, n_heads, hd).transpose(0, 1)
    s = qh @ kh.transpose(1, 2) / math.sqrt(hd)  # [nh, tq, tk]
    if key_valid is not None:
        if not bool(key_valid.any()):
            return torch.zeros_like(q)
        s = s.masked_fill(~key_valid.view(1, 1, tk), float("-inf"))
    p = torch.softmax(s, dim=-1)
    return (p @ vh).transpose(0, 1).reshape(tq, d)


class SelfAttention(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.qkv = nn.Linear(c.d_model, 3 * c.d_model)
        self.out = nn.Linear(c.d_model, c.d_model)
        self.nh = c.n_heads

    def forward(self, x):
        q, k, v = self.qkv(x).chunk(3, dim=-1)
        return self.out(attention(q, k, v, self.nh))


class CrossAttention(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.q = nn.Linear(c.d_model, c.d_model)
        self.kv = nn.Linear(c.d_model, 2 * c.d_model)
        self.out = nn.Linear(c.d_model, c.d_model)
        self.nh = c.n_heads

    def memory_kv(self, mem):
        return self.kv(mem).chunk(2, dim=-1)

    def forward(self, x, k, v, mem_valid):
        return self.out(attention(self.q(x), k, v, self.nh, mem_valid))


class FeedForward(nn.Module):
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
        self.self_attn = SelfAttention(c)
        self.norm2 = nn.LayerNorm(c.d_model, eps=c.ln_eps)
        self.cross_attn = CrossAttention(c)
        self.norm3 = nn.LayerNorm(c.d_model, eps=c.ln_eps)
        self.ffn = FeedForward(c)
        self.p_drop = c.dropout

    def drop(self, branch):
        """Dropout on a residual branch (identity in eval mode and when p = 0)."""
        return F.dropout(branch, self.p_drop, self.training) if self.p_drop > 0 else branch

    def forward(self, x, k, v, mem_valid):
        x = x + self.drop(self.self_attn(self.norm1(x)))
        x = x + self.drop(self.cross_attn(self.norm2(x), k, v, mem_valid))
        return x + self.drop(self.ffn(self.norm3(x)))


class Decoder(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.l1 = EmbodimentLinear(c.n_embodiments, c.d_model, c.decoder_hidden)
        self.l2 = EmbodimentLinear(c.n_embodiments, c.decoder_hidden, c.max_action_dim)

    def forward(self, x, e):
        return self.l2(F.relu(self.l1(x, e)), e)


class DrifOvHead(nn.Module):
    """Inputs are in normalized units and padded to max dims (the C++ head normalizes)."""

    def __init__(self, c: DrifOvConfig):
        super().__init__()
        self.c = c
        self.vl_norm = nn.LayerNorm(c.vl_dim, eps=c.ln_eps)
        self.vl_proj = nn.Linear(c.vl_dim, c.d_model)
        self.state_enc = StateEncoder(c)
        self.action_enc = ActionEncoder(c)
        if c.prefix_conditioning:
            self.prefix_enc = PrefixEncoder(c)
            self.prefix_mask_emb = nn.Linear(c.max_action_dim, c.d_model)
            self.overlap_emb = nn.Embedding(c.horizon, c.d_model)
            self.offset_emb = nn.Embedding(c.horizon, c.d_model)
        self.pos_emb = nn.Embedding(c.horizon, c.d_model)
        self.blocks = nn.ModuleList([Block(c) for _ in range(c.n_blocks)])
        self.final_norm = nn.LayerNorm(c.d_model, eps=c.ln_eps)
        self.decoder = Decoder(c)

    def memory_kv(self, vl, is_image, vl_valid):
        """Per-block cross-attention (K, V, key_valid) of one feature frame: the part a
        runtime computes once per frame and reuses while the features are unchanged.
        Block b attends image tokens when b is even and text tokens when b is odd."""
        mem = self.vl_proj(self.vl_norm(vl))
        img_valid = vl_valid & is_image
        txt_valid = vl_valid & ~is_image
        out = []
        for b, blk in enumerate(self.blocks):
            k, v = blk.cross_attn.memory_kv(mem)
            out.append((k, v, img_valid if b % 2 == 0 else txt_valid))
        return out

    def forward(self, vl, is_image, vl_valid, state, e, prefix, prefix_mask, L, offset,
                action_seed=None, t=0.0, memory=None):
        """vl [S, D_vl]; is_image, vl_valid bool [S]; state [max_state_dim];
        prefix, prefix_mask [H, max_action_dim] (mask already includes I[h < L]);
        memory: optional result of memory_kv() for these features (then vl is not read).
        Returns the decoded chunk A_tilde [H, max_action_dim] (before the prefix copy)."""
        c = self.c
        H = c.horizon
        if memory is None:
            memory = self.memory_kv(vl, is_image, vl_valid)
        s_tok = self.state_enc(state, e).view(1, -1)
        if action_seed is None:
            action_seed = torch.zeros(H, c.max_action_dim)
        q = self.action_enc(action_seed, torch.tensor(float(t)), e)
        if c.prefix_conditioning:
            q = q + self.prefix_enc(prefix_mask * prefix) + self.prefix_mask_emb(prefix_mask)
            q = q + self.overlap_emb.weight[L] + self.offset_emb.weight[offset]
        q = q + self.pos_emb.weight
        x = torch.cat([s_tok, q], dim=0)
        for blk, (k, v, valid) in zip(self.blocks, memory):
            x = blk(x, k, v, valid)
        return self.decoder(self.final_norm(x[1:]), e)


def hard_prefix_copy(a_tilde, prefix, mask):
    """A = m * p + (1 - m) * A_tilde, done as a select so committed values are exact."""
    return torch.where(mask > 0, prefix, a_tilde)
