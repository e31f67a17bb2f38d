"""Simulation: kinematic bicycle vehicles, the pymunk world and collision categories, sensors."""
