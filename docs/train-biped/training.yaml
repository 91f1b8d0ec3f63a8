robot: default-biped
recipe: sc
reward: the recipe's
algorithm: RecurrentPPO
policy: MlpLstmPolicy
config:
  steps: 150000
  seed: 0
  n_envs: 8
  n_steps: 128
  batch_size: 512
  n_epochs: 4
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  log_std_init: -1.0
  lstm_hidden_size: 64
  n_lstm_layers: 2
  normalize_observations: true
  normalize_rewards: true
  checkpoint_every: null
steps: 150528
episodes: 3173
wall_time_s: 1869.3
steps_per_s: 80.5
last_rollout:
  step: 150528
  episodes: 3173
  episode_reward_mean: 41.83429475616149
  episode_length_mean: 46.523809523809526
  reward_mean: 1.026881151523412
  term_action_difference: 0.0190730099217536
  term_arm: 0.030000000000000398
  term_base_acceleration: 0.06527290717481316
  term_base_height: 0.027680272474052768
  term_feet_airtime: 0.4448437499999999
  term_feet_contact: 0.0946289062499988
  term_feet_orientation: 0.019535124050056005
  term_feet_position: 0.037516545193278114
  term_roll_pitch_orientation: 0.13159090308784815
  term_torque: 0.01985540837929564
  term_x_velocity: 0.0375436637672643
  term_y_velocity: 0.07325573554063337
  term_yaw_orientation: 0.026084925331739645
torch_threads: 1
versions:
  sawbench: 0.1.0
  torch: 2.13.0+cpu
  stable_baselines3: 2.9.2
  sb3_contrib: 2.9.2
  python: 3.11.7
machine:
  processor: x86_64
  cpus: 2
