"""Learned against classical control on the leaderboard: the questions a reviewer asks of every learned entry.

At no more than ``1 + ENERGY_TOLERANCE`` times the reference agent's (td-ff-pid's) net electric energy on
the ranking (``random``) suite:

- **pure**: does a learned policy with no classical controller inside at evaluation (the network alone
  commands the motor) beat the reference's RMS position error on the random suite, judged on the IQM
  over at least ``MIN_SEEDS`` training seeds (and its best seed within the energy allowance), and also on
  the robust suite (best seed and IQM)? Asked of every pure entry, and again of those trained from
  scratch only (*pure from scratch*: no demonstrations, no imitation-initialised network).
- **residual**: does the best residual policy beat it on the random suite, on the robust suite (mean over
  its episodes) *and* in each robust case with 5 % undissolved air (``air-*``, ``combined-*``)?

"Best" is the entry's leaderboard row, i.e. its best training seed chosen on validation seeds only; the IQM
across all its seeds is reported beside it (a pure goal picks the entry with the lowest IQM). Every figure is read from the board ``run_leaderboard`` made.
"""
from __future__ import annotations

ENERGY_TOLERANCE = 0.05
REFERENCE = "td-ff-pid"
AIR_CASES = ("air-", "combined-")  # the robust cases with oil.air_fraction = 0.05 (suites.ROBUST_CASES)
MIN_SEEDS = 5  # training seeds a pure goal is judged on
# goal -> the learned kinds it considers: "pure" (from scratch), "pure-demonstrations" (imitation or an
# imitation-initialised network), "residual"
GOALS = {"pure": ("pure", "pure-demonstrations"), "pure from scratch": ("pure",), "residual": ("residual",)}


def _net(s: dict) -> float:
    return (s.get("energy_electric_in_kJ") or 0.0) - (s.get("energy_electric_out_kJ") or 0.0)


def _episode_rms(board: dict, env_id: str, agent: str, prefixes) -> dict[str, float]:
    return {r["label"]: r["metrics"]["rms_pos_err_mm"] for r in board["episodes"]
            if r["env"] == env_id and r["agent"] == agent and r["suite"] == "robust"
            and r["label"].startswith(tuple(prefixes))}


def learned_goals(board: dict, learned: dict[str, str], reference: str = REFERENCE,
                  energy_tolerance: float = ENERGY_TOLERANCE) -> list[dict]:
    """One row per (env, goal of :data:`GOALS`): ``learned`` maps agent spec -> "pure", "pure-demonstrations"
    or "residual"; "pure from scratch" is asked only where a pure entry learned from demonstrations."""
    by = {(s["env"], s["agent"], s["suite"]): s for s in board["summaries"]}
    seed = {(r["entry"], r["env"], r["suite"]): r for r in board.get("seed_stats", [])}

    def iqm(agent, env_id, suite, key="rms_pos_err_mm", part="iqm"):
        r = seed.get((agent, env_id, suite))
        return r[key].get(part) if r and key in r else None

    rows = []
    for env_id in dict.fromkeys(s["env"] for s in board["summaries"]):
        ref = by.get((env_id, reference, "random"))
        if ref is None:
            continue
        e_max = (1.0 + energy_tolerance) * _net(ref)
        rob_ref = by.get((env_id, reference, "robust"))
        for goal, kinds in GOALS.items():
            cands = [a for a, k in learned.items() if k in kinds and (env_id, a, "random") in by]
            if not cands or (goal == "pure from scratch" and not any(
                    learned[a] == "pure-demonstrations" and (env_id, a, "random") in by for a in learned)):
                continue  # nothing to judge, or the same entries as "pure"
            within = [a for a in cands if _net(by[(env_id, a, "random")]) <= e_max]

            ranks = {a: by[(env_id, a, "random")]["rms_pos_err_mm"] for a in cands}
            if goal != "residual":  # the pure goals are judged on the IQM over seeds
                ranks = {a: v if (v := iqm(a, env_id, "random")) is not None else ranks[a] for a in cands}
            best = min(within or cands, key=ranks.get)
            s = by[(env_id, best, "random")]
            rob = by.get((env_id, best, "robust"))
            row = {"env": env_id, "goal": goal, "agent": best, "rms_mm": s["rms_pos_err_mm"],
                   "ref_rms_mm": ref["rms_pos_err_mm"], "energy_ratio": _net(s) / _net(ref),
                   "seed_iqm_rms_mm": iqm(best, env_id, "random"),
                   "seed_ci_rms_mm": (iqm(best, env_id, "random", part="lo"), iqm(best, env_id, "random", part="hi")),
                   "seeds": (seed.get((best, env_id, "random")) or {}).get("seeds"),
                   "within_energy": bool(within),
                   "robust_rms_mm": rob and rob["rms_pos_err_mm"],
                   "ref_robust_rms_mm": rob_ref and rob_ref["rms_pos_err_mm"],
                   "seed_iqm_robust_rms_mm": iqm(best, env_id, "robust")}
            beats_robust = (rob is not None and rob_ref is not None
                            and rob["rms_pos_err_mm"] < rob_ref["rms_pos_err_mm"])
            if goal == "residual":
                air, air_ref = (_episode_rms(board, env_id, a, AIR_CASES) for a in (best, reference))
                row["air_cases"] = {k: (v, air_ref.get(k)) for k, v in sorted(air.items())}
                met = (row["within_energy"] and row["rms_mm"] < row["ref_rms_mm"] and beats_robust
                       and bool(air) and all(v < air_ref.get(k, -1.0) for k, v in air.items()))
            else:
                r_iqm, rob_iqm = row["seed_iqm_rms_mm"], row["seed_iqm_robust_rms_mm"]
                met = (row["within_energy"] and (row["seeds"] or 0) >= MIN_SEEDS and r_iqm is not None
                       and r_iqm < row["ref_rms_mm"] and beats_robust
                       and (rob_iqm is None or rob_iqm < row["ref_robust_rms_mm"]))
            row["met"] = bool(met)
            rows.append(row)
    return rows


