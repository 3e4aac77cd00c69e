"""Python port of the simulated robot (hal/sim) and of the executor's per-tick path (rt/).

Batched over episodes: every array has a leading batch axis B, so many episodes run at
once with numpy. The equations and parameters are those of the C++ code:

- hal/sim/joint_dynamics.hpp (stepJoint): J*qdd = sat(tau) - b*qd - fc*sign(qd),
  semi-implicit Euler (velocity first, then position with the new velocity), position
  limits as hard stops that zero the velocity pointing into the stop.
- hal/sim/sim_robot.cpp: tau = kp*(q* - q) + kd*(qd* - qd) + tau_ff in position mode,
  `substeps` integration substeps per motor tick, a command latency ring of
  `command_latency_ticks` ticks, Gaussian sensor noise on read().
- rt/executor.cpp + rt/interpolation.hpp: at tick `i` of step k (r ticks per step, u = i/r)
  the command is the linear interpolation of rows k and k+1 with velocity feed-forward
  (p1 - p0) * action_hz (the last row of a chunk is held with zero velocity).
- rt/safety_filter.cpp: position clamp, then the commanded position moves at most vmax*dt
  per tick, approaches the target no faster than the target's velocity + sqrt(2 amax |e|)
  (the stop is planned under the acceleration limit, since commit fa817e4) and its rate
  changes at most amax*dt per tick; the feed-forward velocity is clamped to +-vmax.
"""
from dataclasses import dataclass

import numpy as np
import yaml


@dataclass
class RobotParams:
    """Everything the simulation needs, read from a driftd config file (config/sim.yaml)."""
    names: list
    pmin: np.ndarray
    pmax: np.ndarray
    vmax: np.ndarray
    amax: np.ndarray
    emax: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    action_hz: float
    ticks_per_step: int
    inertia: float
    damping: float
    coulomb_friction: float
    position_noise: float
    velocity_noise: float
    command_latency_ticks: int
    substeps: int
    initial_position: np.ndarray

    @property
    def joints(self):
        return len(self.names)

    @property
    def motor_dt(self):
        return 1.0 / (self.action_hz * self.ticks_per_step)


def load_robot_params(path):
    """Reads the robot, rates and hal.sim sections of a driftd YAML config (defaults as in
    config/config.hpp where a key is absent)."""
    with open(path) as f:
        cfg = yaml.safe_load(f)
    joints = cfg["robot"]["joints"]
    arr = lambda key, default=0.0: np.array([float(j.get(key, default)) for j in joints])
    lims = np.array([j["position_limits"] for j in joints], dtype=float)
    rates = cfg.get("rates", {})
    sim = cfg.get("hal", {}).get("sim", {})
    q0 = sim.get("initial_position")
    q0 = np.array(q0, float) if q0 else 0.5 * (lims[:, 0] + lims[:, 1])
    return RobotParams(
        names=[j["name"] for j in joints], pmin=lims[:, 0], pmax=lims[:, 1],
        vmax=arr("velocity_limit"), amax=arr("acceleration_limit"), emax=arr("effort_limit"),
        kp=arr("kp"), kd=arr("kd"),
        action_hz=float(rates.get("action_hz", 50.0)),
        ticks_per_step=int(rates.get("ticks_per_step", 20)),
        inertia=float(sim.get("inertia", 0.05)), damping=float(sim.get("damping", 0.05)),
        coulomb_friction=float(sim.get("coulomb_friction", 0.0)),
        position_noise=float(sim.get("position_noise", 0.0)),
        velocity_noise=float(sim.get("velocity_noise", 0.0)),
        command_latency_ticks=int(sim.get("command_latency_ticks", 0)),
        substeps=int(sim.get("substeps", 4)), initial_position=q0)


def step_joint(p: RobotParams, q, qd, tau, h):
    """One substep of hal::stepJoint for all joints (arrays [..., J]); returns (q, qd, tau)."""
    tau = np.clip(tau, -p.emax, p.emax)
    friction = p.damping * qd
    if p.coulomb_friction > 0.0:
        friction = friction + p.coulomb_friction * np.sign(qd)  # sign(0) = 0 as in C++
    qdd = (tau - friction) / p.inertia
    nqd = qd + h * qdd
    nq = q + h * nqd
    below = nq < p.pmin
    above = nq > p.pmax
    nq = np.where(below, p.pmin, np.where(above, p.pmax, nq))
    nqd = np.where(below, np.maximum(0.0, nqd), np.where(above, np.minimum(0.0, nqd), nqd))
    return nq, nqd, tau


