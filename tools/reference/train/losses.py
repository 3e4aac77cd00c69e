"""Loss pieces of the seed report's training objective, in normalized action units.

Equations (seed sections "Inherited Drifting Objective", "Geometry Weighting",
"Overlap-Conditioned Suffix Generation", "Overlap-Aware Training"):

  potential           E_i(a) = 1/2 (a - a*_i)^T (I + M_i) (a - a*_i),  M_i = Diag(m_i)
  geometry_excess     m_{i,d} = ReLU(s^cond_{i,d} / (s^ref_d + eps) - 1), detached
  mask                m_{h,j} = I[h < L] nu_{h,j}
  suffix_mask         omega_{h,j} = nu_{h,j} (1 - m_{h,j})
  suffix_loss         sum omega E_i(A_hat)_{h,j} / sum omega
  boundary terms      on the first generated suffix action (row L), for L > 0

Every chunk tensor is [B, H, A]; the geometry works on the flattened chunk (d = (h, j)).
"""
import torch


def potential_terms(a, a_star, m):
    """Per-coordinate potential 1/2 (1 + m_d) (a_d - a*_d)^2 (same shape as a).
    Summed over coordinates it is E_i(a) of eq. potential (M_i diagonal)."""
    return 0.5 * (1.0 + m) * (a - a_star) ** 2


def potential(a, a_star, m):
    """E_i(a) for each sample: a, a_star, m [B, ...] -> [B]."""
    return potential_terms(a, a_star, m).flatten(1).sum(dim=1)


def observation_features(vl, state):
    """The features the geometry compares: the flattened VL tokens and the normalized state,
    each block scaled to unit norm (the state block keeps its magnitude relative to the
    largest possible normalized state, sqrt(dim)), concatenated and L2-normalized.
    vl [B, S, D], state [B, S_d] -> [B, F]."""
    v = vl.flatten(1)
    v = v / v.norm(dim=1, keepdim=True).clamp_min(1e-12)
    s = state / (state.shape[1] ** 0.5)
    f = torch.cat([v, s], dim=1)
    return f / f.norm(dim=1, keepdim=True).clamp_min(1e-12)


def neighbor_weights(features, exclude_self=True, temperature=1.0, eps=1e-6):
    """w_ij: softmax over j of the row-standardized inner products features_i . features_j.
    With exclude_self the query is not its own neighbour (the IDP equation, j != i): the
    diagonal is left out of the row statistics and gets weight exactly 0."""
    sim = features @ features.t()  # [B, B]
    B = sim.shape[0]
    if exclude_self:
        off = ~torch.eye(B, dtype=torch.bool, device=sim.device)
        n = B - 1
        mean = (sim * off).sum(dim=1, keepdim=True) / n
        var = (((sim - mean) * off) ** 2).sum(dim=1, keepdim=True) / n
        z = (sim - mean) / (var.sqrt() + eps)
        z = z.masked_fill(~off, float("-inf"))
    else:
        mean = sim.mean(dim=1, keepdim=True)
        std = sim.std(dim=1, unbiased=False, keepdim=True)
        z = (sim - mean) / (std + eps)
    return torch.softmax(z / temperature, dim=1)


def conditional_variance(w, actions):
    """v^cond_{i,d} = sum_j w_ij (a*_{j,d} - a*_{i,d})^2 (eq. conditional_variance).
    w [B, B]; actions [B, D] -> [B, D]."""
    diff2 = (actions.unsqueeze(0) - actions.unsqueeze(1)) ** 2  # [i, j, d]
    return torch.einsum("ij,ijd->id", w, diff2)


def precision_scales(var, eps=1e-6, active=None):
    """Normalized precision scales: s = 1 / (var + eps), divided by its mean over the action
    coordinates (last axis), so that s^cond and s^ref are compared by shape, not by the
    overall scale of the variances. active (bool, last axis): the coordinates that mean is
    taken over (None: all); the others keep their unnormalized-by-them value."""
    s = 1.0 / (var + eps)
    if active is None:
        return s / s.mean(dim=-1, keepdim=True)
    a = active.to(s.dtype)
    return s / ((s * a).sum(dim=-1, keepdim=True) / a.sum(dim=-1, keepdim=True).clamp_min(1.0))


