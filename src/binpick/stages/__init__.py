"""The stage library: concrete sense, refine and execute stages that recipes are declared from.

Each stage is one published system's step (or one of binpick's), wrapped in the
protocols of :mod:`binpick.pipeline.stages` so that any recipe can reuse it:
seed 000's overhead fix and stereo servo, seed 002's watershed targets, seed
001's scan and alignment, seed 003's grasp instances, the shared suction and jaw
picks, and the empty-bin check.
"""
