"""Toolchain drivers: Verilog export, synthesis estimates with Yosys, vendor build plans, and the designs they build."""