def geometry_excess(features, actions, exclude_self=True, ref_var=None, temperature=1.0,
                    eps=1e-6, m_max=None, min_ref_var=None):
    """m_{i,d} = ReLU(s^cond_{i,d} / (s^ref_d + eps) - 1) (eq. geometry_excess), detached.

    features [B, F]; actions [B, D] (flattened expert chunks, normalized units);
    ref_var [D]: reference variance (None: the minibatch variance, as in the seed report;
    pass RunningVariance.value for the dataset-level estimate); m_max optionally caps m.

    min_ref_var (None: off, every coordinate takes part): coordinates whose reference
    variance is at most this are left out of the geometry — m = 0 there (the plain squared
    error) and they do not enter the means that normalize the precision scales. A coordinate
    the demonstrations hold constant (a joint the expert never moves, padding) has
    1 / (0 + eps) = 1e6 precision: left in, it dominates those means, every other
    coordinate's normalized precision collapses towards 0 and m degenerates into the raw
    variance ratio."""
    with torch.no_grad():
        w = neighbor_weights(features, exclude_self, temperature, eps)
        v_cond = conditional_variance(w, actions)
        if ref_var is None:
            ref_var = actions.var(dim=0, unbiased=False)
        active = None if min_ref_var is None else ref_var > min_ref_var
        s_cond = precision_scales(v_cond, eps, active)
        s_ref = precision_scales(ref_var.unsqueeze(0), eps, active)
        m = torch.relu(s_cond / (s_ref + eps) - 1.0)
        if active is not None:
            m = m * active.to(m.dtype)
        if m_max is not None:
            m = m.clamp_max(m_max)
    return m.detach()


class RunningVariance:
    """Dataset-level reference variance: exponential running means of a* and a*^2 over the
    minibatches (initialised from the first one)."""

    def __init__(self, momentum=0.99):
        self.momentum = momentum
        self.mean = None
        self.sq = None

    def update(self, actions):
        with torch.no_grad():
            m, s = actions.mean(dim=0), (actions ** 2).mean(dim=0)
            if self.mean is None:
                self.mean, self.sq = m.clone(), s.clone()
            else:
                k = self.momentum
                self.mean = k * self.mean + (1 - k) * m
                self.sq = k * self.sq + (1 - k) * s
        return self.value

    @property
    def value(self):
        return (self.sq - self.mean ** 2).clamp_min(0.0)


def prefix_mask(valid, L):
    """m_{h,j} = I[h < L] nu_{h,j} (eq. mask). valid [B, H, A] (0/1 floats), L long [B]."""
    H = valid.shape[1]
    rows = (torch.arange(H, device=valid.device).view(1, H) < L.view(-1, 1)).to(valid.dtype)
    return rows.unsqueeze(-1) * valid


def suffix_mask(valid, m):
    """omega_{h,j} = nu_{h,j} (1 - m_{h,j}) (eq. suffix_mask)."""
    return valid * (1.0 - m)


def hard_prefix_copy(a_tilde, prefix, m):
    """A_hat = m p + (1 - m) A_tilde, as a select (committed values exact)."""
    return torch.where(m > 0, prefix, a_tilde)


def suffix_loss(a_hat, a_star, geo, omega):
    """Eq. suffix_loss per sample, averaged over the batch. geo: m of geometry_excess reshaped
    like the chunk (zeros: plain 1/2 squared error, the MSE baseline's potential)."""
    e = potential_terms(a_hat, a_star, geo)
    num = (omega * e).flatten(1).sum(dim=1)
    den = omega.flatten(1).sum(dim=1).clamp_min(1.0)
    return (num / den).mean()


