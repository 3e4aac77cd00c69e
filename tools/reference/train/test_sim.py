"""Simulator port, sim features and expert against hand-computed values."""
import math
import os
import sys
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from expert import Expert, SceneSpec, generate_episodes, min_jerk  # noqa: E402
from sim_dynamics import SimArm, load_robot_params, step_joint  # noqa: E402
from sim_features import sim_tokens  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
PARAMS = load_robot_params(os.path.join(REPO, "config", "sim.yaml"))
GOALS = [[0.8, -0.2, 0.6, -0.9, 0.5, 0.3], [0.2, 0.4, 1.4, -0.2, -0.6, -0.5],
         [-0.7, -0.1, 0.5, 0.4, 0.3, 0.6], [0.0, -0.5, 1.0, -0.5, 0.0, 0.0]]


class DynamicsTest(unittest.TestCase):
    def test_config_values(self):
        p = PARAMS
        self.assertEqual(p.joints, 6)
        self.assertEqual(p.kp[0], 120.0)
        self.assertEqual(p.emax[5], 10.0)
        self.assertEqual((p.action_hz, p.ticks_per_step, p.substeps), (50.0, 20, 4))
        self.assertEqual(p.command_latency_ticks, 1)
        self.assertAlmostEqual(p.motor_dt, 0.001)

    def test_one_substep(self):
        # Joint 0: tau = 12 Nm, J = 0.05, b = 0.05, qd = 0: qdd = 240; h = 0.25 ms:
        # qd' = 0.06, q' = 0.06 * 0.00025 = 1.5e-5 (semi-implicit Euler).
        q = np.zeros(6)
        qd = np.zeros(6)
        tau = np.array([12.0, 100.0, 0, 0, 0, 0])
        nq, nqd, t = step_joint(PARAMS, q, qd, tau, 0.00025)
        self.assertAlmostEqual(nqd[0], 0.06, places=12)
        self.assertAlmostEqual(nq[0], 1.5e-5, places=15)
        self.assertEqual(t[1], 60.0)  # saturated to effort_limit
        self.assertAlmostEqual(nqd[1], 60.0 / 0.05 * 0.00025, places=12)
        # Damping with velocity 1 rad/s and zero torque: qdd = -0.05 / 0.05 = -1.
        nq, nqd, _ = step_joint(PARAMS, q, np.ones(6), np.zeros(6), 0.001)
        self.assertAlmostEqual(nqd[2], 1.0 - 0.001, places=12)

    def test_hard_stop(self):
        q = PARAMS.pmax - 1e-4
        nq, nqd, _ = step_joint(PARAMS, q, np.full(6, 1.0), np.zeros(6), 0.001)
        self.assertTrue(np.all(nq == PARAMS.pmax))
        self.assertTrue(np.all(nqd == 0.0))

    def test_latency_and_tracking(self):
        p = PARAMS
        arm = SimArm(p, 1, seed=0, q0=np.zeros(6))
        arm.p = p.__class__(**{**p.__dict__, "position_noise": 0.0, "velocity_noise": 0.0})
        # A 0.1 rad minimum-jerk move over 1 s (50 rows), then 0.5 s of holding.
        rows = 0.1 * min_jerk(np.arange(76) / 50.0)
        row = lambda k: np.full((1, 6), rows[min(k, 75)])
        arm.run_step(row(0), row(1))
        self.assertEqual(arm.ticks, 20)
        err = 0.0
        for k in range(1, 75):
            arm.run_step(row(k), row(k + 1))
            err = max(err, float(np.max(np.abs(arm.q - row(k + 1)))))
        self.assertLess(err, 0.01)  # PD with velocity feed-forward tracks the rows closely
        self.assertLess(np.max(np.abs(arm.q - 0.1)), 1e-3)

    def test_filter_plans_the_stop(self):
        # rt/safety_filter.cpp (fa817e4): filter at 0 moving at 0.1 rad/s, target 2e-4 ahead
        # with zero velocity, dt = 1 ms, amax = 20 (joint 0): rate 0.2 -> v_stop =
        # sqrt(2 * 20 * 2e-4) = 0.08944; acceleration cap [0.08, 0.12] -> v = 0.08944.
        # The earlier port (acceleration cap only) gives 0.12.
        for plan_stop, want in ((True, math.sqrt(2 * 20 * 2e-4)), (False, 0.12)):
            arm = SimArm(PARAMS, 1, seed=0, q0=np.zeros(6), plan_stop=plan_stop)
            arm.f_pos = np.zeros((1, 6))
            arm.f_vel = np.full((1, 6), 0.1)
            pos, vel = arm._filter(np.full((1, 6), 2e-4), np.zeros((1, 6)))
            self.assertAlmostEqual(float(arm.f_vel[0, 0]), want, places=9)
            self.assertAlmostEqual(float(pos[0, 0]), want * 0.001, places=12)


