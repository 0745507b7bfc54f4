"""Running the hardware and the models: the simulation harnesses, the toolchain drivers, the library behind every command, and the command line."""
