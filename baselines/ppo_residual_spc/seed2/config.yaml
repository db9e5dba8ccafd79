env: SPC-v1
algo: ppo
hyperparams: hyperparams/ppo.yml:SPC-v1-residual
total_timesteps: 200000
n_envs: 4
vec_env: dummy
seed: 2
residual: true
residual_scale: 0.25
residual_base: td-ff-pid
reward_tracking_weight: 1.0
reward_energy_weight: 0.1
env_kwargs:
  reference: random
  randomize: true
  randomization:
    air_fraction:
    - 0.001
    - 0.05
normalize:
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0
  clip_reward: 10.0
ppo:
  learning_rate: 0.0003
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
policy_kwargs:
  net_arch:
  - 64
  - 64
  log_std_init: -1.2
  activation_fn: tanh
eval_freq: 25000
eval_episodes: 8
eval_metric: constrained
eval_energy_tolerance: 0.05
eval_reference_agent: td-ff-pid
checkpoint_freq: 50000
torch_threads: 1
progress_bar: false
tensorboard: true
out: /work/wt-train/runs/reproduce/ppo_residual_spc/seed2
