"""A user's own policy class (a subclass of SB3's ActorCriticPolicy), for the safe loader's refusal
(tests/test_safe_checkpoint.py): a module of its own, so that it pickles by reference and only the
test that needs it imports torch."""

from stable_baselines3.common.policies import ActorCriticPolicy


class CustomPolicy(ActorCriticPolicy):
    """The same network as ``MlpPolicy``, under a class the safe loader does not know."""
