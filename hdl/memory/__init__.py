"""Memory and buses: on-chip frame stores, the AXI4 frame stores in external memory (burst readers and writers, arbiter, shared FIFOs), the AXI4-Lite register block."""
