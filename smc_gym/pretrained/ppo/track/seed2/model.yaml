# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why; wall time of the training (learn) segments.
algo: ppo
sb3_class: PPO
task: track
env_id: SmcCartPole-track-v0
seed: 2
normalized: true
selected: last
num_timesteps: 1007616
reason: 'keep: last; the final model of the run'
trained_timesteps: 1007616
wall_seconds: 649.1
segments:
- from_steps: 0
  to_steps: 1007616
  wall_seconds: 649.1
# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load).
sha256:
  model.zip: 00d45f55c0f0182a4403a55b1f406a37b7e812fcec0c2d18e25b6e5a7fa7766b
  vecnormalize.npz: 11e601b9cb69f005f05f9bd00f62906d3b122f216730de3f4ccd48e8e5a29cf6
