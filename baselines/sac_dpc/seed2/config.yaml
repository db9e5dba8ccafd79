env: DPC-v0
algo: sac
hyperparams: hyperparams/sac.yml:DPC-v0
total_timesteps: 100000
n_envs: 4
vec_env: batched
seed: 2
residual: false
residual_scale: 0.25
residual_base: td-ff-pid
reward_tracking_weight: 1.0
reward_energy_weight: 0.1
env_kwargs:
  reference: random
  randomize: true
normalize:
  norm_obs: true
  norm_reward: false
  clip_obs: 10.0
  clip_reward: 10.0
sac:
  learning_rate: 0.0003
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
policy_kwargs:
  net_arch:
  - 256
  - 256
  activation_fn: relu
eval_freq: 25000
eval_episodes: 8
eval_metric: score
eval_energy_tolerance: 0.05
eval_reference_agent: td-ff-pid
checkpoint_freq: 50000
torch_threads: 1
progress_bar: false
tensorboard: true
out: /work/main/runs/reproduce/sac_dpc/seed2