class SimArm:
    """B simulated arms driven by position-target rows through the executor's tick path."""

    def __init__(self, params: RobotParams, batch, seed, q0=None, plan_stop=True):
        """plan_stop=False: the safety filter as before commit fa817e4 (acceleration cap
        only), kept to reproduce the data of heads recorded with it."""
        self.p = params
        self.plan_stop = plan_stop
        self.B = batch
        self.rng = np.random.default_rng(seed)
        J = params.joints
        q0 = np.broadcast_to(params.initial_position if q0 is None else q0, (batch, J))
        self.q = np.array(q0, dtype=float)
        self.qd = np.zeros((batch, J))
        # Safety filter memory (SafetyFilter::reset at activation: measured position, v = 0).
        self.f_pos = np.clip(self.q, params.pmin, params.pmax)
        self.f_vel = np.zeros((batch, J))
        # Command latency ring: [latency + 1] commands (position, velocity); the first
        # commands are "disabled" (zero torque), as SimRobot::resetPose leaves them.
        n = params.command_latency_ticks + 1
        self.ring = [None] * n
        self.ticks = 0

    def read(self):
        """Measured joint positions (with sensor noise), as SimRobot::read reports them."""
        q = self.q.copy()
        if self.p.position_noise > 0.0 or self.p.velocity_noise > 0.0:
            # Same noise model as C++ (Gaussian, std position_noise); not the same stream.
            q += self.p.position_noise * self.rng.standard_normal(q.shape)
        return q

    def _filter(self, pos, vel):
        p, dt = self.p, self.p.motor_dt
        pos = np.clip(pos, p.pmin, p.pmax)
        v = np.clip((pos - self.f_pos) / dt, -p.vmax, p.vmax)
        lim = p.amax > 0.0
        # Plan the stop (rt/safety_filter.cpp since fa817e4): relative to the target's own
        # velocity, approach no faster than the speed from which amax can still brake within
        # the remaining distance, then cap the acceleration.
        e = pos - self.f_pos
        v_ref = np.clip(np.where(np.isfinite(vel), vel, 0.0), -p.vmax, p.vmax)
        v_stop = np.sqrt(2.0 * p.amax * np.abs(e))
        v_plan = np.where(e > 0.0, np.minimum(v, v_ref + v_stop),
                          np.where(e < 0.0, np.maximum(v, v_ref - v_stop), v))
        if not self.plan_stop:
            v_plan = v
        v = np.where(lim, np.clip(v_plan, self.f_vel - p.amax * dt, self.f_vel + p.amax * dt), v)
        pos = np.clip(self.f_pos + v * dt, p.pmin, p.pmax)
        self.f_pos, self.f_vel = pos, v
        return pos, np.clip(vel, -p.vmax, p.vmax)

    def _write(self, pos, vel):
        p = self.p
        n = len(self.ring)
        self.ring[(self.ticks + n - 1) % n] = (pos, vel)
        applied = self.ring[self.ticks % n]
        self.ticks += 1
        h = p.motor_dt / p.substeps
        for _ in range(p.substeps):
            if applied is None:
                tau = np.zeros_like(self.q)  # CommandMode::kDisabled
            else:
                tau = p.kp * (applied[0] - self.q) + p.kd * (applied[1] - self.qd)
            self.q, self.qd, _ = step_joint(p, self.q, self.qd, tau, h)

    def run_step(self, row, next_row):
        """Executes one action step: r ticks interpolating `row` -> `next_row` ([B, J];
        next_row None holds `row` with zero velocity, as at the last row of a chunk)."""
        r = self.p.ticks_per_step
        for i in range(r):
            u = i / r
            if next_row is None:
                pos, vel = row, np.zeros_like(row)
            else:
                pos = row + u * (next_row - row)
                vel = (next_row - row) * self.p.action_hz
            pos, vel = self._filter(pos, vel)
            self._write(pos, vel)
