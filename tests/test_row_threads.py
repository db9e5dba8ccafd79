"""The batch's rows shared among threads (envs/row_threads.py): every row stepped once, by any split the
same result, errors handed to the caller."""
import threading

import gymnasium as gym
import numba
import numpy as np
import pytest

import pumpcyl_gym  # noqa: F401
from pumpcyl_gym.envs import row_threads, step_path


def test_every_row_is_done_once_in_any_number_of_threads():
    pool = row_threads.RowThreads()
    seen = []

    def kernel(rows, counts):
        seen.append(threading.get_ident())
        counts += 1
        rows *= 2.0

    for n, threads in [(1, 2), (2, 2), (5, 2), (16, 2), (17, 3), (64, 4), (16, 64)]:
        rows, counts = np.arange(float(n)), np.zeros(n, dtype=np.int64)
        pool.run(kernel, (rows, counts), n, threads)
        assert np.array_equal(counts, np.ones(n)) and np.array_equal(rows, 2.0 * np.arange(n)), (n, threads)
    assert len(pool._helpers) == 16 // row_threads.MIN_ROWS_PER_THREAD - 1  # 64 asked, 16 rows: 8 threads


def test_an_error_in_a_chunk_reaches_the_caller_and_the_pool_goes_on():
    pool = row_threads.RowThreads()

    def kernel(rows):
        if np.any(rows == 7.0):
            raise ValueError("row 7")
        rows += 1.0

    rows = np.arange(16.0)
    with pytest.raises(ValueError, match="row 7"):
        pool.run(kernel, (rows,), 16, 2)
    rows = np.arange(16.0) + 100.0
    pool.run(kernel, (rows,), 16, 2)
    assert np.array_equal(rows, np.arange(16.0) + 101.0)


def _batched_run(threads: int) -> bytes:
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        env = gym.make_vec("DPC-v1", num_envs=9, vectorization_mode="vector_entry_point", randomize=True)
        obs, _ = env.reset(seed=11)
        out = [obs.tobytes()]
        rng = np.random.default_rng(2)
        for _ in range(60):
            obs, reward, *_ = env.step(rng.uniform(-1.0, 1.0, (9, 1)).astype(np.float32))
            out += [obs.tobytes(), reward.tobytes()]
        env.close()
        return b"".join(out)
    finally:
        numba.set_num_threads(before)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has one thread here")
def test_the_batched_env_steps_the_same_in_one_and_in_two_threads():
    assert _batched_run(1) == _batched_run(2)


def test_the_kernel_releases_the_gil():
    assert step_path.advance_rows.targetoptions.get("nogil") is True
