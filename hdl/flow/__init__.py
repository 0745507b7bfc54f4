"""The flow core: pipeline 1 (derivatives), pipeline 2 (temporal and spatial smoothing, tensor, ridge estimator, velocity smoothing), and the stage tops."""