def boundary_terms(a_hat, a_star, valid, L, w_action=1.0, w_velocity=0.1, w_accel=0.0):
    """Continuity terms at the first generated suffix action h = L, for samples with L > 0
    (with no prefix there is no seam). a_hat holds the hard-copied prefix in rows < L, so
    the finite differences use the committed rows:
      action    mean_j nu (A_L - a*_L)^2
      velocity  mean_j nu ((A_L - A_{L-1}) - (a*_L - a*_{L-1}))^2
      accel     mean_j nu ((A_L - 2A_{L-1} + A_{L-2}) - (same for a*))^2   (needs L >= 2)
    Returns the weighted sum averaged over the batch (samples with L = 0 count as 0)."""
    B, H, A = a_hat.shape
    idx = torch.arange(B, device=a_hat.device)
    Lc = L.clamp(1, H - 1)
    nu = valid[idx, Lc]
    cnt = nu.sum(dim=1).clamp_min(1.0)
    row = lambda x, k: x[idx, (Lc - k).clamp_min(0)]
    d0 = row(a_hat, 0) - row(a_star, 0)
    d1 = (row(a_hat, 0) - row(a_hat, 1)) - (row(a_star, 0) - row(a_star, 1))
    total = w_action * (nu * d0 ** 2).sum(1) / cnt + w_velocity * (nu * d1 ** 2).sum(1) / cnt
    if w_accel != 0.0:
        acc = lambda x: row(x, 0) - 2 * row(x, 1) + row(x, 2)
        d2 = acc(a_hat) - acc(a_star)
        total = total + w_accel * (L >= 2).to(d2.dtype) * (nu * d2 ** 2).sum(1) / cnt
    return (total * (L > 0).to(total.dtype)).mean()


def smoothness_terms(a_hat, a_star, omega, w_velocity=0.0, w_accel=0.0):
    """Suffix smoothness (our addition, not in the seed; train.smoothness): the row-to-row
    finite differences of the generated chunk against the expert's, over every difference
    whose last row is generated (the suffix is rows >= L, so a difference across the seam
    uses the committed row, as boundary_terms does at h = L):
      velocity  mean nu ((A_{h+1} - A_h) - (a*_{h+1} - a*_h))^2
      accel     mean nu ((A_{h+2} - 2 A_{h+1} + A_h) - (same for a*))^2
    The potential alone leaves independent per-row errors, whose second differences the
    executor turns into accelerations (x rate^2) that the safety filter then limits.
    a_hat, a_star, omega [B, H, A]; returns the weighted sum averaged over the batch."""
    def term(n, w):
        if w == 0.0:
            return a_hat.new_zeros(())
        d = torch.diff(a_hat, n=n, dim=1) - torch.diff(a_star, n=n, dim=1)
        m = omega[:, n:]
        num = (m * d ** 2).flatten(1).sum(1)
        return w * (num / m.flatten(1).sum(1).clamp_min(1.0)).mean()
    return term(1, w_velocity) + term(2, w_accel)


def sample_overlap(B, H, gen, p_zero=0.2):
    """Overlap L in 0 .. H-1 (L = 0 forced with probability p_zero) and execution offset in
    0 .. L, both long [B]."""
    L = torch.randint(0, H, (B,), generator=gen)
    zero = torch.rand(B, generator=gen) < p_zero
    L = torch.where(zero, torch.zeros_like(L), L)
    offset = (torch.rand(B, generator=gen) * (L + 1).to(torch.float32)).floor().long()
    return L, offset.clamp_max(L)


def perturb_prefix(a_star, gen, prob=0.5, sigma=0.02, clip=0.05):
    """The prefix copied from the expert chunk, perturbed (whole chunk, per sample with
    probability prob) by N(0, sigma^2) noise clipped to [-clip, clip]."""
    B = a_star.shape[0]
    noise = (torch.randn(a_star.shape, generator=gen) * sigma).clamp(-clip, clip)
    on = (torch.rand(B, generator=gen) < prob).to(a_star.dtype).view(B, 1, 1)
    return a_star + on * noise
