"""A long run (issue 5): 1000 short episodes (0.05 s, 10 agent steps each, a new seed, randomised,
random reference) over both circuits and both mechanisms show no growth of memory (Python heap by
tracemalloc and the process RSS) or of time per step between the first and last hundred episodes."""
import gc
import time
import tracemalloc

import gymnasium as gym
import numpy as np

import pumpcyl_gym  # noqa: F401

EPISODES = 1000
WARMUP = 20          # episodes before the first reference point (first calls, lazy imports, caches)
HEAP_GROWTH = 16e3   # B over 900 episodes: a leak of one small object (>= 24 B) per episode exceeds it
RSS_GROWTH = 4e6     # B over 900 episodes: catches native leaks >= 4.5 kB per episode (a pymunk space)
TIME_GROWTH = 1.3    # ratio of the 20th percentiles of time per step, last vs first hundred episodes


def _rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def test_thousand_episodes_no_growth_in_memory_or_time_per_step():
    kinds = [("SPC-v0", "excavator"), ("DPC-v0", "bench"), ("DPC-v0", "excavator"), ("SPC-v0", "bench")]
    envs = [gym.make(e, mechanism=m, episode_seconds=0.05, randomize=True, reference="random")
            for e, m in kinds]
    per_step = np.zeros(EPISODES)  # preallocated: the test itself must not grow
    steps = np.zeros(EPISODES, dtype=np.int64)
    plus, minus = np.array([0.8], np.float32), np.array([-0.8], np.float32)
    heap, rss = {}, {}
    tracemalloc.start()
    try:
        for ep in range(EPISODES + WARMUP):
            env = envs[ep % len(envs)]
            env.reset(seed=ep)
            n, done = 0, False
            t0 = time.perf_counter()
            while not done:
                _, _, term, trunc, _ = env.step(plus if n % 2 else minus)
                n += 1
                done = term or trunc
            k = ep - WARMUP
            if k >= 0:
                per_step[k] = (time.perf_counter() - t0) / n
                steps[k] = n
            if k + 1 in (100, EPISODES):
                gc.collect()
                heap[k + 1] = tracemalloc.get_traced_memory()[0]
                rss[k + 1] = _rss()
    finally:
        tracemalloc.stop()
        for env in envs:
            env.close()
    assert np.all(steps == 10)  # every episode ran its full length (no early termination)
    heap_growth = heap[EPISODES] - heap[100]
    rss_growth = rss[EPISODES] - rss[100]
    assert heap_growth < HEAP_GROWTH, f"Python heap grew by {heap_growth} B over {EPISODES - 100} episodes"
    assert rss_growth < RSS_GROWTH, f"RSS grew by {rss_growth / 1e6:.2f} MB over {EPISODES - 100} episodes"
    # each hundred holds 25 episodes of each kind; low percentiles are robust to other load on the machine
    first, last = np.percentile(per_step[:100], 20), np.percentile(per_step[-100:], 20)
    assert last < TIME_GROWTH * first, f"time per step grew from {first * 1e6:.0f} to {last * 1e6:.0f} µs"
