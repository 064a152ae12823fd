"""Wiring: builds the concrete cells (the simulator now, hardware later) that the layers above run on."""
