"""Simulation harnesses: Amaranth's simulator and Verilator behind one interface, the expected outputs from the golden models, stage, sensor and obstacle runs, waveforms."""
