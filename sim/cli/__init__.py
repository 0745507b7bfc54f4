"""The ridgeflow command line: one module per sub-command that parses, calls the library and prints."""
