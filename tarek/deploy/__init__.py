"""Deployment: the exported real-time controller and what wraps it on a robot."""
