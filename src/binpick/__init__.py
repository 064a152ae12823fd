"""binpick: vision-guided robotic bin picking.

Layers (one folder each): ``cell`` (the robot/camera interface and its MuJoCo
implementation), ``geometry`` (pure camera and rigid-body maths), ``control``
(policies and the pick executor), ``bench`` (measured benchmarks), ``cli``.
"""

__version__ = "0.1.0"
