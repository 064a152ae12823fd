"""binpick: vision-guided robotic bin picking.

Layers (one folder each, top to bottom; ``|`` joins siblings that do not import
each other): ``cli`` > ``bench`` > ``wiring`` > ``recipes`` > ``pipeline`` |
``collect`` > ``control`` | ``training`` > ``synth`` > ``perception`` |
``calibration`` > ``models`` | ``cell`` (the robot/camera interface; its MuJoCo
implementation in ``cell.sim``, reached only from ``cli``, ``bench`` and
``wiring``) > ``geometry`` > ``config_override`` | ``atomic_io`` > ``errors``.
import-linter checks them (``lint-imports``; contracts in ``pyproject.toml``).
"""

__version__ = "0.1.0"
