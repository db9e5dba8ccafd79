"""Every seed range the project uses, in one place.

Rules (checked by ``tests/test_evaluate.py``): the ranges are pairwise disjoint, gains are tuned on
``TUNING_SEEDS`` only, RL policies are trained on ``TRAINING_SEEDS`` and model-selected on
``VALIDATION_SEEDS``, and the leaderboard reports on ``EVALUATION_SEEDS`` / ``ROBUST_SEEDS``, which
nothing is ever fitted to.
"""

from __future__ import annotations

TUNING_SEEDS = range(1000)
"""Seeds for the baseline gain search (``baselines/tune.py``)."""

TRAINING_SEEDS = range(1000, 100_000)
"""Seeds for RL training episodes (``train.py``)."""

VALIDATION_SEEDS = range(100_000, 100_100)
"""Seeds for the evaluation callback during training (model selection)."""

EVALUATION_SEEDS = range(900_000, 900_020)
"""The ``random`` leaderboard suite: 20 episodes."""

ROBUST_SEEDS = range(900_100, 900_110)
"""The ``robust`` leaderboard suite (random references under out-of-range parameters)."""

ALL_RANGES = {
    "tuning": TUNING_SEEDS,
    "training": TRAINING_SEEDS,
    "validation": VALIDATION_SEEDS,
    "evaluation": EVALUATION_SEEDS,
    "robust": ROBUST_SEEDS,
}


def overlapping_ranges() -> list[tuple[str, str]]:
    """Pairs of range names that share at least one seed (empty when the rules hold)."""
    names = list(ALL_RANGES)
    out = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            ra, rb = ALL_RANGES[a], ALL_RANGES[b]
            if max(ra.start, rb.start) < min(ra.stop, rb.stop):
                out.append((a, b))
    return out
