"""Speed benchmark: agent steps per second and real-time factor of SPC-v0 and DPC-v0.

    python -m pumpcyl_gym.benchmark [--episodes 3]

Runs full default episodes (paper reference, 200 Hz, 10 s) driven by random actions and by a
feedforward + proportional loop, and measures Pendulum-v1 in the same run as a machine yardstick.
"""
from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import pumpcyl_gym  # noqa: F401


def _tracking_action(env, info):
    u = env.unwrapped
    disp = u.params.pump.displacement_spc if u.circuit == "SPC" else u.params.pump.displacement_dpc_a
    rpm = info["v_ref"] * u.params.area_a / disp * 60 + 20.0 * (info["x_ref"] - info["x"]) * 1e3
    return np.array([np.clip(rpm / u.max_motor_speed_rpm, -1, 1)], dtype=np.float32)


def bench_env(env_id: str, episodes: int, driver: str, seed: int = 0):
    env = gym.make(env_id)
    env.reset(seed=seed)
    env.step(env.action_space.sample())  # warm-up: numba functions come from the cache
    steps, sim_time, wall = 0, 0.0, 0.0
    rng = np.random.default_rng(seed)
    for ep in range(episodes):
        obs, info = env.reset(seed=seed + ep)
        done = False
        t0 = time.perf_counter()
        while not done:
            if driver == "random":
                a = rng.uniform(-1, 1, size=1).astype(np.float32)
            else:
                a = _tracking_action(env, info)
            obs, r, term, trunc, info = env.step(a)
            steps += 1
            done = term or trunc
        wall += time.perf_counter() - t0
        sim_time += info["t"]
    return steps / wall, sim_time / wall


def bench_pendulum(steps: int = 20000):
    env = gym.make("Pendulum-v1")
    env.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=3)
    args = ap.parse_args(argv)
    print(f"Pendulum-v1 (yardstick): {bench_pendulum():9.0f} steps/s")
    for env_id in ("SPC-v0", "DPC-v0"):
        for driver in ("tracking", "random"):
            sps, rtf = bench_env(env_id, args.episodes, driver)
            print(f"{env_id} {driver:8s}: {sps:9.0f} agent steps/s   real-time factor {rtf:6.1f}")


if __name__ == "__main__":
    main()
