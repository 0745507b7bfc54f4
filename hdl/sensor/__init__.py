"""The whole sensor: input guard, both pipelines, the obstacle pipeline, output validity and registers (core), behind vendor-style ports for export (top)."""
