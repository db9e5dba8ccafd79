"""Run one paper-profile episode of SPC-v0 and DPC-v0 and save a picture.

    python -m pumpcyl_gym.demo [--out results/demo.png]

Drives each circuit with the paper's controller (agents "td-ff-pid") when the agents package is
importable, else with a plain feedforward + proportional loop, and saves the rendered arm at
mid-extension next to the position tracking and chamber pressures.
"""
from __future__ import annotations

import argparse
import os

import gymnasium as gym
import numpy as np

import pumpcyl_gym  # noqa: F401


def _controller(env):
    try:
        import agents
        agent = agents.make_agent("td-ff-pid", env)
        agent.reset()
        return agent.act, "td-ff-pid"
    except ImportError:  # the agents package is not installed: fall back to FF + P
        u = env.unwrapped
        disp = u.params.pump.displacement_spc if u.circuit == "SPC" else u.params.pump.displacement_dpc_a

        def act(obs, info):
            rpm = info["v_ref"] * u.params.area_a / disp * 60 + 20.0 * (info["x_ref"] - info["x"]) * 1e3
            return np.array([np.clip(rpm / u.max_motor_speed_rpm, -1, 1)], dtype=np.float32)
        return act, "ff+p"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="results/demo.png")
    args = ap.parse_args(argv)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 3, figsize=(15, 7.5), gridspec_kw={"width_ratios": [1.3, 1, 1]})
    for row, env_id in enumerate(("SPC-v0", "DPC-v0")):
        env = gym.make(env_id, render_mode="rgb_array")
        obs, info = env.reset(seed=0, options={"reference": "paper"})
        act, name = _controller(env)
        log, frame = [], None
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(act(obs, info))
            log.append((info["t"], info["x"], info["x_ref"], info["p_A"], info["p_B"], info["quadrant"]))
            if frame is None and info["t"] >= 3.0:
                frame = env.render()
            done = term or trunc
        log = np.array(log)
        axes[row, 0].imshow(frame)
        axes[row, 0].axis("off")
        ax = axes[row, 1]
        ax.plot(log[:, 0], log[:, 2] * 1e3, "k--", label="x_ref")
        ax.plot(log[:, 0], log[:, 1] * 1e3, label=f"x ({name})")
        ax.set(xlabel="t [s]", ylabel="position [mm]", title=f"{env_id}: max error "
               f"{np.abs(log[:, 2] - log[:, 1]).max() * 1e3:.1f} mm")
        ax.legend()
        ax = axes[row, 2]
        ax.plot(log[:, 0], log[:, 3] / 1e5, label="p_A")
        ax.plot(log[:, 0], log[:, 4] / 1e5, label="p_B")
        ax.set(xlabel="t [s]", ylabel="pressure [bar abs]", title=f"energy in {info['energy_electric_in'] / 1e3:.2f} kJ,"
               f" out {info['energy_electric_out'] / 1e3:.2f} kJ")
        ax.legend()
        env.close()
    fig.tight_layout()
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    fig.savefig(args.out, dpi=80)
    print(f"saved {args.out}")


if __name__ == "__main__":
    main()
