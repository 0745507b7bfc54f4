"""Reusable stream blocks: pixel payloads, skid buffer, pipeline stages, line buffer, windows with edge replication, separable FIR passes, per-pixel maps, fork, chains."""
