# PPO on LandingGusty-v0 (moderate turbulence, thermals, the larger forecast error) with the native batched env:
# the config of the shipped policy chute_env/policies/landing_gusty.
env_id: chute_env/LandingGusty-v0
algo: PPO
policy: MlpPolicy
policy_kwargs: {net_arch: [128, 128], activation_fn: tanh}
n_envs: 32
vectorization: native
observation_frame: heading
normalize: {enabled: true, norm_obs: true, norm_reward: true}
total_timesteps: 6000000
hyperparams:
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.995
  gae_lambda: 0.95
  ent_coef: 0.005
  clip_range: 0.2
eval: {freq_steps: 250000, seed: 900000, episodes: 100}
checkpoint_freq_steps: 250000
seed: 0
torch_threads: 2
