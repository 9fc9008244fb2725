"""Rigid-body dynamics of an arm: the robot model (URDF, example-robot-data), closed forms, inertias,
base parameters."""
