"""Recipes: complete pickers (models + controller) that run end to end in the cell or on a real one."""