class FeaturesTest(unittest.TestCase):
    def test_values(self):
        g = np.array(GOALS[0])
        tok, is_img, valid = sim_tokens(g, vl_dim=8, task_id=0)
        self.assertEqual(tok.shape, (6, 8))
        self.assertEqual(tok.dtype, np.float32)
        self.assertEqual(is_img.tolist(), [True] * 4 + [False] * 2)
        self.assertTrue(valid.all())
        # Image token 1, coordinate 3: n = 1 * 8 + 3 = 11.
        n1 = 12.0
        u = [math.sin(12.9898 * n1 + 78.233 * (j + 1)) for j in range(6)]
        f = 0.5 + 1.5 * (0.5 + 0.5 * math.sin(4.1414 * n1))
        phi = 3.14159265 * math.sin(2.7183 * n1)
        want = math.cos(f * sum(uj * gj for uj, gj in zip(u, g)) + phi)
        self.assertAlmostEqual(float(tok[1, 3]), want, places=6)
        # Text token 1 (row 5), coordinate 2, task 3: sin(0.5 * 4 * 3 + 1.3 * 2).
        tok3, _, _ = sim_tokens(g, vl_dim=8, task_id=3)
        self.assertAlmostEqual(float(tok3[5, 2]), math.sin(6.0 + 2.6), places=6)
        # Deterministic, and different goals give different image tokens.
        self.assertTrue(np.array_equal(tok, sim_tokens(g, 8)[0]))
        self.assertGreater(np.abs(tok[:4] - sim_tokens(np.array(GOALS[1]), 8)[0][:4]).max(), 0.1)


class ExpertTest(unittest.TestCase):
    spec = SceneSpec(goals=np.array(GOALS), goal_tolerance=0.05, goal_hold_s=0.3)

    def test_min_jerk(self):
        self.assertEqual(min_jerk(np.array([0.0, 0.5, 1.0, 2.0])).tolist(), [0.0, 0.5, 1.0, 1.0])

    def test_two_routes_avoid_midpoint(self):
        rng = np.random.default_rng(0)
        ex = Expert(self.spec, PARAMS, 64, rng)
        q = np.tile(self.spec.goals[-1], (64, 1))
        ex.start_segments(np.ones(64, bool), q, np.tile(self.spec.goals[0], (64, 1)), 0)
        plan = ex.plan(np.arange(0, 400))
        self.assertTrue(np.allclose(plan[:, 0], q))
        self.assertTrue(np.allclose(plan[:, -1], self.spec.goals[0]))
        c = self.spec.keepout_centers()[0]
        dist = np.linalg.norm(plan - c, axis=-1).min(axis=1)
        self.assertGreater(dist.min(), self.spec.keepout_radius)
        # Both routes occur, and their mean (the straight path) crosses the keep-out zone.
        mid = int(ex.T[0] / 2)  # sigma = 1/2: the detour is +-delta n
        self.assertAlmostEqual(np.linalg.norm(plan[0, mid] - c), 0.4, delta=0.01)
        signs = np.sign((plan[:, mid] - c) @ (plan[0, mid] - c))
        self.assertTrue((signs > 0).any() and (signs < 0).any())
        mean = 0.5 * (plan[signs > 0][0] + plan[signs < 0][0])
        self.assertLess(np.linalg.norm(mean - c, axis=-1).min(), self.spec.keepout_radius)

    def test_episodes_reach_goals(self):
        d = generate_episodes(self.spec, PARAMS, 4, 300, 40, seed=3)
        self.assertTrue(np.all(d["reached"] >= 1))
        self.assertTrue(np.all(d["keepout_hits"] == 0))
        self.assertEqual(d["chunk"].shape, (4, 300, 40, 6))
        # Row 0 of each chunk is the executed target of the step.
        self.assertTrue(np.array_equal(d["chunk"][:, :, 0], d["action"]))


if __name__ == "__main__":
    unittest.main()
