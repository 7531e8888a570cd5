"""The MDP: pure JAX reset/step (core), observation encodings, and the Gymnasium wrapper."""

from uavnav.mdp.core import EnvParams, EnvState, MDPConfig, StepResult, env_params, reset, step
from uavnav.mdp.observations import ObservationConfig, observe

__all__ = [
    "EnvParams",
    "EnvState",
    "MDPConfig",
    "ObservationConfig",
    "StepResult",
    "env_params",
    "observe",
    "reset",
    "step",
]
