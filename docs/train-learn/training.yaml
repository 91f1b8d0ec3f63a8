robot: default-biped
recipe: sc with pushes.probability_per_step 0 (benchmarks/learn_curve.py)
reward: the recipe's
algorithm: RecurrentPPO
policy: MlpLstmPolicy
config:
  steps: 50000000
  seed: 0
  n_envs: 16
  n_steps: 128
  batch_size: 1024
  n_epochs: 4
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  log_std_init: -1.0
  learn_std: true
  mirror_coef: 0.0
  torch_threads: 2
  lstm_hidden_size: 64
  n_lstm_layers: 2
  normalize_observations: true
  normalize_rewards: true
  checkpoint_every: null
steps: 1005568
episodes: 8096
wall_time_s: 1681.2
cpu_time_s: 3015.7
load_average_1min:
  start: 2.57
  end: 2.07
stopped_by_time_limit: true
resumed_from: null
steps_per_s: 598.1
last_rollout:
  step: 1005568
  episodes: 8096
  episode_reward_mean: 174.59202769832316
  episode_length_mean: 195.21428571428572
  reward_mean: 0.8859998878078841
  elapsed_s: 1679.3354243059994
  env_s: 496.64899846994376
  policy_s: 197.0611258070585
  update_s: 985.6230226279959
  term_action_difference: 0.019125984503461684
  term_arm: 0.029999999999999947
  term_base_acceleration: 0.07953924076140162
  term_base_height: 0.023048541291145547
  term_feet_airtime: 0.2660546874999999
  term_feet_contact: 0.0973144531249999
  term_feet_orientation: 0.02293408430878131
  term_feet_position: 0.04003456730866939
  term_roll_pitch_orientation: 0.152422796920374
  term_torque: 0.019927230385274514
  term_x_velocity: 0.040237289383809306
  term_y_velocity: 0.07926692360428281
  term_yaw_orientation: 0.016094088118513282
torch_threads: 2
versions:
  sawbench: 0.1.0
  torch: 2.13.0+cpu
  stable_baselines3: 2.9.2
  sb3_contrib: 2.9.2
  python: 3.11.7
machine:
  processor: x86_64
  cpus: 2
