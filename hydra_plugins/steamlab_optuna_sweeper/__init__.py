"""steamlab's Optuna sweeper for Hydra, ``hydra/sweeper=optuna`` (docs/tuning.md#the-sweeper)."""

from hydra_plugins.steamlab_optuna_sweeper.steamlab_optuna_sweeper import (
    OptunaSweeper,
    OptunaSweeperConf,
    load_study,
    register,
)

__all__ = ["OptunaSweeper", "OptunaSweeperConf", "load_study", "register"]
