"""Learned against classical control on the leaderboard: the questions a reviewer asks of every learned entry.

At no more than ``1 + ENERGY_TOLERANCE`` times the reference agent's (td-ff-pid's) net electric energy on
the ranking (``random``) suite:

- **pure**: does the best learned policy trained without the classical controller beat the reference's
  RMS position error on the random suite?
- **residual**: does the best residual policy beat it on the random suite, on the robust suite (mean over
  its episodes) *and* in each robust case with 5 % undissolved air (``air-*``, ``combined-*``)?

"Best" is the entry's leaderboard row, i.e. its best training seed chosen on validation seeds only; the IQM
across all its seeds is reported beside it. Every figure is read from the board ``run_leaderboard`` made.
"""
from __future__ import annotations

ENERGY_TOLERANCE = 0.05
REFERENCE = "td-ff-pid"
AIR_CASES = ("air-", "combined-")  # the robust cases with oil.air_fraction = 0.05 (suites.ROBUST_CASES)


def _net(s: dict) -> float:
    return (s.get("energy_electric_in_kJ") or 0.0) - (s.get("energy_electric_out_kJ") or 0.0)


def _episode_rms(board: dict, env_id: str, agent: str, prefixes) -> dict[str, float]:
    return {r["label"]: r["metrics"]["rms_pos_err_mm"] for r in board["episodes"]
            if r["env"] == env_id and r["agent"] == agent and r["suite"] == "robust"
            and r["label"].startswith(tuple(prefixes))}


def learned_goals(board: dict, learned: dict[str, str], reference: str = REFERENCE,
                  energy_tolerance: float = ENERGY_TOLERANCE) -> list[dict]:
    """One row per (env, goal): ``learned`` maps agent spec -> "pure" or "residual"."""
    by = {(s["env"], s["agent"], s["suite"]): s for s in board["summaries"]}
    seed_iqm = {(r["entry"], r["env"], r["suite"]): r["rms_pos_err_mm"]["iqm"] for r in board.get("seed_stats", [])}
    rows = []
    for env_id in dict.fromkeys(s["env"] for s in board["summaries"]):
        ref = by.get((env_id, reference, "random"))
        if ref is None:
            continue
        e_max = (1.0 + energy_tolerance) * _net(ref)
        for kind in ("pure", "residual"):
            cands = [a for a, k in learned.items() if k == kind and (env_id, a, "random") in by]
            if not cands:
                continue
            within = [a for a in cands if _net(by[(env_id, a, "random")]) <= e_max]
            best = min(within or cands, key=lambda a: by[(env_id, a, "random")]["rms_pos_err_mm"])
            s = by[(env_id, best, "random")]
            row = {"env": env_id, "goal": kind, "agent": best, "rms_mm": s["rms_pos_err_mm"],
                   "ref_rms_mm": ref["rms_pos_err_mm"], "energy_ratio": _net(s) / _net(ref),
                   "seed_iqm_rms_mm": seed_iqm.get((best, env_id, "random")),
                   "within_energy": bool(within)}
            met = row["within_energy"] and row["rms_mm"] < row["ref_rms_mm"]
            if kind == "residual":
                rob, rob_ref = by.get((env_id, best, "robust")), by.get((env_id, reference, "robust"))
                air, air_ref = (_episode_rms(board, env_id, a, AIR_CASES) for a in (best, reference))
                row.update(robust_rms_mm=rob and rob["rms_pos_err_mm"], ref_robust_rms_mm=rob_ref and rob_ref["rms_pos_err_mm"],
                           air_cases={k: (v, air_ref.get(k)) for k, v in sorted(air.items())})
                met = (met and rob is not None and rob_ref is not None
                       and rob["rms_pos_err_mm"] < rob_ref["rms_pos_err_mm"]
                       and bool(air) and all(v < air_ref.get(k, -1.0) for k, v in air.items()))
            row["met"] = bool(met)
            rows.append(row)
    return rows


def goals_markdown(rows: list[dict], reference: str = REFERENCE, energy_tolerance: float = ENERGY_TOLERANCE) -> list[str]:
    if not rows:
        return []
    lines = [f"## Learned against {reference}: the goals", "",
             (f"At most {1 + energy_tolerance:g}× {reference}'s net electric energy on the random suite. *pure*: the "
              f"best policy trained without the classical controller beats {reference}'s RMS position error on the "
              f"random suite; *residual*: the best residual policy beats it on the random suite, the robust suite "
              f"and in every 5 %-air case. Best = the entry's row above (its best seed on validation seeds); the "
              f"IQM over all seeds beside it."), "",
             (f"| env | goal | entry | random RMS [mm] (IQM over seeds) | {reference} | net E_el / {reference}'s | "
             f"robust RMS [mm] vs {reference} | 5 %-air cases RMS [mm] (entry / {reference}) | met |"),
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        iqm = f" ({r['seed_iqm_rms_mm']:.2f})" if r.get("seed_iqm_rms_mm") is not None else ""
        rob = air = "–"
        if r["goal"] == "residual":
            if r.get("robust_rms_mm") is not None:
                rob = f"{r['robust_rms_mm']:.2f} vs {r['ref_robust_rms_mm']:.2f}"
            air = ", ".join(f"{k} {v:.2f} / {ref:.2f}" for k, (v, ref) in r["air_cases"].items() if ref is not None) or "–"
        lines.append(f"| {r['env']} | {r['goal']} | {r['agent']} | {r['rms_mm']:.2f}{iqm} | {r['ref_rms_mm']:.2f} | "
                     f"{r['energy_ratio']:.3f}{'' if r['within_energy'] else ' (over)'} | {rob} | {air} | "
                     f"{'**yes**' if r['met'] else 'no'} |")
    lines.append("")
    return lines