def goals_markdown(rows: list[dict], reference: str = REFERENCE, energy_tolerance: float = ENERGY_TOLERANCE) -> list[str]:
    if not rows:
        return []
    lines = [f"## Learned against {reference}: the goals", "",
             (f"At most {1 + energy_tolerance:g}× {reference}'s net electric energy on the random suite. *pure*: a "
              f"policy with no classical controller inside at evaluation beats {reference}'s RMS position error on "
              f"the random suite in the IQM over at least {MIN_SEEDS} training seeds, and on the robust suite (best "
              f"seed and IQM); *pure from scratch*: the same, among the entries trained without demonstrations; "
              f"*residual*: the best residual policy beats it on the random suite, the robust suite and in every "
              f"5 %-air case. Best = the entry's row above (its best seed on validation seeds); in brackets the IQM "
              f"over all seeds with its 95 % stratified-bootstrap CI and the number of seeds."), "",
             (f"| env | goal | entry | random RMS [mm] (IQM over seeds) | {reference} | net E_el / {reference}'s | "
             f"robust RMS [mm] vs {reference} | 5 %-air cases RMS [mm] (entry / {reference}) | met |"),
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lo, hi = r.get("seed_ci_rms_mm") or (None, None)
        ci = f" [{lo:.2f}, {hi:.2f}]" if lo is not None and hi is not None else ""
        iqm = (f" ({r['seed_iqm_rms_mm']:.2f}{ci}, {r.get('seeds') or '?'} seeds)"
               if r.get("seed_iqm_rms_mm") is not None else "")
        rob = air = "–"
        if r.get("robust_rms_mm") is not None and r.get("ref_robust_rms_mm") is not None:
            rob_iqm = r.get("seed_iqm_robust_rms_mm")
            rob = (f"{r['robust_rms_mm']:.2f}" + (f" ({rob_iqm:.2f})" if rob_iqm is not None else "")
                   + f" vs {r['ref_robust_rms_mm']:.2f}")
        if r["goal"] == "residual":
            air = ", ".join(f"{k} {v:.2f} / {ref:.2f}" for k, (v, ref) in r["air_cases"].items() if ref is not None) or "–"
        lines.append(f"| {r['env']} | {r['goal']} | {r['agent']} | {r['rms_mm']:.2f}{iqm} | {r['ref_rms_mm']:.2f} | "
                     f"{r['energy_ratio']:.3f}{'' if r['within_energy'] else ' (over)'} | {rob} | {air} | "
                     f"{'**yes**' if r['met'] else 'no'} |")
    lines.append("")
    return lines
