"""In-cell data collection: what a recipe's onboarding gathers through a cell.

Everything here is written against :class:`~binpick.cell.interface.Cell`, plus a
:class:`~binpick.collect.stager.Stager` (something that can put a scene in front
of the cameras: the simulator) and a :class:`~binpick.collect.labels.LabelSource`
(where labels come from: the simulator's instance masks, or a user's imported
annotations). A real cell has no stager; what can run on a cell alone (the
self-supervised grasp attempts, labelled by the gripper's own sensor; bin
captures to annotate) does.
"""
