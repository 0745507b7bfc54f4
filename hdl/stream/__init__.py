"""Reusable stream blocks: pixel payloads, skid buffer, line buffer, windows with edge replication, separable FIR passes, per-pixel maps, fork, chains."""
