"""Scene, scripted expert and demonstration episodes on the simulated arm.

Scene (as docs/sim_features.md defines it for driftd): a cyclic list of goals, a tolerance
(rad, max over joints) and a hold time; the scene advances to the next goal once the
measured joint positions have stayed within the tolerance of the current goal for the hold
time.

Expert: for the segment towards goal g, planned from the measured start position q_s when
the goal becomes current, the reference is
    q(sigma) = q_s + sigma (g - q_s) + s * delta * n * sin(pi sigma)
with sigma the minimum-jerk profile over the segment's duration T, n a unit direction
orthogonal to (g - q_s) and s = +1 or -1 drawn at random per segment: two valid via-point
routes around the midpoint of the straight path. The demonstrations are therefore
multimodal at the start of every segment (same observation, two different chunks), and
their average (the straight path) runs through the midpoint, which the evaluation treats
as a keep-out zone of radius `keepout_radius` around (g_prev + g) / 2.

The action of step k is the expert's position target for step k; the action chunk of step
k (the training label) is the expert's current plan for steps k .. k+H-1 (rows past the end
of the segment hold the goal): the expert's intent given the current goal only, which is
what the observation shows.
"""
from dataclasses import dataclass

import numpy as np

from sim_dynamics import SimArm

# The fixed direction that picks the detour plane of every segment (made orthogonal to the
# segment's straight path by Gram-Schmidt).
_ROUTE_AXIS = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])


@dataclass
class SceneSpec:
    goals: np.ndarray        # [G, J] rad
    goal_tolerance: float    # rad, max over joints
    goal_hold_s: float
    task_id: int = 0
    route_offset: float = 0.4     # delta, rad (norm of the detour at the midpoint)
    speed_fraction: float = 0.5   # peak joint speed of the reference / velocity limit
    min_duration_s: float = 1.0
    keepout_radius: float = 0.2   # rad (Euclidean in joint space)
    start_noise: float = 0.05     # std of the initial pose around the last goal, rad

    @staticmethod
    def from_dict(d):
        d = dict(d)
        d["goals"] = np.array(d["goals"], dtype=float)
        return SceneSpec(**d)

    def keepout_centers(self):
        """Centre of the keep-out zone of the segment towards goal i: (g[i-1] + g[i]) / 2."""
        return 0.5 * (np.roll(self.goals, 1, axis=0) + self.goals)


def min_jerk(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


def route_direction(delta):
    """Unit vector orthogonal to each row of delta [B, J]."""
    d = delta / np.maximum(np.linalg.norm(delta, axis=-1, keepdims=True), 1e-9)
    w = _ROUTE_AXIS[: delta.shape[-1]]
    n = w - (d @ w)[:, None] * d
    return n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-9)


class SceneTracker:
    """Batched scene state (goal index, hold timer) and the evaluation's bookkeeping
    (goals reached, keep-out entries)."""

    def __init__(self, spec: SceneSpec, batch, action_hz):
        self.spec = spec
        self.goal_idx = np.zeros(batch, dtype=int)
        self.hold_steps = np.zeros(batch, dtype=int)
        self.reached = np.zeros(batch, dtype=int)      # goals reached so far
        self.keepout_hits = np.zeros(batch, dtype=int)  # steps spent inside a keep-out zone
        self.keepout_segments = np.zeros(batch, dtype=int)  # finished segments that entered one
        self.seg_hit = np.zeros(batch, dtype=bool)
        self.hold_needed = int(round(spec.goal_hold_s * action_hz))
        self.centers = spec.keepout_centers()

    def goal(self):
        return self.spec.goals[self.goal_idx]

    def update(self, q):
        """Called once per action step with the measured positions; returns the mask of
        episodes whose goal advanced at this step."""
        inside = np.max(np.abs(q - self.goal()), axis=-1) <= self.spec.goal_tolerance
        self.hold_steps = np.where(inside, self.hold_steps + 1, 0)
        c = self.centers[self.goal_idx]
        hit = np.linalg.norm(q - c, axis=-1) < self.spec.keepout_radius
        self.keepout_hits += hit
        self.seg_hit |= hit
        adv = self.hold_steps >= self.hold_needed
        self.reached += adv
        self.keepout_segments += adv & self.seg_hit
        self.seg_hit &= ~adv
        self.goal_idx = np.where(adv, (self.goal_idx + 1) % len(self.spec.goals), self.goal_idx)
        self.hold_steps = np.where(adv, 0, self.hold_steps)
        return adv


