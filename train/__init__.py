"""Training of Stable-Baselines3 agents on the smc-gym tasks.

``python train/train.py --algo ppo|sac|ppo-dr --task <task> --seed K`` is the
entry point (:mod:`train.train`); hyperparameters are data under
``train/configs/<algo>/<task>.yaml``. The modules here:

* :mod:`train.config`     reading and checking a hyperparameter file, the algorithms;
* :mod:`train.envs`       training and evaluation envs, their seeds;
* :mod:`train.callbacks`  the seeded evaluation and the best-model bookkeeping;
* :mod:`train.train`      the command line and the training run;
* :mod:`train.check_horizon`, :mod:`train.learning_curve`, :mod:`train.rlzoo`,
  :mod:`train.queue`      checks, figures, RL Zoo files, the shipped-run queue.

Each file also runs as a script (``python train/<name>.py``). Python puts
the script's folder first on ``sys.path``, where ``train`` would name the file
``train/train.py`` rather than this package, so each script's first lines put
the repository root there instead.
"""
