"""Arithmetic in hardware: fixed-point helpers that mirror golden.fixedpoint, pipelined adder trees, the flow divider and the obstacle solver's rounding divider."""
