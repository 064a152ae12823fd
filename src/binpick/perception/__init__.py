"""Perception: images in, part positions and surfaces out (no robot, no simulator)."""
