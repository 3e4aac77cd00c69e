"""A batched forward pass over the parameters of tools/reference/drifov_reference.DrifOvHead.

The reference forward takes one sample at a time (it mirrors the C++ head op by op). For
training we need minibatches, so this module evaluates the same parameters, op for op, with
a leading batch axis. test_batched_head.py checks it against the reference forward.
"""
import math

import torch
import torch.nn.functional as F

from drifov_reference import sinusoidal_time


def _attention(q, k, v, n_heads, key_valid=None):
    """[B, Tq, d] x [B, Tk, d] multi-head attention; rows without a valid key give zeros."""
    B, tq, d = q.shape
    tk = k.shape[1]
    hd = d // n_heads
    qh = q.view(B, tq, n_heads, hd).transpose(1, 2)
    kh = k.view(B, tk, n_heads, hd).transpose(1, 2)
    vh = v.view(B, tk, n_heads, hd).transpose(1, 2)
    s = qh @ kh.transpose(-1, -2) / math.sqrt(hd)  # [B, nh, tq, tk]
    if key_valid is not None:
        any_valid = key_valid.any(dim=-1)  # [B]
        s = s.masked_fill(~key_valid.view(B, 1, 1, tk), float("-inf"))
        # A sample with no valid key would give NaN rows: give it zeros, as the reference.
        s = torch.where(any_valid.view(B, 1, 1, 1), s, torch.zeros_like(s))
        p = torch.softmax(s, dim=-1) * any_valid.view(B, 1, 1, 1)
    else:
        p = torch.softmax(s, dim=-1)
    return (p @ vh).transpose(1, 2).reshape(B, tq, d)


def memory_kv(model, vl, is_image, vl_valid):
    """Batched DrifOvHead.memory_kv: vl [B, S, D_vl], masks [B, S]."""
    mem = model.vl_proj(model.vl_norm(vl))
    img_valid = vl_valid & is_image
    txt_valid = vl_valid & ~is_image
    out = []
    for b, blk in enumerate(model.blocks):
        k, v = blk.cross_attn.kv(mem).chunk(2, dim=-1)
        out.append((k, v, img_valid if b % 2 == 0 else txt_valid))
    return out


def forward(model, memory, state, prefix, prefix_mask, L, offset, action_seed, t, e=0):
    """Batched DrifOvHead.forward.

    memory: memory_kv(...) of the batch; state [B, S_d]; prefix, prefix_mask, action_seed
    [B, H, A]; L, offset: long [B]; t: float [B]. Returns A_tilde [B, H, A]."""
    c = model.c
    B = state.shape[0]
    s_tok = model.state_enc(state, e).unsqueeze(1)  # [B, 1, d]
    enc = model.action_enc
    h = enc.l1(action_seed, e)  # [B, H, d]
    tau = sinusoidal_time(t.view(B, 1), enc.d).unsqueeze(1).expand_as(h)
    q = enc.l3(F.silu(enc.l2(torch.cat([h, tau], dim=-1), e)), e)
    if c.prefix_conditioning:
        q = q + model.prefix_enc(prefix_mask * prefix) + model.prefix_mask_emb(prefix_mask)
        q = q + model.overlap_emb(L).unsqueeze(1) + model.offset_emb(offset).unsqueeze(1)
    q = q + model.pos_emb.weight
    x = torch.cat([s_tok, q], dim=1)
    for blk, (k, v, valid) in zip(model.blocks, memory):
        sa = blk.self_attn
        qq, kk, vv = sa.qkv(blk.norm1(x)).chunk(3, dim=-1)
        # blk.drop: the reference's residual-branch dropout (train mode only).
        x = x + blk.drop(sa.out(_attention(qq, kk, vv, sa.nh)))
        ca = blk.cross_attn
        x = x + blk.drop(ca.out(_attention(ca.q(blk.norm2(x)), k, v, ca.nh, valid)))
        x = x + blk.drop(blk.ffn(blk.norm3(x)))
    return model.decoder(model.final_norm(x[:, 1:]), e)
