"""Training of the recipe networks: one shared loop, one :class:`TaskSpec` per model kind.

``train_model(kind, data_dir, out_dir, config)`` trains ``"locator"`` (CFN on a
level-1 dataset) or ``"segmenter"`` (U-Net on a level-2 dataset) and writes a
model folder that :class:`binpick.models.Predictor` loads.
"""

from binpick.training.config import TRAIN_KINDS, TrainConfig, default_train_config
from binpick.training.tasks import TASKS, TaskSpec, get_task
from binpick.training.trainer import load_checkpoint, train_model

__all__ = ["TASKS", "TRAIN_KINDS", "TaskSpec", "TrainConfig", "default_train_config", "get_task",
           "load_checkpoint", "train_model"]
