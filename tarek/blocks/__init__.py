"""What every block is described with: the declared signal layouts (one contract for Python, C and FMU)
and the reference trajectories."""
