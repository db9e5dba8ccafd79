"""The learned-vs-classical goals of the leaderboard (evaluation/goals.py) on a hand-built board."""
from pumpcyl_gym.evaluation.goals import goals_markdown, learned_goals


def _s(agent, suite, rms, e_in=1.0, e_out=0.0, env="SPC-v1"):
    return {"env": env, "agent": agent, "suite": suite, "rms_pos_err_mm": rms,
            "energy_electric_in_kJ": e_in, "energy_electric_out_kJ": e_out}


def _ep(agent, label, rms):
    return {"env": "SPC-v1", "agent": agent, "suite": "robust", "label": label, "metrics": {"rms_pos_err_mm": rms}}


def board(air_combined_rms):
    return {
        "summaries": [_s("td-ff-pid", "random", 2.0, 1.2, 0.2), _s("td-ff-pid", "robust", 3.0),
                      _s("p", "random", 1.5, 1.25, 0.2),      # net 1.05 = exactly 1.05x: allowed
                      _s("q", "random", 1.0, 1.3, 0.2),       # better RMS, but 1.1x the energy
                      _s("r", "random", 1.0), _s("r", "robust", 2.5), _s("p", "robust", 2.8)],
        "episodes": [_ep("td-ff-pid", "air-paper", 2.2), _ep("td-ff-pid", "combined-random", 3.0),
                     _ep("td-ff-pid", "heavy-paper", 1.0),
                     _ep("r", "air-paper", 2.0), _ep("r", "combined-random", air_combined_rms),
                     _ep("r", "heavy-paper", 9.0)],  # not an air case: does not count
        "seed_stats": [{"entry": "p", "env": "SPC-v1", "suite": "random", "seeds": 5,
                        "rms_pos_err_mm": {"iqm": 1.7, "lo": 1.6, "hi": 1.85}},
                       {"entry": "p", "env": "SPC-v1", "suite": "robust", "seeds": 5, "rms_pos_err_mm": {"iqm": 2.9}}],
    }


def test_pure_goal_picks_the_best_within_the_energy_allowance():
    rows = {r["goal"]: r for r in learned_goals(board(2.9), {"p": "pure", "q": "pure", "r": "residual"})}
    p = rows["pure"]
    assert p["agent"] == "p" and p["met"] and p["within_energy"] and p["seeds"] == 5
    assert abs(p["energy_ratio"] - 1.05) < 1e-12 and p["seed_iqm_rms_mm"] == 1.7 and p["ref_rms_mm"] == 2.0
    assert "pure from scratch" not in rows  # no entry learned from demonstrations: the same question


def _with(b, entry, suite, **kw):
    b["seed_stats"] = [dict(r, **kw) if (r["entry"], r["suite"]) == (entry, suite) else r for r in b["seed_stats"]]
    return b


def test_pure_goal_is_judged_on_the_iqm_over_enough_seeds_and_the_robust_suite():
    learned = {"p": "pure"}
    assert learned_goals(board(2.9), learned)[0]["met"]
    # the best seed beats td-ff-pid, the IQM over seeds does not
    assert not learned_goals(_with(board(2.9), "p", "random", rms_pos_err_mm={"iqm": 2.1}), learned)[0]["met"]
    # too few seeds
    assert not learned_goals(_with(board(2.9), "p", "random", seeds=3), learned)[0]["met"]
    # the robust suite's IQM loses
    assert not learned_goals(_with(board(2.9), "p", "robust", rms_pos_err_mm={"iqm": 3.1}), learned)[0]["met"]
    # no robust result: not met
    b = board(2.9)
    b["summaries"] = [x for x in b["summaries"] if (x["agent"], x["suite"]) != ("p", "robust")]
    assert not learned_goals(b, learned)[0]["met"]


def test_entries_from_demonstrations_are_also_asked_without_them():
    rows = {r["goal"]: r for r in learned_goals(board(2.9), {"p": "pure-demonstrations", "q": "pure"})}
    assert rows["pure"]["agent"] == "p" and rows["pure"]["met"]
    assert rows["pure from scratch"]["agent"] == "q" and not rows["pure from scratch"]["met"]


def test_residual_goal_needs_every_air_case():
    ok = {r["goal"]: r for r in learned_goals(board(2.9), {"r": "residual"})}["residual"]
    assert ok["met"] and ok["air_cases"] == {"air-paper": (2.0, 2.2), "combined-random": (2.9, 3.0)}
    bad = learned_goals(board(3.5), {"r": "residual"})[0]
    assert not bad["met"] and bad["robust_rms_mm"] == 2.5 and bad["ref_robust_rms_mm"] == 3.0


def test_over_the_energy_allowance_is_never_met():
    rows = learned_goals(board(2.9), {"q": "pure"})
    assert rows[0]["agent"] == "q" and not rows[0]["within_energy"] and not rows[0]["met"]
    md = "\n".join(goals_markdown(rows))
    assert "| SPC-v1 | pure | q | 1.00 | 2.00 | 1.100 (over) |" in md and "| no |" in md
    md = "\n".join(goals_markdown(learned_goals(board(2.9), {"p": "pure"})))
    assert "| SPC-v1 | pure | p | 1.50 (1.70 [1.60, 1.85], 5 seeds) | 2.00 | 1.050 | 2.80 (2.90) vs 3.00 |" in md
