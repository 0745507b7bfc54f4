"""The flow algorithm: configurations and their fixed-point widths, the stages, the ridge estimator, the whole-frame models and accuracy metrics."""
