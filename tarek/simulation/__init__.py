"""The closed loop: the pipeline (trajectory, estimator, controller) and its context, the plant, the
loop, its result, and an experiment of objects."""
