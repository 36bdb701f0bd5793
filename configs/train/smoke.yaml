# A few thousand steps of PPO on LandingCalm-v0: the training smoke test.
env_id: chute_env/LandingCalm-v0
algo: PPO
policy: MlpPolicy
policy_kwargs: {net_arch: [32, 32]}
n_envs: 4
total_timesteps: 2048
hyperparams: {n_steps: 128, batch_size: 128, n_epochs: 2}
eval: {freq_steps: 1024, seed: 900000, episodes: 3}
checkpoint_freq_steps: 1024
seed: 0
