"""Loss pieces against values computed by hand (run by CTest: train_losses)."""
import math
import os
import sys
import unittest

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import losses as L  # noqa: E402

SIG = lambda x: 1.0 / (1.0 + math.exp(-x))  # noqa: E731


class PotentialTest(unittest.TestCase):
    def test_quadratic_with_geometry(self):
        # a - a* = (1, 2), m = (0, 1): E = 1/2 (1 * 1^2 + 2 * 2^2) = 4.5
        a = torch.tensor([[1.0, 2.0]])
        a_star = torch.zeros(1, 2)
        m = torch.tensor([[0.0, 1.0]])
        self.assertAlmostEqual(float(L.potential(a, a_star, m)[0]), 4.5, places=6)
        # correction -grad E = (I + M)(a* - a) = (-1, -4)
        a.requires_grad_(True)
        L.potential(a, a_star, m).sum().backward()
        self.assertEqual(a.grad.tolist(), [[1.0, 4.0]])

    def test_zero_at_expert(self):
        a = torch.tensor([[0.3, -0.7]])
        self.assertEqual(float(L.potential(a, a.clone(), torch.ones(1, 2))[0]), 0.0)


class GeometryTest(unittest.TestCase):
    # Three samples: features (1,0), (0,1), (1,0); actions (0,0), (2,1), (1,0).
    F = torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    A = torch.tensor([[0.0, 0.0], [2.0, 1.0], [1.0, 0.0]])

    @staticmethod
    def hand_m(w):
        """Hand evaluation of eq. conditional_variance / geometry_excess for weights w."""
        A = GeometryTest.A.tolist()
        eps = 1e-6
        # Reference variance (population) of each coordinate: coord 0 {0,2,1} -> 2/3,
        # coord 1 {0,1,0} -> 2/9.
        v_ref = [2.0 / 3.0, 2.0 / 9.0]
        s_ref = [1.0 / (v + eps) for v in v_ref]
        s_ref = [s / (sum(s_ref) / 2) for s in s_ref]
        out = []
        for i in range(3):
            v = [sum(w[i][j] * (A[j][d] - A[i][d]) ** 2 for j in range(3)) for d in range(2)]
            s = [1.0 / (x + eps) for x in v]
            s = [x / (sum(s) / 2) for x in s]
            out.append([max(0.0, s[d] / (s_ref[d] + eps) - 1.0) for d in range(2)])
        return out

    def test_excluding_self(self):
        # Row 0: neighbours 1, 2 with similarities 0, 1 -> standardized -1, +1 -> softmax
        # weights sigmoid(-2), sigmoid(2). Row 1: both similarities 0 -> weights 1/2, 1/2.
        # Row 2: neighbours 0, 1 with similarities 1, 0 -> sigmoid(2), sigmoid(-2).
        w = [[0.0, SIG(-2), SIG(2)], [0.5, 0.0, 0.5], [SIG(2), SIG(-2), 0.0]]
        got_w = L.neighbor_weights(self.F, exclude_self=True)
        for i in range(3):
            self.assertEqual(float(got_w[i, i]), 0.0)
            for j in range(3):
                self.assertAlmostEqual(float(got_w[i, j]), w[i][j], places=5)
        m = L.geometry_excess(self.F, self.A, exclude_self=True)
        for i, row in enumerate(self.hand_m(w)):
            for d, v in enumerate(row):
                self.assertAlmostEqual(float(m[i, d]), v, places=4, msg=f"m[{i},{d}]")
        # Sample 0: v_cond = (4 s(-2) + s(2), s(-2)) = (1.357608, 0.119203); normalized
        # precisions (0.161433, 1.838567) vs reference (0.5, 1.5): m = (0, 0.225711).
        self.assertAlmostEqual(float(m[0, 0]), 0.0, places=6)
        self.assertAlmostEqual(float(m[0, 1]), 0.225711, places=4)

    def test_including_self(self):
        # Row 0 over all three: similarities (1, 0, 1), mean 2/3, std sqrt(2)/3 ->
        # standardized (1/sqrt2, -sqrt2, 1/sqrt2). Row 1: (0, 1, 0) -> (-1/sqrt2, sqrt2,
        # -1/sqrt2). Row 2 like row 0.
        r2 = math.sqrt(2.0)
        e_hi, e_lo = math.exp(1 / r2), math.exp(-r2)
        z0 = 2 * e_hi + e_lo
        row0 = [e_hi / z0, e_lo / z0, e_hi / z0]
        z1 = 2 * math.exp(-1 / r2) + math.exp(r2)
        row1 = [math.exp(-1 / r2) / z1, math.exp(r2) / z1, math.exp(-1 / r2) / z1]
        w = [row0, row1, row0]
        got_w = L.neighbor_weights(self.F, exclude_self=False)
        for i in range(3):
            for j in range(3):
                self.assertAlmostEqual(float(got_w[i, j]), w[i][j], places=5)
        m = L.geometry_excess(self.F, self.A, exclude_self=False)
        for i, row in enumerate(self.hand_m(w)):
            for d, v in enumerate(row):
                self.assertAlmostEqual(float(m[i, d]), v, places=4, msg=f"m[{i},{d}]")
        # The self weight changes the answer: sample 1's excess differs from the excluded one.
        m_ex = L.geometry_excess(self.F, self.A, exclude_self=True)
        self.assertGreater(float((m - m_ex).abs().max()), 1e-2)

    def test_detached_and_reference_override(self):
        A = self.A.clone().requires_grad_(True)
        m = L.geometry_excess(self.F, A)
        self.assertFalse(m.requires_grad)
        # With a reference variance equal to the minibatch one the result is unchanged.
        ref = torch.tensor([2.0 / 3.0, 2.0 / 9.0])
        m2 = L.geometry_excess(self.F, self.A, ref_var=ref)
        self.assertTrue(torch.allclose(m, m2, atol=1e-5))

    def test_constant_coordinate_left_out(self):
        # A third coordinate that every sample holds at 0.25 (a joint the expert never moves)
        # and a fourth held at 0 (padding): with min_ref_var they get m = 0 and the first two
        # coordinates get exactly the hand values of the two-coordinate problem.
        A4 = torch.cat([self.A, torch.full((3, 1), 0.25), torch.zeros(3, 1)], dim=1)
        w = [[0.0, SIG(-2), SIG(2)], [0.5, 0.0, 0.5], [SIG(2), SIG(-2), 0.0]]
        m = L.geometry_excess(self.F, A4, exclude_self=True, min_ref_var=1e-8)
        for i, row in enumerate(self.hand_m(w)):
            for d, v in enumerate(row):
                self.assertAlmostEqual(float(m[i, d]), v, places=4, msg=f"m[{i},{d}]")
            self.assertEqual(float(m[i, 2]), 0.0)
            self.assertEqual(float(m[i, 3]), 0.0)
        # Left in, the constant coordinates' precision 1/eps dominates the normalizing means:
        # the informative coordinates' normalized precisions collapse to ~1e-5 and m becomes
        # the raw variance ratio, damped by the eps of the ratio. Sample 0, coordinate 1, by
        # hand: v_cond = (4 s(-2) + s(2), s(-2), 0, 0), v_ref = (2/3, 2/9, 0, 0).
        eps = 1e-6
        vc = [4 * SIG(-2) + SIG(2), SIG(-2), 0.0, 0.0]
        vr = [2.0 / 3.0, 2.0 / 9.0, 0.0, 0.0]
        sc = [1 / (v + eps) for v in vc]
        sr = [1 / (v + eps) for v in vr]
        want = (sc[1] / (sum(sc) / 4)) / (sr[1] / (sum(sr) / 4) + eps) - 1.0
        m_all = L.geometry_excess(self.F, A4, exclude_self=True)
        self.assertAlmostEqual(float(m_all[0, 1]), want, places=3)
        self.assertGreater(float(m_all[0, 1]), 2.0 * float(m[0, 1]))
        # A running reference variance with a zero coordinate is treated the same way.
        ref = torch.tensor([2.0 / 3.0, 2.0 / 9.0, 0.0, 0.0])
        m_ref = L.geometry_excess(self.F, A4, exclude_self=True, ref_var=ref, min_ref_var=1e-8)
        self.assertTrue(torch.allclose(m, m_ref, atol=1e-5))

    def test_precision_scales_active_mean(self):
        # s = 1 / var = (1, 0.5, 1e6); over the active coordinates (the first two) the mean
        # is 0.75, so the normalized scales are (4/3, 2/3, 1e6 / 0.75).
        var = torch.tensor([[1.0, 2.0, 0.0]])
        s = L.precision_scales(var, eps=1e-6, active=torch.tensor([True, True, False]))
        self.assertAlmostEqual(float(s[0, 0]), (1 / (1 + 1e-6)) / 0.75, places=5)
        self.assertAlmostEqual(float(s[0, 1]), (1 / (2 + 1e-6)) / 0.75, places=5)

    def test_running_variance(self):
        rv = L.RunningVariance(momentum=0.5)
        rv.update(torch.tensor([[0.0], [2.0]]))  # mean 1, E[x^2] 2 -> var 1
        self.assertAlmostEqual(float(rv.value[0]), 1.0, places=6)
        rv.update(torch.tensor([[4.0], [4.0]]))  # mean 2.5, E[x^2] 9 -> var 2.75
        self.assertAlmostEqual(float(rv.value[0]), 9.0 - 2.5 ** 2, places=6)


