"""Evaluation of pumpcyl-gym agents: seeds, metrics, suites, leaderboard, plots, paper report."""

from .metrics import aggregate, episode_metrics, phase_table, run_episode, score  # noqa: F401
from .seeds import EVALUATION_SEEDS, ROBUST_SEEDS, TRAINING_SEEDS, TUNING_SEEDS, VALIDATION_SEEDS  # noqa: F401