class Expert:
    """Batched scripted expert; plan() gives its position targets for any future steps."""

    def __init__(self, spec: SceneSpec, params, batch, rng):
        self.spec, self.p, self.rng = spec, params, rng
        J = params.joints
        self.q_s = np.zeros((batch, J))
        self.delta = np.zeros((batch, J))
        self.offset = np.zeros((batch, J))  # s * delta * n
        self.k0 = np.zeros(batch)
        self.T = np.ones(batch)  # steps

    def start_segments(self, mask, q, goal, k):
        """Plans a new segment for the episodes in `mask`, from positions q towards goal."""
        if not np.any(mask):
            return
        sp, p = self.spec, self.p
        delta = goal[mask] - q[mask]
        n = route_direction(delta)
        sign = np.where(self.rng.random(delta.shape[0]) < 0.5, -1.0, 1.0)
        off = sign[:, None] * sp.route_offset * n
        # Minimum-jerk peak speed is 1.875/T per unit; the detour adds pi * |offset_j|.
        need = 1.875 * (np.abs(delta) + np.pi * np.abs(off)) / (sp.speed_fraction * p.vmax)
        T = np.maximum(sp.min_duration_s, need.max(axis=-1)) * p.action_hz
        self.q_s[mask], self.delta[mask], self.offset[mask] = q[mask], delta, off
        self.k0[mask], self.T[mask] = k, T

    def plan(self, steps):
        """Position targets for absolute steps `steps` ([B, N] or [N]) -> [B, N, J]."""
        steps = np.broadcast_to(steps, (self.q_s.shape[0],) + np.shape(steps)[-1:])
        x = (steps - self.k0[:, None]) / self.T[:, None]
        sig = min_jerk(x)[..., None]
        return (self.q_s[:, None] + sig * self.delta[:, None] +
                np.sin(np.pi * sig) * self.offset[:, None])


def initial_poses(spec: SceneSpec, params, batch, rng):
    """Episodes start at rest near the last goal (the sim's initial pose) with the scene at
    goal 0, so that every segment, the first included, is a goal-to-goal transition."""
    q0 = spec.goals[-1] + spec.start_noise * rng.standard_normal((batch, params.joints))
    return np.clip(q0, params.pmin, params.pmax)


def generate_episodes(spec: SceneSpec, params, n_episodes, steps, horizon, seed,
                      plan_stop=True):
    """Runs the expert on `n_episodes` simulated arms for `steps` action steps.

    Returns a dict of arrays (episode-major, [E, steps, ...]):
      state [E, T, J]    measured joint positions at the step (the head's state)
      goal  [E, T]       index of the scene's current goal (the observation tokens)
      chunk [E, T, H, J] the expert's plan for steps k .. k+H-1 (the label)
      action [E, T, J]   the executed target of step k (= chunk[..., 0, :])
    """
    rng = np.random.default_rng(seed)
    q0 = initial_poses(spec, params, n_episodes, rng)
    arm = SimArm(params, n_episodes, seed=int(rng.integers(1 << 31)), q0=q0,
                 plan_stop=plan_stop)
    scene = SceneTracker(spec, n_episodes, params.action_hz)
    expert = Expert(spec, params, n_episodes, rng)
    expert.start_segments(np.ones(n_episodes, bool), arm.read(), scene.goal(), 0)
    J, H = params.joints, horizon
    out = {"state": np.zeros((n_episodes, steps, J), np.float32),
           "goal": np.zeros((n_episodes, steps), np.int64),
           "chunk": np.zeros((n_episodes, steps, H, J), np.float32),
           "action": np.zeros((n_episodes, steps, J), np.float32)}
    ahead = np.arange(H + 1)
    for k in range(steps):
        q = arm.read()
        adv = scene.update(q)
        expert.start_segments(adv, q, scene.goal(), k)
        rows = expert.plan(k + ahead)  # [B, H+1, J]
        out["state"][:, k] = q
        out["goal"][:, k] = scene.goal_idx
        out["chunk"][:, k] = rows[:, :H]
        out["action"][:, k] = rows[:, 0]
        arm.run_step(rows[:, 0], rows[:, 1])
    out["reached"] = scene.reached.copy()
    out["keepout_hits"] = scene.keepout_hits.copy()
    return out