class SuffixTest(unittest.TestCase):
    valid = torch.tensor([[[1.0, 1.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]])

    def test_masks(self):
        m = L.prefix_mask(self.valid, torch.tensor([2]))
        self.assertEqual(m[0].tolist(), [[1, 1], [1, 0], [0, 0], [0, 0]])
        omega = L.suffix_mask(self.valid, m)
        self.assertEqual(omega[0].tolist(), [[0, 0], [0, 0], [1, 1], [0, 1]])
        m0 = L.prefix_mask(self.valid, torch.tensor([0]))
        self.assertEqual(L.suffix_mask(self.valid, m0).tolist(), self.valid.tolist())

    def test_suffix_loss(self):
        m = L.prefix_mask(self.valid, torch.tensor([2]))
        omega = L.suffix_mask(self.valid, m)
        a_star = torch.zeros(1, 4, 2)
        a_hat = torch.ones(1, 4, 2)
        a_hat[0, 0, 0] = 100.0  # a prefix coordinate: outside the loss
        geo = torch.zeros(1, 4, 2)
        geo[0, 2, 1] = 3.0  # (1 + 3) * 1/2 on that coordinate
        # omega selects (2,0), (2,1), (3,1): (0.5 + 2.0 + 0.5) / 3 = 1.0
        self.assertAlmostEqual(float(L.suffix_loss(a_hat, a_star, geo, omega)), 1.0, places=6)

    def test_hard_copy_exact(self):
        m = L.prefix_mask(self.valid, torch.tensor([2]))
        p = torch.full((1, 4, 2), 0.1234567)
        out = L.hard_prefix_copy(torch.zeros(1, 4, 2), p, m)
        self.assertEqual(out[0, 0, 0].item(), p[0, 0, 0].item())
        self.assertEqual(out[0, 1, 1].item(), 0.0)  # invalid coordinate is not copied


class BoundaryTest(unittest.TestCase):
    def test_terms(self):
        # Sample 0: L = 2, a* = 0 1 2 3, A = 0 1.5 3 9 (rows < 2 are the committed prefix).
        # action (3 - 2)^2 = 1; velocity ((3 - 1.5) - (2 - 1))^2 = 0.25 -> 0.1 * 0.25.
        # Sample 1: L = 0 -> no seam, contributes 0. Mean over the batch: 1.025 / 2.
        a_star = torch.tensor([[0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 2.0, 3.0]]).unsqueeze(-1)
        a_hat = torch.tensor([[0.0, 1.5, 3.0, 9.0], [5.0, 5.0, 5.0, 5.0]]).unsqueeze(-1)
        valid = torch.ones(2, 4, 1)
        Lb = torch.tensor([2, 0])
        got = L.boundary_terms(a_hat, a_star, valid, Lb, 1.0, 0.1, 0.0)
        self.assertAlmostEqual(float(got), 1.025 / 2, places=6)
        # Acceleration: (3 - 2*1.5 + 0) - (2 - 2 + 0) = 0 here; with A_2 = 3.5 it is 0.5.
        a_hat[0, 2, 0] = 3.5
        got = L.boundary_terms(a_hat[:1], a_star[:1], valid[:1], Lb[:1], 0.0, 0.0, 2.0)
        self.assertAlmostEqual(float(got), 2.0 * 0.25, places=6)
        # Invalid coordinates are left out of the boundary terms.
        valid[0, 2, 0] = 0.0
        self.assertEqual(float(L.boundary_terms(a_hat, a_star, valid, Lb)), 0.0)


class SmoothnessTest(unittest.TestCase):
    def test_suffix_differences_by_hand(self):
        # One sample, H = 4, one coordinate; prefix L = 1 (row 0 committed), expert linear.
        a_star = torch.tensor([[[0.0], [1.0], [2.0], [3.0]]])
        a_hat = torch.tensor([[[0.0], [1.5], [2.0], [3.5]]])
        omega = torch.tensor([[[0.0], [1.0], [1.0], [1.0]]])
        # velocity differences (a_hat - a_star): 0.5, -0.5, 0.5 on the three transitions,
        # all ending on a generated row: mean 0.25. accel: -1, 1: mean 1.
        self.assertAlmostEqual(float(L.smoothness_terms(a_hat, a_star, omega, 1.0, 0.0)), 0.25)
        self.assertAlmostEqual(float(L.smoothness_terms(a_hat, a_star, omega, 0.0, 1.0)), 1.0)
        self.assertAlmostEqual(float(L.smoothness_terms(a_hat, a_star, omega, 2.0, 3.0)),
                               3.5, places=6)
        # With L = 3 only the last transition (and the last accel) ends on a generated row.
        omega3 = torch.tensor([[[0.0], [0.0], [0.0], [1.0]]])
        self.assertAlmostEqual(float(L.smoothness_terms(a_hat, a_star, omega3, 1.0, 0.0)), 0.25)
        self.assertAlmostEqual(float(L.smoothness_terms(a_hat, a_star, omega3, 0.0, 1.0)), 1.0)
        # A chunk that is the expert's plus a constant offset (exact in binary) has the expert's differences.
        self.assertEqual(float(L.smoothness_terms(a_star + 0.5, a_star, omega, 1.0, 1.0)), 0.0)
        self.assertEqual(float(L.smoothness_terms(a_hat, a_star, omega, 0.0, 0.0)), 0.0)


class OverlapSamplingTest(unittest.TestCase):
    def test_ranges_and_zero_probability(self):
        g = torch.Generator().manual_seed(0)
        H, B = 40, 200000
        Lb, off = L.sample_overlap(B, H, g, p_zero=0.2)
        self.assertEqual(int(Lb.min()), 0)
        self.assertEqual(int(Lb.max()), H - 1)
        self.assertTrue(bool((off >= 0).all()) and bool((off <= Lb).all()))
        # P(L = 0) = 0.2 + 0.8 / 40 = 0.22
        self.assertAlmostEqual(float((Lb == 0).float().mean()), 0.22, delta=0.005)
        # offset uniform on 0..L: for L = 1 half of them are 1
        sel = Lb == 1
        self.assertAlmostEqual(float(off[sel].float().mean()), 0.5, delta=0.03)

    def test_perturbation(self):
        g = torch.Generator().manual_seed(1)
        a = torch.zeros(4000, 5, 3)
        p = L.perturb_prefix(a, g, prob=0.5, sigma=0.02, clip=0.05)
        self.assertLessEqual(float(p.abs().max()), float(torch.tensor(0.05)))  # float32 0.05
        changed = (p.flatten(1).abs().sum(1) > 0).float().mean()
        self.assertAlmostEqual(float(changed), 0.5, delta=0.03)
        noisy = p[p.flatten(1).abs().sum(1) > 0]
        self.assertAlmostEqual(float(noisy.std()), 0.02, delta=0.002)


if __name__ == "__main__":
    unittest.main()
