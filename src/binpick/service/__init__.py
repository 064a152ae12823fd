"""The vision service: one process that owns the cell's cameras and a recipe's perception, with a robot
socket (:mod:`~binpick.service.robot_socket`), an HTTP API and dashboard (:mod:`~binpick.service.http_api`),
recorded cycles (:mod:`~binpick.service.cycle_db`, :mod:`~binpick.service.snapshots`) and, for the simulated
cell, a robot-side socket that plays the robot controller (:mod:`~binpick.service.twin`)."""
