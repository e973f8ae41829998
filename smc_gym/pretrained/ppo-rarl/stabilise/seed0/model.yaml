# What this folder holds: the algorithm, and which model of the run model.zip is (config key `keep`) and why;
# wall time of each training segment (set-up, learning, saving);
# the sha256 of the files loading reads.
algo: ppo-rarl
sb3_class: PPO
task: stabilise
env_id: SmcCartPole-stabilise-v0
seed: 0
normalized: true
selected: best
num_timesteps: 480000
mean_eval_return: 1971.6461181640625
reason: 'keep: best; the best mean evaluation return of the run''s 24 evaluations
  (trained to 491520 steps)'
adversary:
  bound: 0.4
  trained_timesteps: 163840
  folder: adversary
trained_timesteps: 491520
wall_seconds: 471.7
segments:
- from_steps: 0
  to_steps: 491520
  wall_seconds: 471.7
sha256:
  model.zip: 8daacbb939cea658d5b6514442ea22b275e64ea6ad70c1ee1e1985de6377b443
  vecnormalize.npz: 22b043f804bd5309b1749aeab517734560efef963f34cf39cc82dbfff7e88dfe
