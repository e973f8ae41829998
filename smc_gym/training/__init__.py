"""Training of Stable-Baselines3 agents on the smc-gym tasks.

``python train/train.py --algo ppo|sac|ppo-dr --task <task> --seed K`` is the
entry point (:mod:`train.train`); hyperparameters are data under
``train/configs/<algo>/<task>.yaml``. The modules here:

* :mod:`train.config`     reading and checking a hyperparameter file, the algorithms;
* :mod:`train.envs`       training and evaluation envs, their seeds;
* :mod:`train.callbacks`  the seeded evaluation and the best-model bookkeeping;
* :mod:`train.train`      the command line and the training run;
* :mod:`train.ppo`        ``train/ppo.py``: ``train.py --algo ppo`` under its first name;
* :mod:`train.check_horizon`  held-out horizon check of a checkpoint folder;
* :mod:`train.learning_curve` learning-curve figures, one run or all seeds of a task;
* :mod:`train.rlzoo`      RL Zoo hyperparameter files generated from the configs;
* :mod:`train.ship`       the queue that trains the shipped checkpoints.

Each file also runs as a script (``python train/<name>.py``). Python puts
the script's folder first on ``sys.path``, where ``train`` would name the file
``train/train.py`` rather than this package, so each script's first lines put
the repository root there instead.
"""
