"""One speed measurement of whichever pumpcyl_gym is importable (``PYTHONPATH``), printed as JSON.

Run by ``python -m pumpcyl_gym.benchmark --against PATH`` in a fresh process per measurement, for this
checkout and for another one alternately, so that both are timed under the same host conditions. It
uses only what every version since the one step path has (``gym.make``, the batched env's rows and its
step kernel), so it measures older trees too.

    python scripts/speed_probe.py cold            CPU s of import + the first make/reset/step (empty cache)
    python scripts/speed_probe.py warm            the same with the cache warm
    python scripts/speed_probe.py physics ENV     compiled physics per agent step, µs (one thread, CPU;
                                                  16 rows, uniform random commands, randomised)
    python scripts/speed_probe.py parallel ENV N  the same, N rows in the env's own threads, wall µs per row
    python scripts/speed_probe.py single ENV      single env agent steps/s (pre-drawn random actions;
                                                  Pendulum-v1 too, the yardstick)
    python scripts/speed_probe.py batched ENV N   the batched env's agent steps/s summed over N sub-envs
    python scripts/speed_probe.py ppo ENV [STEPS] SB3 PPO fps over STEPS (default 20480; 16 envs, n_steps 256,
                                                  batch 256, 10 epochs, after a 4096-step warm-up;
                                                  Pendulum-v1: the same PPO on a DummyVecEnv)
"""
import json
import os
import sys
import time


def cold() -> dict:
    c0 = time.process_time()
    import gymnasium as gym

    import pumpcyl_gym  # noqa: F401
    env = gym.make("SPC-v1")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    return {"cpu_s": time.process_time() - c0}


def _rows(env_id: str, n: int):
    import gymnasium as gym
    import numpy as np

    import pumpcyl_gym  # noqa: F401
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", randomize=True)
    venv.reset(seed=0)
    path = venv.unwrapped._path
    cmds = np.random.default_rng(0).uniform(-1.0, 1.0, (600, n)) * path.max_motor_speed
    return path, cmds


def _replay(path, cmds, step, clock, repeats: int = 5) -> float:
    r = path.rows
    arrays = (r.Y, r.P, r.U, r.D, r.B, r.F, r.Z)
    start = [a.copy() for a in arrays]
    best = float("inf")
    for _ in range(repeats):
        for a, a0 in zip(arrays, start):
            a[...] = a0
        t0 = clock()
        for c in cmds:
            step(c)
        best = min(best, clock() - t0)
    return best / cmds.size * 1e6


def physics(env_id: str) -> dict:
    import numpy as np

    from pumpcyl_gym.envs import step_path
    path, cmds = _rows(env_id, 16)
    r, run = path.rows, np.ones(16, dtype=np.bool_)
    kernel = getattr(step_path, "advance_rows_serial", None) or step_path.advance_rows  # one thread
    arrays = (r.Y, r.P, r.U, r.D, r.B, r.F, r.Z, r.compiled, run)
    return {"us": _replay(path, cmds, lambda c: kernel(*arrays, c), time.process_time)}


def parallel(env_id: str, n: int) -> dict:
    import numpy as np

    from pumpcyl_gym.envs import step_path
    path, cmds = _rows(env_id, n)
    r, run = path.rows, np.ones(n, dtype=np.bool_)
    cmds = cmds[:300]
    if hasattr(step_path, "advance_compiled"):
        step = lambda c: step_path.advance_compiled(r, run, c)
    else:  # numba's prange kernel
        step = lambda c: step_path.advance_rows(r.Y, r.P, r.U, r.D, r.B, r.F, r.Z, r.compiled, run, c)
    return {"us": _replay(path, cmds, step, time.perf_counter)}


def single(env_id: str) -> dict:
    import gymnasium as gym
    import numpy as np

    import pumpcyl_gym  # noqa: F401
    env = gym.make(env_id)
    env.reset(seed=0)
    acts = np.random.default_rng(0).uniform(-1.0, 1.0, (6000, 1)).astype(np.float32)
    t0 = time.perf_counter()
    for a in acts:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return {"steps_per_s": len(acts) / (time.perf_counter() - t0)}


def batched(env_id: str, n: int) -> dict:
    import gymnasium as gym
    import numpy as np

    import pumpcyl_gym  # noqa: F401
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    acts = np.random.default_rng(0).uniform(-1.0, 1.0, (max(100, 12000 // n), n, 1)).astype(np.float32)
    t0 = time.perf_counter()
    for a in acts:
        venv.step(a)  # NEXT_STEP autoreset
    return {"steps_per_s": acts.shape[0] * n / (time.perf_counter() - t0)}


def ppo(env_id: str, steps: int = 20480) -> dict:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    import pumpcyl_gym  # noqa: F401
    from pumpcyl_gym.sb3 import BatchedVecEnv
    torch.set_num_threads(1)
    if env_id == "Pendulum-v1":  # the yardstick: the same PPO on a DummyVecEnv of gym.make envs
        import gymnasium as gym
        from stable_baselines3.common.monitor import Monitor
        from stable_baselines3.common.vec_env import DummyVecEnv
        inner = DummyVecEnv([lambda: Monitor(gym.make(env_id)) for _ in range(16)])
        inner.seed(0)
    else:
        inner = BatchedVecEnv(env_id, 16, seed=0)
    venv = VecNormalize(inner, gamma=0.99)
    model = PPO("MlpPolicy", venv, seed=0, policy_kwargs={"net_arch": [64, 64]}, n_steps=256, batch_size=256,
                n_epochs=10, verbose=0, device="cpu")
    model.learn(4096)  # warm-up: torch's first use
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    wall = time.perf_counter() - t0
    return {"fps": steps / wall, "wall_s": wall}


if __name__ == "__main__":
    what, *args = sys.argv[1:]
    if what == "warm":
        what = "cold"  # the same measurement; the caller keeps the cache
    fn = {"cold": cold, "physics": physics, "parallel": parallel, "single": single, "batched": batched,
          "ppo": ppo}[what]
    out = fn(*[int(a) if a.isdigit() else a for a in args])
    import pumpcyl_gym
    out["package"] = os.path.dirname(pumpcyl_gym.__file__)
    print(json.dumps(out))
